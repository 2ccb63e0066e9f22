"""Arms nobody wrote for fara-drake, loaded as published: Drake's Pendulum and Acrobot from
the installed wheel, the Kinova Jaco and the Unitree Z1 from ../shared/arms (their
package:// meshes are not on the machine). Loading, the TDE design of Remark 5 against
hand-computed values, `fara-drake arm`, and `run` on the written scenarios through the
real command line (short runs, few methods per arm; tools/arm_matrix.py is the full
matrix, docs/arm-matrix.md its output)."""

from __future__ import annotations

import json
import logging
import tomllib
from pathlib import Path

import numpy as np
import pytest
from command_line import run_command as fara  # in this process
from command_line import run_process
from published_arms import SKIP_REASON, published_arms

from fara_drake.config.scenario import from_dict, load_scenario
from fara_drake.errors import ParameterError, ScenarioError
from fara_drake.plant.model import ArmSpec, make_plant
from fara_drake.plant.tde_design import (
    TDE_MARGIN,
    VisitedDynamics,
    check_hbar,
    design_hbar,
    tde_norms,
    visited_dynamics,
)

ARMS = published_arms()
needs_shared = pytest.mark.skipif(ARMS["z1"] is None, reason=SKIP_REASON)


def _urdf(tmp_path, joints: str, links: str = "", name="a.urdf") -> str:
    text = f"""<?xml version="1.0"?>
<robot name="t">
  <link name="base"/>
  <link name="l1"><inertial><mass value="1"/><origin xyz="0 0 -0.5"/>
    <inertia ixx="0.01" iyy="0.01" izz="0.01" ixy="0" ixz="0" iyz="0"/></inertial>{links}
  </link>
  {joints}
</robot>"""
    path = tmp_path / name
    path.write_text(text)
    return str(path)


REVOLUTE = """<joint name="j1" type="revolute"><parent link="base"/><child link="l1"/>
    <axis xyz="0 1 0"/><limit lower="-2" upper="2" effort="50" velocity="3"/></joint>
  <transmission name="t1" type="SimpleTransmission"><actuator name="m1"/><joint name="j1"/>
    <mechanicalReduction>1</mechanicalReduction></transmission>"""


# ------------------------------------------------------------------------------ loading


def test_a_base_already_welded_to_the_world_is_accepted():
    plant = make_plant(ArmSpec(urdf=ARMS["pendulum"]))  # base_weld: world -> base
    assert plant.num_positions() == 1
    assert plant.GetJointByName("base_weld").parent_body().name() == "world"


def test_an_underactuated_arm_is_refused_naming_the_joint():
    with pytest.raises(ScenarioError, match="joint 'shoulder' has no actuator"):
        make_plant(ArmSpec(urdf=ARMS["acrobot"]))


def test_sdformat_is_parsed():
    sdf = ARMS["acrobot"].replace("Acrobot.urdf", "Acrobot.sdf")
    with pytest.raises(ScenarioError, match="joint 'shoulder' has no actuator"):
        make_plant(ArmSpec(urdf=sdf))


@needs_shared
@pytest.mark.parametrize("arm, n, package", [("jaco", 7, "drake"), ("z1", 6, "z1_description")])
def test_missing_meshes_leave_the_dynamics_with_one_warning(arm, n, package, caplog):
    from fara_drake.plant import loading

    loading._WARNED.clear()
    with caplog.at_level(logging.WARNING, logger="fara_drake"):
        assert make_plant(ArmSpec(urdf=ARMS[arm])).num_positions() == n
        make_plant(ArmSpec(urdf=ARMS[arm]))
    lines = [r.getMessage() for r in caplog.records if r.name == "fara_drake"]
    lines = [x for x in lines if "mesh element" in x]  # the Z1's friction has its own line
    assert len(lines) == 1 and f"package '{package}'" in lines[0], lines


def _mesh_arm(tmp_path):
    """An arm in tmp_path/robot/ (packages beside and below it are found by themselves)."""
    mesh = '<visual><geometry><mesh filename="package://meshpkg/box.obj"/></geometry></visual>'
    (tmp_path / "robot").mkdir()
    return _urdf(tmp_path / "robot", REVOLUTE, mesh)


