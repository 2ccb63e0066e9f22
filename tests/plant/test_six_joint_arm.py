"""The full six-joint FARA AT2 (models/fara_at2_6dof.urdf) and its scenario
(scenarios/fara_at2_6dof.toml): structure, inertia, the TDE condition of Remark 5 with
the scenario's Hbar, and A5 closing the loop on all six joints through the CLI."""

import itertools
from pathlib import Path

import numpy as np
import pytest
from pydrake.multibody.tree import JointActuatorIndex, RevoluteJoint

from fara_drake.cli.main import main
from fara_drake.config.scenario import load_scenario
from fara_drake.output.results import read_timeseries
from fara_drake.plant.model import ArmSpec, effort_limits, make_plant, worst_tde_condition
from fara_drake.resources import models_dir

URDF = models_dir() / "fara_at2_6dof.urdf"
CASE = Path(__file__).resolve().parents[2] / "scenarios" / "fara_at2_6dof.toml"

# H depends on neither the waist angle q1 (about gravity) nor the flange roll q6 (link6 is
# axisymmetric about its roll axis; checked below), so the grid spans q2..q5. q2 and q3 span
# what both paper cases visit (as tests/plant/test_model.py), q4 and q5 the six-joint scenario's
# wrist motion with margin (checked below).
Q2 = np.linspace(-0.4, 0.5, 10)
Q3 = np.linspace(-1.4, 0.3, 18)
Q4 = np.linspace(-0.8, 0.8, 9)
Q5 = np.linspace(-0.4, 1.0, 8)
GRID = (Q2, Q3, Q4, Q5)
TDE_MARGIN = 0.85  # the condition is < 1; the design keeps it below this


@pytest.fixture(scope="module")
def plant():
    return make_plant(ArmSpec(urdf=str(URDF)))


@pytest.fixture(scope="module")
def scenario():
    return load_scenario(CASE)


def mass_matrices(plant):
    context = plant.CreateDefaultContext()
    for q2345 in itertools.product(*GRID):
        q = np.array([0.0, *q2345, 0.0])
        plant.SetPositions(context, q)
        yield q, plant.CalcMassMatrix(context)


def test_urdf_has_six_revolute_joints_and_actuators(plant):
    assert plant.num_positions() == 6 and plant.num_velocities() == 6
    assert plant.num_actuators() == 6
    joints = [plant.get_joint_actuator(JointActuatorIndex(i)).joint() for i in range(6)]
    assert [j.name() for j in joints] == [f"joint{i}" for i in range(1, 7)]
    assert all(isinstance(j, RevoluteJoint) for j in joints)
    axes = [tuple(j.revolute_axis()) for j in joints]
    # waist, shoulder || elbow, forearm roll, wrist pitch, flange roll
    assert axes == [(0, 0, 1), (0, 1, 0), (0, 1, 0), (1, 0, 0), (0, 1, 0), (1, 0, 0)]


def test_rotor_inertia_and_effort_limits(plant):
    context = plant.CreateDefaultContext()
    reflected = [
        plant.get_joint_actuator(JointActuatorIndex(i)).calc_reflected_inertia(context)
        for i in range(6)
    ]
    np.testing.assert_allclose(reflected, [0.45, 0.5, 0.192, 0.05, 0.04, 0.025])
    np.testing.assert_array_equal(effort_limits(plant), [1500.0] * 3 + [500.0] * 3)


def test_arm_joints_match_the_three_joint_model(plant):
    """Links 1-2 are fara_at2.urdf's; link3..link6 together keep its lumped link3's mass
    (2.8 kg) and, wrist straight, its gravity torques on the shoulder and elbow."""
    arm3 = make_plant()
    c3, c6 = arm3.CreateDefaultContext(), plant.CreateDefaultContext()
    for name in ("link1", "link2"):
        a, b = arm3.GetBodyByName(name), plant.GetBodyByName(name)
        np.testing.assert_allclose(
            b.default_spatial_inertia().CopyToFullMatrix6(),
            a.default_spatial_inertia().CopyToFullMatrix6(),
            atol=1e-15,
        )
    forearm = sum(plant.GetBodyByName(f"link{i}").default_mass() for i in range(3, 7))
    assert forearm == pytest.approx(2.8)
    for q in ([0.0, 0.0, 0.0], [0.3, 0.4, -0.7], [-0.2, -0.3, -1.2]):
        arm3.SetPositions(c3, q)
        plant.SetPositions(c6, [*q, 0.0, 0.0, 0.0])
        np.testing.assert_allclose(
            plant.CalcGravityGeneralizedForces(c6)[:3],
            arm3.CalcGravityGeneralizedForces(c3),
            rtol=1e-3,
            atol=1e-9,
        )


