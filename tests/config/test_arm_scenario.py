"""The sizes `fara-drake arm --write-scenario` gives A1 (fara_drake/config/arm_scenario.py)
against values worked out by hand: the uncertainty rho_i that eqs (45)-(46) leave under
Hhat = c H, and the rules for M0 and C0 (docs/paper-notes.md, "A1 sampled")."""

from __future__ import annotations

import numpy as np
import pytest

from fara_drake.config.arm_scenario import a1_band, sized_gains, uncertainty
from fara_drake.config.scenario import from_dict
from fara_drake.plant.arm_inspect import build_plant

C, A, T_GRID = 0.9, 0.2, np.linspace(0.0, 5.0, 201)  # rho is taken on 201 samples of 5 s


def _one_link(tmp_path, axis: str) -> str:
    """1 kg at 0.5 m below the joint (-z), Ixx = Iyy = Izz = 0.01 kg m^2 about the COM."""
    path = tmp_path / "one.urdf"
    path.write_text(
        f"""<?xml version="1.0"?>
<robot name="one">
  <link name="base"/>
  <link name="l1"><inertial><mass value="1"/><origin xyz="0 0 -0.5"/>
    <inertia ixx="0.01" iyy="0.01" izz="0.01" ixy="0" ixz="0" iyz="0"/></inertial></link>
  <joint name="j1" type="revolute"><parent link="base"/><child link="l1"/>
    <axis xyz="{axis}"/><limit lower="-2" upper="2" effort="50" velocity="3"/></joint>
  <transmission name="t1" type="SimpleTransmission"><actuator name="m1"/><joint name="j1"/>
    <mechanicalReduction>1</mechanicalReduction></transmission>
</robot>"""
    )
    return str(path)


def _scenario(urdf, disturbance=None, viscous=None):
    data = {
        "name": "one",
        "q0": [0.0],
        "duration": 5.0,
        "reference": {"kind": "sinusoidal", "offset": [0.0], "amplitude": [A]},
        "arm": {"urdf": urdf},
        "disturbance": {"amplitudes": [disturbance]} if disturbance else {"enabled": False},
        "friction": {"viscous": viscous, "coulomb": 0.0} if viscous else {"enabled": False},
    }
    scenario = from_dict(data)
    return scenario, build_plant(scenario.arm)


def test_uncertainty_by_hand_about_a_vertical_axis(tmp_path):
    """Axis z through the COM's vertical: H = Izz = 0.01, no gravity torque, no V (one joint).
    q_d = 0.2 sin t, qddot_d = -0.2 sin t. L = (1 - c) qddot_d + H^-1 (f - d):
    - d = 0.001 sin t: L = -(0.02 + 0.1) sin t, so rho = 0.12 max|sin t| (with the sign of
      (1 - c) qddot_d flipped it would be 0.08);
    - f = 0.001 qdot = 0.0002 cos t: L = -0.02 sin t + 0.02 cos t,
      rho = 0.02 max|cos t - sin t|."""
    urdf = _one_link(tmp_path, "0 0 1")
    scenario, plant = _scenario(urdf, disturbance=[0.001, 0.0])
    expected = 0.12 * np.max(np.abs(np.sin(T_GRID)))
    assert uncertainty(scenario, plant) == pytest.approx([expected], rel=1e-9)
    scenario, plant = _scenario(urdf, viscous=0.001)
    expected = 0.02 * np.max(np.abs(np.cos(T_GRID) - np.sin(T_GRID)))
    assert uncertainty(scenario, plant) == pytest.approx([expected], rel=1e-9)


def test_uncertainty_by_hand_with_gravity(tmp_path):
    """Axis y: H = Iyy + m 0.5^2 = 0.26, g(q) = m g 0.5 sin q (eq 1's sign), the model has
    0.9 g. L = (1 - c)(qddot_d + g(q_d) / H) = 0.1 (-0.2 sin t + 4.905 sin(0.2 sin t) / 0.26)."""
    scenario, plant = _scenario(_one_link(tmp_path, "0 1 0"))
    g = 9.81  # Drake's default gravity
    L = 0.1 * (-A * np.sin(T_GRID) + 1.0 * g * 0.5 * np.sin(A * np.sin(T_GRID)) / 0.26)
    assert uncertainty(scenario, plant) == pytest.approx([np.max(np.abs(L))], rel=1e-9)