def _package(tmp_path) -> Path:
    folder = tmp_path / "meshpkg"
    folder.mkdir(parents=True)
    (folder / "package.xml").write_text(
        '<?xml version="1.0"?><package format="2"><name>meshpkg</name></package>'
    )
    corners = "".join(f"v {x} {y} {z}\n" for x in (0, 0.1) for y in (0, 0.1) for z in (0, 0.1))
    (folder / "box.obj").write_text(corners + "f 1 2 4 3\nf 5 6 8 7\nf 1 2 6 5\n")
    return folder


def _visuals(arm: ArmSpec) -> int:
    from pydrake.geometry import Role
    from pydrake.multibody.plant import AddMultibodyPlantSceneGraph
    from pydrake.systems.framework import DiagramBuilder

    from fara_drake.plant.model import add_arm

    plant, scene_graph = AddMultibodyPlantSceneGraph(DiagramBuilder(), 0.0)
    add_arm(plant, arm)
    plant.Finalize()
    return scene_graph.model_inspector().NumGeometriesWithRole(Role.kIllustration)


@pytest.mark.parametrize("how", ["scenario", "ros"])
def test_package_paths_resolve_meshes(tmp_path, monkeypatch, how):
    from fara_drake.plant import loading

    loading._WARNED.clear()
    urdf = _mesh_arm(tmp_path)
    assert _visuals(ArmSpec(urdf=urdf)) == 0  # unknown package: stripped
    folder = _package(tmp_path / "elsewhere")
    assert _visuals(ArmSpec(urdf=urdf)) == 0  # not beside the arm: still unknown
    if how == "ros":
        monkeypatch.setenv("ROS_PACKAGE_PATH", str(folder.parent))
        assert _visuals(ArmSpec(urdf=urdf)) == 1
    else:
        assert _visuals(ArmSpec(urdf=urdf, packages=(f"meshpkg={folder}",))) == 1


def test_package_path_on_the_command_line(tmp_path):
    urdf = _mesh_arm(tmp_path)
    folder = _package(tmp_path / "pkgs")
    done = fara("arm", urdf, "--package-path", f"meshpkg={folder}", cwd=tmp_path)
    assert done.returncode == 0 and "warning" not in done.stderr, done.stderr
    bare = fara("arm", urdf, cwd=tmp_path)
    assert bare.returncode == 0 and bare.stderr.count("package 'meshpkg'") == 1, bare.stderr
    wrong = fara("arm", urdf, "--base-link", "l9", cwd=tmp_path)
    assert wrong.returncode == 2 and "arm.base_link = 'l9'" in wrong.stderr, wrong.stderr


@pytest.mark.parametrize(
    "joint, message",
    [
        (
            '<joint name="j1" type="prismatic"><parent link="base"/><child link="l1"/>'
            '<axis xyz="0 0 1"/><limit lower="-1" upper="1" effort="5" velocity="1"/></joint>',
            "joint 'j1' is a prismatic joint; its q is in m",
        ),
        (
            '<joint name="j1" type="planar"><parent link="base"/><child link="l1"/>'
            '<axis xyz="0 0 1"/></joint>',
            "joint 'j1' is a planar joint; it has 3 degrees",
        ),
        (REVOLUTE.replace("<limit", '<mimic joint="j0"/><limit'), "joint 'j1' mimics joint 'j0'"),
    ],
)
def test_joints_it_cannot_drive_are_refused_in_one_line(tmp_path, joint, message):
    with pytest.raises(ScenarioError, match=message) as err:
        make_plant(ArmSpec(urdf=_urdf(tmp_path, joint)))
    assert "\n" not in str(err.value)


def test_base_link_names_the_weld(tmp_path):
    urdf = _urdf(tmp_path, REVOLUTE)
    assert make_plant(ArmSpec(urdf=urdf, base_link="base")).num_positions() == 1
    with pytest.raises(ScenarioError, match="arm.base_link = 'l9': the model has no such link"):
        make_plant(ArmSpec(urdf=urdf, base_link="l9"))
    with pytest.raises(ScenarioError, match="already fixes link 'base'"):
        make_plant(ArmSpec(urdf=ARMS["pendulum"], base_link="arm"))


# ---------------------------------------------------------------------------- damping