def test_grid_covers_the_scenario_with_margin(plant, scenario):
    ref = scenario.reference
    lo = np.minimum(np.subtract(ref.offset, np.abs(ref.amplitude)), scenario.q0)
    hi = np.maximum(np.add(ref.offset, np.abs(ref.amplitude)), scenario.q0)
    for i, axis in enumerate(GRID, start=1):  # joints 2..5
        assert axis[0] <= lo[i] - 0.1 and axis[-1] >= hi[i] + 0.1, f"joint {i + 1}"
    context = plant.CreateDefaultContext()
    plant.SetPositions(context, [0.0, 0.2, -0.3, 0.4, 0.5, 0.0])
    H = plant.CalcMassMatrix(context)
    plant.SetPositions(context, [1.3, 0.2, -0.3, 0.4, 0.5, -2.1])
    np.testing.assert_allclose(plant.CalcMassMatrix(context), H, atol=1e-14)


def test_mass_matrix_is_symmetric_positive_definite(plant):
    for q, H in mass_matrices(plant):
        assert np.abs(H - H.T).max() <= 1e-14, f"q = {q}"
        assert np.linalg.eigvalsh(H).min() > 0.02, f"q = {q}"  # the flange rotor, 0.025


def test_tde_condition_of_remark5_holds_with_the_scenarios_hbar(plant, scenario):
    params = scenario.params["A5"]
    hbar = params.per_joint("Hbar", 6)
    np.testing.assert_allclose(hbar[:3], [0.4, 0.8, 0.2])  # the paper's
    grid = (np.array([0.0, *q, 0.0]) for q in itertools.product(*GRID))
    worst, where = worst_tde_condition(plant, hbar, grid)
    print(f"worst ||I - H^-1 Hbar||_2 = {worst:.4f} at q = {np.round(where, 3) + 0.0}")
    assert worst < TDE_MARGIN


def test_a5_closes_the_loop_on_all_six_joints(tmp_path, capsys):
    out = tmp_path / "six"
    assert (
        main(
            [
                "run",
                "--case",
                str(CASE),
                "--controller",
                "A5",
                "--duration",
                "3",
                "--out",
                str(out),
            ]
        )
        == 0
    )
    data = read_timeseries(out / "timeseries.csv")
    assert {f"{p}{i}" for p in ("q", "v", "qd", "tau") for i in range(1, 7)} <= set(data)
    assert data["t"][-1] == pytest.approx(3.0)
    settled = data["t"] >= 2.0
    for i in range(1, 7):
        e = data[f"qd{i}"] - data[f"q{i}"]
        assert abs(e[0]) >= 0.1, f"joint {i} starts with an error"
        assert np.abs(e[settled]).max() < 1e-3, f"joint {i}"
        assert np.abs(data[f"tau{i}"]).max() < (1500.0 if i <= 3 else 500.0), f"joint {i}"


def test_the_urdf_and_joints_options_select_the_arm(tmp_path, capsys):
    """--urdf/--joints override the scenario's arm; a wrong joint list is named."""
    from fara_drake.cli.main import main

    toml = str(Path(__file__).resolve().parents[2] / "scenarios" / "fara_at2_6dof.toml")
    urdf = str(Path(__file__).resolve().parents[2] / "models" / "fara_at2_6dof.urdf")
    joints = ",".join(f"joint{i}" for i in range(1, 7))
    assert (
        main(
            [
                "run",
                "--case",
                toml,
                "--controller",
                "A5",
                "--duration",
                "1.6",
                "--urdf",
                urdf,
                "--joints",
                joints,
                "--out",
                str(tmp_path / "ok"),
            ]
        )
        == 0
    )
    assert (
        main(
            [
                "run",
                "--case",
                toml,
                "--controller",
                "A5",
                "--duration",
                "1.6",
                "--urdf",
                urdf,
                "--joints",
                "joint1,joint2",
                "--out",
                str(tmp_path / "bad"),
            ]
        )
        == 2
    )
    assert "arm.joints = ['joint1', 'joint2']" in capsys.readouterr().err