def test_a1_gains_by_hand():
    """rho = 1, 45, 200 rad/s^2, c = 0.9, T = 1 ms:
    M0 = max(10, 2 rho / 0.9) = 10, 100, 444.4;
    C0 = max(6, 0.9 M0 T / (2 x 2.5e-4)) = max(6, 1.8 M0) = 18, 180, 800 -> 500 (C0 T <= 0.5);
    band 0.9 M0 T / (2 C0) = 2.5e-4, 2.5e-4 and 0.4 / 1000 = 4e-4 rad where C0 is capped.
    rho = 0.1 at T = 0.1 ms: M0 = 10, C0 = max(6, 1.8) = 6, Table 1's."""
    gains = sized_gains(np.array([1.0, 45.0, 200.0]), C, 1e-3)["A1"]
    assert gains["M0"] == pytest.approx([10.0, 100.0, 400.0 / 0.9], rel=1e-12)
    assert gains["C0"] == pytest.approx([18.0, 180.0, 500.0], rel=1e-12)
    band = a1_band(gains["M0"], gains["C0"], C, 1e-3)
    assert band == pytest.approx([2.5e-4, 2.5e-4, 4e-4], rel=1e-12)
    fine = sized_gains(np.array([0.1]), C, 1e-4)["A1"]
    assert fine["M0"] == pytest.approx([10.0]) and fine["C0"] == pytest.approx([6.0])


def test_table_1_meets_a1s_reaching_condition_on_the_papers_cases():
    """On the FARA AT2, c M0 = 0.9 x 10 = 9 rad/s^2 against rho = 3.8, 2.3, 4.6 (Case 1) and
    4.8, 1.9, 3.7 (Case 2): Table 1 holds the condition with a factor of 1.86 or more, the
    factor 2 the written M0 takes; its band 0.9 x 10 x 1e-3 / 12 = 7.5e-4 rad."""
    from fara_drake.config.scenario import PAPER_CASES

    for case, worst in (("exponential", 4.622), ("sinusoidal", 4.842)):
        scenario = PAPER_CASES[case]
        rho = uncertainty(scenario, build_plant(scenario.arm))
        assert rho.max() == pytest.approx(worst, abs=1e-3)
        assert 0.9 * 10.0 / rho.max() > 1.85
    assert a1_band(10.0, 6.0, C, 1e-3) == pytest.approx(7.5e-4, rel=1e-12)


def test_run_warns_where_the_reaching_condition_of_a1_to_a3_misses():
    """`run` prints one warning before A1, A2 or A3 where c M0 <= rho on a joint (they share
    M0 and, on the reference, L): on the shipped six-joint FARA AT2 with Table 1 (c M0 = 9
    against rho = 11.9, 10.4, 24.2 on joints 4-6, where A1's 5 s RMSE is 2.1e-2, 8.9e-3 and
    0.12 rad), and nowhere on the paper's cases."""
    from fara_drake.config.scenario import PAPER_CASES, load_scenario
    from fara_drake.sim.run_checks import reaching, tde_gate

    for scenario in PAPER_CASES.values():
        for method in ("A1", "A2", "A3"):
            assert tde_gate(scenario, method, scenario.params_for(method)) == []
    six = load_scenario("fara_at2_6dof")
    for method, eqs in (("A1", "45-46"), ("A2", "47-48"), ("A3", "49-51")):
        (line,) = tde_gate(six, method, six.params_for(method))
        assert line.startswith(f"warning: {method}'s reaching condition c M0 > rho (eqs {eqs})")
        assert "joint(s) 4, 5, 6: c M0 = (9, 9, 9) against rho = (11.9, 10.4, 24.2)" in line
    sized = six.params_for("A1").with_overrides({"M0": 2 * 24.3 / 0.9})
    assert reaching(six, "A1", sized) == []