def test_urdf_damping_is_the_arms_in_plant_and_nominal_model_alike():
    """Pendulum.urdf: damping 0.1. The plant has 0.1 + friction.viscous; the nominal model
    the URDF's 0.1, unscaled by the model factor (the damping rule, forces.py)."""
    from fara_drake.plant.nominal import NominalModel
    from fara_drake.sim.diagram import build_diagram

    arm = ArmSpec(urdf=ARMS["pendulum"])
    scenario = _pendulum_scenario(viscous=0.4)
    plant = build_diagram(scenario, "A4").plant
    assert plant.GetJointByName("theta").default_damping() == pytest.approx(0.5)
    model = NominalModel(arm, 0.9)
    moving = model.inverse_dynamics([0.3], [2.0], [0.0])[0]
    still = model.inverse_dynamics([0.3], [0.0], [0.0])[0]
    assert moving - still == pytest.approx(0.1 * 2.0, rel=1e-12)
    # gravity by hand, scaled by 0.9: two 0.5 kg points 0.5 m below the pivot
    assert still == pytest.approx(0.9 * 1.0 * 9.81 * 0.5 * np.sin(0.3), rel=1e-12)


def _pendulum_scenario(**friction):
    return from_dict(
        {
            "name": "p",
            "q0": [0.1],
            "duration": 2.0,
            "reference": {"kind": "sinusoidal", "offset": [0.0], "amplitude": [0.2]},
            "disturbance": {"amplitudes": [[0.5, 0.25]]},
            "friction": friction,
            "arm": {"urdf": ARMS["pendulum"]},
            "params": {"A5": {"Hbar": [0.2]}},
        }
    )


# ---------------------------------------------------------------- per-joint defaults


def test_per_joint_defaults_are_sized_or_refused_naming_the_field():
    from fara_drake.sim.simulation import simulate

    six = {
        "base": "sinusoidal",
        "q0": [0.0] * 6,
        "arm": {"urdf": "package://fara_drake/fara_at2_6dof.urdf"},
        "reference": {"offset": [0.0] * 6, "amplitude": [0.1] * 6},
    }
    assert from_dict(six).v0 == (0.0,) * 6  # base = "sinusoidal" no longer forces 3 values
    with pytest.raises(ScenarioError, match="friction.viscous has 2 values; the arm has 1"):
        simulate(_pendulum_scenario(viscous=[1.0, 2.0]), "A4")
    pendulum = _pendulum_scenario()
    with pytest.raises(ScenarioError, match="disturbance.amplitudes has 3 rows"):
        simulate(pendulum.replace(disturbance=type(pendulum.disturbance)()), "A4")
    with pytest.raises(ParameterError, match="Hbar = \\(0.4, 0.8, 0.2\\) has 3 values"):
        simulate(pendulum.replace(params={}), "A5")
    with pytest.raises(ScenarioError, match="arm.tip_offset = \\[\\]: .* must be given"):
        simulate(pendulum.replace(perturbations=type(pendulum.perturbations)(payload=1.0)), "A4")
    assert ArmSpec().tip_point == (0.38, 0.0, 0.0)  # the FARA AT2's flange, as before


# ------------------------------------------------------------------------- TDE design


def test_tde_norm_by_hand():
    """H = [[2, 1], [1, 1]], Hbar = diag(1, 0.5): H^-1 = [[1, -1], [-1, 2]], I - H^-1 Hbar
    = [[0, 0.5], [1, 0]], singular values 1 and 0.5, so the norm is 1. One joint, H = 0.25,
    Hbar = 0.2: |1 - 0.2 / 0.25| = 0.2."""
    H_inv = np.linalg.inv(np.array([[[2.0, 1.0], [1.0, 1.0]]]))
    assert tde_norms(H_inv, [1.0, 0.5])[0] == pytest.approx(1.0, rel=1e-12)
    assert tde_norms(np.array([[[4.0]]]), [0.2])[0] == pytest.approx(0.2, rel=1e-12)


def test_design_reaches_the_exact_hbar_of_a_constant_diagonal_h():
    H = np.array([np.diag([2.0, 0.5, 0.01])] * 3)
    dynamics = VisitedDynamics(np.zeros((3, 3)), np.zeros(3), H, np.linalg.inv(H))
    design = design_hbar(dynamics)
    assert design.check.worst < 0.01
    assert np.allclose(design.hbar, [2.0, 0.5, 0.01], rtol=0.01)


def test_the_shipped_arm_meets_the_margin_with_the_papers_hbar():
    """models/README.md: 0.712 on Case 2 with Hbar = diag(0.4, 0.8, 0.2); the design does
    no worse."""
    scenario = load_scenario("sinusoidal")
    dynamics = visited_dynamics(scenario)
    check = check_hbar(dynamics, (0.4, 0.8, 0.2))
    assert check.worst == pytest.approx(0.712, abs=5e-4) and check.meets_margin
    assert design_hbar(dynamics).check.worst <= check.worst
    small = check_hbar(dynamics, (1e-3,) * 3)  # Hbar -> 0: below 1, but no design
    assert TDE_MARGIN < small.worst < 1.0


def test_run_refuses_a5_short_of_the_margin_and_warns_when_asked(tmp_path):
    args = [
        "run",
        "--case",
        "sinusoidal",
        "--controller",
        "A5",
        "--param",
        "Hbar=0.001",
        "--duration",
        "2",
        "--out",
        "out",
    ]
    refused = fara(*args, cwd=tmp_path)
    assert refused.returncode == 2, refused.stderr
    assert "misses its margin" in refused.stderr and "> 0.9 at q = (" in refused.stderr
    assert "reflected_inertia" in refused.stderr and not (tmp_path / "out").exists()
    # Warned, it runs, and leaves the arm's range: the limits stop it (exit 1) ...
    warned = run_process(*args, "--set", 'tde_check="warn"', cwd=tmp_path)  # child's stdout
    assert warned.returncode == 1, warned.stderr
    assert "warning: A5: the TDE condition" in warned.stdout
    assert "left its range" in warned.stderr and not (tmp_path / "out").exists()
    # ... unless they only report, and then T_max is withheld from the record.
    warned = fara(*args, "--set", 'tde_check="warn"', "--set", "limits.stop=false", cwd=tmp_path)
    assert warned.returncode == 0, warned.stderr
    assert "T_max (eq 44) not shown" in warned.stdout
    record = json.loads((tmp_path / "out" / "metrics.json").read_text())
    assert "settling_time_bound" not in record
    assert "TDE condition" in record["settling_time_bound_withheld"]


def test_run_prints_the_tde_condition_and_t_max_where_they_hold(tmp_path):
    done = run_process(  # the TDE line is printed by the run's child
        "run",
        "--case",
        "sinusoidal",
        "--controller",
        "A5",
        "--duration",
        "2",
        "--out",
        "out",
        cwd=tmp_path,
    )
    assert done.returncode == 0, done.stderr
    assert "worst ||I - H(q)^-1 Hbar||_2 = 0.7117" in done.stdout
    assert "T_max (eq 44) = " in done.stdout


# ------------------------------------------------------- fara-drake arm, then run


def _written(tmp_path, arm: str) -> dict:
    done = fara("arm", ARMS[arm], "--write-scenario", "arm.toml", cwd=tmp_path)
    assert done.returncode == 0, done.stderr
    assert "fully actuated: yes" in done.stdout
    return tomllib.loads((tmp_path / "arm.toml").read_text())


def _tracks(out: Path, data: dict) -> np.ndarray:
    """The run's RMSE, after checking every joint stayed in its limits and the delivered
    torque within the effort limits."""
    from fara_drake.output.results import read_timeseries
    from fara_drake.plant.arm_inspect import build_plant, joint_infos

    joints = joint_infos(build_plant(ArmSpec(urdf=data["arm"]["urdf"])))
    series = read_timeseries(out / "timeseries.csv")
    for i, j in enumerate(joints):
        assert j.lower <= series[f"q{i + 1}"].min() and series[f"q{i + 1}"].max() <= j.upper
        key = "tau_applied" if f"tau_applied{i + 1}" in series else "tau"
        assert np.abs(series[f"{key}{i + 1}"]).max() <= j.effort
    return np.asarray(json.loads((out / "metrics.json").read_text())["rmse"])


def test_pendulum_written_scenario_tracks(tmp_path):
    data = _written(tmp_path, "pendulum")
    assert data["params"]["A5"]["Hbar"][0] == pytest.approx(0.25, rel=0.01)  # H = m l^2
    for method in ("A5", "A1"):
        done = fara(
            "run",
            "--case",
            "arm.toml",
            "--controller",
            method,
            "--duration",
            "2",
            "--out",
            method,
            cwd=tmp_path,
        )
        assert done.returncode == 0, done.stderr
        assert np.all(_tracks(tmp_path / method, data) < 1e-3)


def test_acrobot_gets_a_report_and_no_scenario(tmp_path):
    report = fara("arm", ARMS["acrobot"], cwd=tmp_path)
    assert report.returncode == 0 and "fully actuated: no (shoulder" in report.stdout
    refused = fara("arm", ARMS["acrobot"], "--write-scenario", "arm.toml", cwd=tmp_path)
    assert refused.returncode == 2 and "joint 'shoulder' has no actuator" in refused.stderr
    assert not (tmp_path / "arm.toml").exists()


@needs_shared
def test_z1_a4_tracks_and_a5_is_refused_naming_value_and_fix(tmp_path):
    data = _written(tmp_path, "z1")
    assert len(data["q0"]) == 6 and data["perturbations"]["torque_limit"][1] == 60.0
    done = fara(
        "run",
        "--case",
        "arm.toml",
        "--controller",
        "A4",
        "--duration",
        "2",
        "--out",
        "A4",
        cwd=tmp_path,
    )
    assert done.returncode == 0, done.stderr
    assert np.all(_tracks(tmp_path / "A4", data) < 1e-3)
    for method in ("A5", "A5R"):
        refused = fara("run", "--case", "arm.toml", "--controller", method, cwd=tmp_path)
        assert refused.returncode == 2, refused.stderr
        assert f"{method}: the TDE condition of Remark 5 misses its margin" in refused.stderr


@needs_shared
def test_jaco_report_and_refusal(tmp_path):
    from fara_drake.plant.arm_inspect import build_plant, joint_infos

    data = _written(tmp_path, "jaco")
    assert len(data["q0"]) == 7
    joints = joint_infos(build_plant(ArmSpec(urdf=ARMS["jaco"])))
    offset, amplitude = (np.asarray(data["reference"][k]) for k in ("offset", "amplitude"))
    reach = np.abs(amplitude) + 0.05  # the reference and the initial error
    assert np.all(offset - reach > [j.lower for j in joints])
    assert np.all(offset + reach < [j.upper for j in joints])
    assert np.all(np.abs(amplitude) <= 0.5 * np.array([j.velocity for j in joints]))  # 1 rad/s
    refused = fara("run", "--case", "arm.toml", "--controller", "A5", cwd=tmp_path)
    assert refused.returncode == 2 and "misses its margin" in refused.stderr


def test_a_three_joint_preset_on_another_arm_is_refused_naming_the_field(tmp_path):
    _written(tmp_path, "pendulum")
    done = fara(
        "run",
        "--case",
        "arm.toml",
        "--controller",
        "A4",
        "--preset",
        "realistic",
        "--duration",
        "2",
        "--out",
        "out",
        cwd=tmp_path,
    )
    assert done.returncode == 2 and not (tmp_path / "out").exists()
    assert "--preset realistic: perturbations.torque_limit = [65.0, 65.0, 18.0]" in done.stderr
    base = fara(
        "run",
        "--case",
        "arm.toml",
        "--controller",
        "A4",
        "--base-link",
        "arm",
        "--out",
        "out",
        cwd=tmp_path,
    )
    assert base.returncode == 2 and "arm.base_link = 'arm'" in base.stderr, base.stderr
    given = fara(
        "run",
        "--case",
        "arm.toml",
        "--controller",
        "A4",
        "--preset",
        "realistic",
        "--torque-limit",
        "20",
        "--set",
        "actuators.slew_rate=[1e5]",
        "--duration",
        "1.6",
        "--out",
        "out",
        cwd=tmp_path,
    )
    assert given.returncode == 0, given.stderr


def test_held_joints_leave_the_others_the_full_arms_dynamics(tmp_path):
    """Z1 with joints 5 and 6 held at 0.3 and -0.2 rad: a 4-joint plant whose H and g equal
    the 6-joint arm's upper-left block at q5 = 0.3, q6 = -0.2, as an ideal brake would."""
    urdf = ARMS["z1"] or ARMS["pendulum"]
    if ARMS["z1"] is None:
        pytest.skip(SKIP_REASON)
    full = make_plant(ArmSpec(urdf=urdf))
    held = make_plant(ArmSpec(urdf=urdf, hold=("joint5=0.3", "joint6=-0.2")))
    assert (held.num_positions(), held.num_actuators()) == (4, 4)
    q = np.array([0.2, 1.2, -1.0, 0.4])
    c, cf = held.CreateDefaultContext(), full.CreateDefaultContext()
    held.SetPositions(c, q)
    full.SetPositions(cf, np.r_[q, 0.3, -0.2])
    assert np.allclose(held.CalcMassMatrix(c), full.CalcMassMatrix(cf)[:4, :4], atol=1e-12)
    assert np.allclose(
        held.CalcGravityGeneralizedForces(c), full.CalcGravityGeneralizedForces(cf)[:4], atol=1e-12
    )
    with pytest.raises(ScenarioError, match="arm.hold: .* has no joint 'joint9'"):
        make_plant(ArmSpec(urdf=urdf, hold=("joint9",)))
    done = fara(
        "arm",
        urdf,
        "--hold",
        "joint5=0.3",
        "--hold",
        "joint6",
        "--write-scenario",
        "arm.toml",
        cwd=tmp_path,
    )
    assert done.returncode == 0, done.stderr
    assert load_scenario(str(tmp_path / "arm.toml")).num_joints == 4


# ------------------------------------------- fara-drake arm refuses, and never overwrites

SECOND = """<link name="l2"><inertial><mass value="1"/><origin xyz="0 0 -0.5"/>
    <inertia ixx="0.01" iyy="0.01" izz="0.01" ixy="0" ixz="0" iyz="0"/></inertial></link>
  <joint name="j2" type="{kind}"><parent link="l1"/><child link="l2"/>
    <origin xyz="0 0 -1"/><axis xyz="0 1 0"/><limit {range} effort="50" velocity="3"/></joint>
  <transmission name="t2" type="SimpleTransmission"><actuator name="m2"/><joint name="j2"/>
    <mechanicalReduction>1</mechanicalReduction></transmission>"""


def _two_joints(tmp_path, kind="revolute", limits='lower="-1" upper="0.5"') -> str:
    joints = REVOLUTE + SECOND.format(kind=kind, range=limits)
    return _urdf(tmp_path, joints, name=f"two-{kind}.urdf")


def test_arm_replaces_only_a_scenario_file_it_wrote(tmp_path):
    """A user's file at --write-scenario is refused in one line and left as it was; one
    that `arm` wrote (first line "# Written by `fara-drake arm ...") is replaced."""
    urdf = _urdf(tmp_path, REVOLUTE)
    mine = tmp_path / "mine.toml"
    for text in ("my hand-written scenario\n", "# Written by me\n", ""):
        mine.write_text(text)
        refused = fara("arm", urdf, "--write-scenario", "mine.toml", cwd=tmp_path)
        assert refused.returncode == 2 and refused.stdout == "", refused
        assert refused.stderr.count("\n") == 1 and "--write-scenario 'mine.toml'" in refused.stderr
        assert "did not write" in refused.stderr and "remove it or choose" in refused.stderr
        assert mine.read_text() == text
    (tmp_path / "adir").mkdir()
    folder = fara("arm", urdf, "--write-scenario", "adir", cwd=tmp_path)
    assert folder.returncode == 2 and "'adir': is a folder" in folder.stderr, folder
    assert list((tmp_path / "adir").iterdir()) == []
    for _ in range(2):  # the second replaces the first's file
        done = fara("arm", urdf, "--write-scenario", "own.toml", cwd=tmp_path)
        assert done.returncode == 0, done.stderr
    assert (tmp_path / "own.toml").read_text().startswith(f"# Written by `fara-drake arm {urdf}`")
    assert load_scenario(str(tmp_path / "own.toml")).num_joints == 1


def test_a_model_without_a_moving_joint_is_refused_as_run_refuses_it(tmp_path):
    """No joint in the file, or every joint held: exit 2, the wording of `run --urdf`."""
    bare = tmp_path / "nj.urdf"
    bare.write_text('<robot name="r"><link name="a"/></robot>\n')
    urdf = _urdf(tmp_path, REVOLUTE)
    for args, extra in (([bare], ""), ([urdf, "--hold", "j1=0.1"], "holds every one")):
        done = fara("arm", *args, cwd=tmp_path)
        assert done.returncode == 2 and done.stderr.count("\n") == 1, done
        assert "the model has no moving joint (links: " in done.stderr and extra in done.stderr
    run = fara("run", "--case", "sinusoidal", "--controller", "A5", "--urdf", bare, cwd=tmp_path)
    assert run.returncode == 2 and "the model has no moving joint (links: a)" in run.stderr


def test_a_held_angle_lies_in_the_joints_urdf_range(tmp_path):
    """j2's <limit lower="-1" upper="0.5">: held at 0.5 (the bound) and -1, it is fixed;
    at 0.5 + 1e-9 refused naming entry, joint, value and range. Drake's reading: a missing
    bound is none, a continuous joint keeps the limits it gives."""
    urdf = _two_joints(tmp_path)
    for angle in ("0.5", "-1"):
        assert make_plant(ArmSpec(urdf=urdf, hold=(f"j2={angle}",))).num_positions() == 1
    rule = r"arm.hold\[0\] = 'j2=0.500000001': 0.5 rad is outside the range \[-1.00, 0.50\] of "
    with pytest.raises(ScenarioError, match=rule + "joint 'j2' \\(its URDF <limit>\\)"):
        make_plant(ArmSpec(urdf=urdf, hold=("j2=0.500000001",)))
    free = _two_joints(tmp_path, "continuous", 'lower="-1"')
    assert make_plant(ArmSpec(urdf=free, hold=("j2=100",))).num_positions() == 1
    with pytest.raises(ScenarioError, match=r"outside the range \[-1.00, inf\] of joint 'j2'"):
        make_plant(ArmSpec(urdf=free, hold=("j2=-1.5",)))
    done = fara("arm", urdf, "--hold", "j2=3", "--write-scenario", "s.toml", cwd=tmp_path)
    assert done.returncode == 2 and "'j2=3': 3 rad is outside the range" in done.stderr
    assert not (tmp_path / "s.toml").exists()


def test_run_refuses_a_scenario_file_that_holds_a_joint_outside_its_range(tmp_path):
    urdf = _two_joints(tmp_path)
    done = fara("arm", urdf, "--hold", "j2=0.25", "--write-scenario", "s.toml", cwd=tmp_path)
    assert done.returncode == 0, done.stderr
    scenario = tmp_path / "s.toml"
    scenario.write_text(scenario.read_text().replace('"j2=0.25"', '"j2=3"'))
    run = fara(
        "run",
        "--case",
        "s.toml",
        "--controller",
        "A1",
        "--duration",
        "2",
        "--out",
        "r",
        cwd=tmp_path,
    )
    assert run.returncode == 2 and run.stderr.count("\n") == 1, run
    assert "arm.hold[0] = 'j2=3': 3 rad is outside the range [-1.00, 0.50]" in run.stderr
    assert not (tmp_path / "r").exists()


def test_a_joint_held_twice_is_named_as_listed_twice(tmp_path):
    urdf = _two_joints(tmp_path)
    done = fara("arm", urdf, "--hold", "j2=0.1", "--hold", "j2=0.3", cwd=tmp_path)
    assert done.returncode == 2, done
    assert done.stderr == (
        "fara-drake: error: arm.hold[1] = 'j2=0.3': joint 'j2' is listed twice "
        "(also arm.hold[0] = 'j2=0.1'); hold each joint once\n"
    )


def test_a_continuous_joints_limits_print_as_minus_and_plus_inf(tmp_path):
    urdf = _urdf(tmp_path, REVOLUTE.replace('type="revolute"', 'type="continuous"'))
    urdf_text = Path(urdf).read_text().replace('lower="-2" upper="2" ', "")
    Path(urdf).write_text(urdf_text)
    done = fara("arm", urdf, cwd=tmp_path)
    assert done.returncode == 0, done.stderr
    (row,) = [line for line in done.stdout.splitlines() if line.startswith("j1 ")]
    assert row.split()[1:4] == ["revolute", "-inf", "inf"], row  # Drake's name for it
