"""A1-A5 and CTC against values computed by hand from the paper's equations.

Every expectation here is either a number worked out in a comment or an independent numpy
transcription of the printed equation (vectorised over the joints, written from the paper,
sharing no code with fara_drake). The gains differ per joint and per parameter, so a law
that picks up the wrong gain, exponent or joint gives a different number."""

import math

import numpy as np
import pytest
from paper_equations import (
    paper_a1,
    paper_a2,
    paper_a3,
    paper_a4,
    paper_a5,
    paper_inverse_dynamics,
)

from fara_drake.controllers import make_controller
from fara_drake.controllers.a1_smc import A1Controller, A1Params
from fara_drake.controllers.a2_finite_time import A2Controller, A2Params
from fara_drake.controllers.a3_approx_fixed_time import A3Controller, A3Params
from fara_drake.controllers.a4_global_fixed_time import A4Controller, A4Params
from fara_drake.controllers.a5_mf_nfxtsmc import A5Controller, A5Params, a5_law
from fara_drake.controllers.ctc import CTCParams
from fara_drake.controllers.shaping import adaptive_exponent, sign
from fara_drake.errors import InputError, ParameterError, SimulationDiverged
from fara_drake.plant.model import ArmSpec
from fara_drake.plant.nominal import NominalModel

T = 1e-3


# ---------------------------------------------------------------- parameter sets

P1 = A1Params(C0=(2.0, 3.0, 4.0), M0=(10.0, 11.0, 12.0), M1=(5.0, 6.0, 7.0))
P2 = A2Params(
    C1=(5.0, 6.0, 7.0),
    C2=(0.7, 0.8, 0.9),
    theta1=(1.3, 1.2, 1.15),
    theta2=(1.08, 1.1, 1.05),
    M0=(9.0, 10.0, 11.0),
    M1=(4.0, 6.0, 8.0),
)
P3 = A3Params(
    C3=(5.0, 6.0, 7.0),
    C4=(3.0, 4.0, 8.0),
    theta3=(0.7, 0.8, 0.9),
    theta4=(1.1, 1.3, 1.2),
    zeta=(0.002, 0.01, 0.05),
    M0=(9.0, 10.0, 11.0),
    M2=(4.0, 6.0, 8.0),
    chi2=(1.1, 1.3, 1.5),
)
P4 = A4Params(
    C5=(5.0, 6.0, 7.0),
    C6=(2.0, 3.0, 4.0),
    C7=(6.0, 8.0, 9.0),
    theta5=(1.1, 1.3, 1.2),
    theta7=(0.8, 0.7, 0.9),
    l=(0.002, 0.01, 0.05),
    M3=(0.05, 0.1, 0.2),
    M4=(3.0, 4.0, 5.0),
    M5=(2.0, 3.0, 6.0),
    M6=(1.0, 3.0, 7.0),
    chi4=(1.1, 1.4, 1.2),
    chi6=(0.8, 0.6, 0.7),
)
P5 = A5Params(
    a=(6.0, 5.0, 4.0),
    vartheta=(0.5, 0.3, 0.7),
    varsigma=(6.0, 2.0, 1.0),
    alpha=(1.25, 1.5, 1.1),
    phi_bar=(0.01, 0.02, 0.05),
    b=(6.0, 3.0, 8.0),
    mu=(0.5, 0.2, 0.8),
    epsilon=(6.0, 1.0, 3.0),
    lambda_=(1.25, 1.6, 2.5),
    Hbar=(0.4, 0.8, 0.2),
)


@pytest.fixture(scope="module")
def nominal():
    return NominalModel(ArmSpec(), 0.9)


@pytest.fixture(scope="module")
def laws(nominal):
    return {
        "A1": (A1Controller(P1, nominal, T), P1, paper_a1),
        "A2": (A2Controller(P2, nominal, T), P2, paper_a2),
        "A3": (A3Controller(P3, nominal, T), P3, paper_a3),
        "A4": (A4Controller(P4, nominal, T), P4, paper_a4),
    }


# Per joint (e, edot); the zeta / l edges of joints 1-3 are 0.002, 0.01, 0.05.
POINTS = {
    "far": ([0.3, -0.7, 1.5], [0.5, 0.2, -1.0]),
    "far, error and rate opposed": ([-0.2, 0.4, -1.2], [0.9, -2.0, 0.3]),
    "small": ([0.001, -0.005, 0.02], [-0.03, 0.01, 0.2]),
    "at the edges": ([0.002, -0.01, 0.05], [0.04, -0.3, 0.01]),
    "zero error": ([0.0, 0.0, 0.0], [0.2, -0.1, 0.05]),
    "zero rate": ([0.03, -0.4, 0.001], [0.0, 0.0, 0.0]),
    "at rest on s = 0": ([0.0, 0.0, 0.0], [0.0, 0.0, 0.0]),
}


@pytest.mark.parametrize("point", POINTS)
@pytest.mark.parametrize("method", ["A1", "A2", "A3", "A4"])
def test_virtual_acceleration_and_surface(laws, method, point):
    ctrl, params, paper = laws[method]
    e, edot = (np.array(x) for x in POINTS[point])
    w, s = ctrl.virtual_acceleration(e.tolist(), edot.tolist())
    w_ref, s_ref = paper(params, e, edot)
    np.testing.assert_allclose(s, s_ref, rtol=1e-12, atol=1e-14)
    np.testing.assert_allclose(w, w_ref, rtol=1e-12, atol=1e-12)


def test_a1_by_hand_at_table1():
    """C0 = 6, M0 = 10, M1 = 6. Joint 1: s = 0.05 + 6 (0.1) = 0.65, w = 6 (0.05) + 10 + 6 (0.65)
    = 14.2. Joint 2: s = 0.3 - 1.2 = -0.9, w = 1.8 - 10 - 5.4 = -13.6. Joint 3 sits on s = 0
    (-3 + 6 (0.5)), where sign(0) = 0: w = 6 (-3) = -18."""
    ctrl = A1Controller(A1Params(), NominalModel(ArmSpec(), 0.9), T)
    w, s = ctrl.virtual_acceleration([0.1, -0.2, 0.5], [0.05, 0.3, -3.0])
    assert s == pytest.approx([0.65, -0.9, 0.0], abs=1e-15)
    assert w == pytest.approx([14.2, -13.6, -18.0], abs=1e-13)


def test_a2_by_hand_at_table1():
    """C1 = 6, C2 = 0.8, theta1 = 1.1, theta2 = 1.08, M0 = 10, M1 = 6, at e = 1, edot = 1:
    s = 1 + 6 + 0.8 = 7.8; phi2 = (1 + 6 (1.1)) / (0.8 (1.08)) = 7.6 / 0.864;
    w = phi2 + 10 + 6 (7.8)."""
    ctrl = A2Controller(A2Params(), NominalModel(ArmSpec(), 0.9), T)
    w, s = ctrl.virtual_acceleration([1.0, -1.0, 0.0], [1.0, -1.0, 0.0])
    assert s == pytest.approx([7.8, -7.8, 0.0], rel=1e-14)
    assert w == pytest.approx([7.6 / 0.864 + 56.8, -(7.6 / 0.864 + 56.8), 0.0], rel=1e-14)


def test_a3_branch_edge_at_zeta():
    """At |e| = zeta (0.002) eq (50) takes the outer branch: v_dot = theta3 |e|^(theta3-1) edot,
    not zeta^(theta3-1) edot (v itself is continuous there). theta3 = 0.8, C3 = 6, so
    phi3 differs between the branches by C3 (1 - theta3) zeta^-0.2 edot."""
    ctrl = A3Controller(A3Params(), NominalModel(ArmSpec(), 0.9), T)
    zeta, edot = 0.002, 0.1
    slope = zeta**-0.2
    for e in (zeta, -zeta):
        _, s = ctrl.virtual_acceleration([e] * 3, [edot] * 3)
        v = math.copysign(zeta**0.8, e)
        assert s[0] == pytest.approx(edot + 6 * v + 6 * math.copysign(zeta**1.1, e), rel=1e-14)
    w_on, s_on = ctrl.virtual_acceleration([zeta] * 3, [edot] * 3)
    w_in, s_in = ctrl.virtual_acceleration([zeta * (1 - 1e-12)] * 3, [edot] * 3)
    assert s_on[0] == pytest.approx(s_in[0], rel=1e-9)  # v continuous
    jump = 6 * (1 - 0.8) * slope * edot
    assert w_in[0] - w_on[0] == pytest.approx(jump, rel=1e-6)  # v_dot jumps on the edge


def test_a4_omega_branch_at_l_and_inside():
    """Inside |e| < l, omega = iota1 e + iota2 |e| e + iota3 e^3; at theta7 = 0.8 the printed
    iotas are 1.32 l^-0.2, -0.44 l^-1.2, 0.12 l^-2.2 and omega(l) = (1.32 - 0.44 + 0.12) l^0.8
    = l^0.8: the branches meet at the edge. C5 = C6 = C7 = 6, theta5 = 1.1."""
    ctrl = A4Controller(A4Params(), NominalModel(ArmSpec(), 0.9), T)
    l = 0.002
    i1, i2, i3 = 1.32 * l**-0.2, -0.44 * l**-1.2, 0.12 * l**-2.2
    for e in (l / 2, -l / 4):
        edot = 0.3
        s, phi4 = ctrl.sliding_terms([e] * 3, [edot] * 3)
        omega = i1 * e + i2 * abs(e) * e + i3 * e**3
        omega_dot = (i1 + 2 * i2 * abs(e) + 3 * i3 * e * e) * edot
        sig5 = math.copysign(abs(e) ** 1.1, e)
        assert s[0] == pytest.approx(edot + 6 * sig5 + 6 * e + 6 * omega, rel=1e-12)
        assert phi4[0] == pytest.approx(
            6 * 1.1 * abs(e) ** 0.1 * edot + 6 * edot + 6 * omega_dot, rel=1e-12
        )
    s, phi4 = ctrl.sliding_terms([l, -l, 0.0], [0.3, 0.3, 0.3])
    assert s[0] == pytest.approx(0.3 + 6 * l**1.1 + 6 * l + 6 * l**0.8, rel=1e-12)
    assert s[1] == pytest.approx(0.3 - 6 * l**1.1 - 6 * l - 6 * l**0.8, rel=1e-12)
    assert phi4[0] == pytest.approx(0.3 * (6 * 1.1 * l**0.1 + 6 + 6 * 0.8 * l**-0.2), rel=1e-12)
    # e = 0: omega = 0 and omega_dot = iota1 edot, the linear part.
    assert s[2] == 0.3 and phi4[2] == pytest.approx(0.3 * (6 + 6 * i1), rel=1e-12)


# ---------------------------------------------------------------- A5

A5_POINTS = {
    "far": ([1.3, -2.0, 1.7], [0.5, 0.2, -1.0]),
    "on |e| = 1": ([1.0, -1.0, 1.0], [0.2, 0.3, -0.4]),
    "near": ([0.3, -0.05, 0.002], [-0.4, 0.6, 0.01]),
    "zero error, |s| = 1": ([0.0, 0.0, 0.0], [1.0, -1.0, 0.5]),
    "zero error and rate": ([0.0, 0.0, 0.0], [0.0, 0.0, 0.0]),
    "s far from 1": ([0.01, -0.6, 0.0], [-0.3, 5.0, -2.0]),
}


@pytest.mark.parametrize("point", A5_POINTS)
def test_a5_law_by_hand(point):
    e, edot = (np.array(x) for x in A5_POINTS[point])
    qddot_d, phi_hat = np.array([0.5, -0.2, 0.1]), np.array([3.0, -7.0, 1.5])
    gains = A5Controller(P5, 3, T).gains
    tau, s, psi = a5_law(gains, e.tolist(), edot.tolist(), qddot_d.tolist(), phi_hat.tolist())
    tau_ref, s_ref, psi_ref = paper_a5(P5, e, edot, qddot_d, phi_hat)
    np.testing.assert_allclose(s, s_ref, rtol=1e-12, atol=1e-15)
    np.testing.assert_allclose(psi, psi_ref, rtol=1e-12, atol=1e-15)
    np.testing.assert_allclose(tau, tau_ref, rtol=1e-12, atol=1e-12)


def test_a5_on_the_unit_circle_the_exponent_is_one():
    """On |e| = 1, p = alpha^sign(0) = 1, so kappa_dot = edot (alpha would give 1.25 edot).
    Table 1, e = 1, edot = 0.2, phi_hat = qddot_d = 0: z = 0.5 + 0.5 e^-6,
    z_dot = -6 (0.5) e^-6 (0.2), psi = (2 (6) / z^2)(0.2 z - z_dot)."""
    gains = A5Controller(A5Params(), 3, T).gains
    _, s, psi = a5_law(gains, [1.0, -1.0, 0.5], [0.2, 0.2, 0.2], [0.0] * 3, [0.0] * 3)
    z = 0.5 + 0.5 * math.exp(-6.0)
    z_dot = -6 * 0.5 * math.exp(-6.0) * 0.2
    assert psi[0] == pytest.approx(12 / z**2 * (0.2 * z - z_dot), rel=1e-13)
    # kappa and z_dot both flip sign with e: psi is even in e.
    assert psi[1] == pytest.approx(psi[0], rel=1e-15)
    assert s[0] == pytest.approx(0.2 + 12 / z, rel=1e-14)
    assert [adaptive_exponent(x, 1.25) for x in (1.0, -1.0, 1.5, 0.5)] == [1.0, 1.0, 1.25, 0.8]


def test_a5_torque_by_hand_at_zero_error():
    """e = 0, edot = 0.1 (Table 1): s = 0.1, psi = 2a edot = 1.2 (z(0) = 1, kappa_dot = edot),
    K = 12 / (0.5 + 0.5 e^-0.6), omega = 1/1.25;
    tau = phi_hat + Hbar (qddot_d + 1.2 + 0.01 + K 0.1^0.8)."""
    gains = A5Controller(A5Params(), 3, T).gains
    tau, s, psi = a5_law(gains, [0.0] * 3, [0.1] * 3, [0.5] * 3, [2.0] * 3)
    K = 12 / (0.5 + 0.5 * math.exp(-0.6))
    expected = [2.0 + h * (0.5 + 1.2 + 0.01 + K * 0.1**0.8) for h in (0.4, 0.8, 0.2)]
    assert s == pytest.approx([0.1] * 3, abs=0) and psi == pytest.approx([1.2] * 3, rel=1e-14)
    assert tau == pytest.approx(expected, rel=1e-14)


def test_sign_and_sign_power_at_zero():
    assert [sign(x) for x in (-2.0, -0.0, 0.0, 1e-300)] == [-1.0, 0.0, 0.0, 1.0]


# ---------------------------------------------------------------- the sampled systems


def update(system, t, state, reference, memory=None):
    """One periodic update of a controller at time t: (torque, sliding_surface, memory)."""
    context = system.CreateDefaultContext()
    if memory is not None:
        context.SetDiscreteState(2, memory)
    context.SetTime(t)
    system.GetInputPort("state").FixValue(context, np.asarray(state, dtype=float))
    system.GetInputPort("reference").FixValue(context, np.asarray(reference, dtype=float))
    context.SetDiscreteState(system.EvalUniquePeriodicDiscreteUpdate(context))
    out = [system.GetOutputPort(name).Eval(context) for name in ("torque", "sliding_surface")]
    groups = context.num_discrete_state_groups()
    return out[0], out[1], context.get_discrete_state(2).CopyToVector() if groups > 2 else None


Q, V = np.array([0.1, 0.3, -0.8]), np.array([0.3, -0.2, 0.5])
Q_D, V_D, A_D = np.array([0.15, 0.2, -0.7]), np.array([0.1, 0.1, -0.3]), np.array([0.4, -0.6, 1.1])


@pytest.mark.parametrize("method", ["A1", "A2", "A3", "A4"])
def test_model_based_torque_is_eq_46_form(laws, method):
    """tau = Hhat (qddot_d + w) + Vhat qdot + ghat with e = q_d - q, edot = qdot_d - qdot (21),
    through the system's input ports and its periodic update (A4 with Xi_hat = 0)."""
    ctrl, params, paper = laws[method]
    tau, s, _ = update(ctrl, 0.0, np.r_[Q, V], np.r_[Q_D, V_D, A_D])
    w, s_ref = paper(params, Q_D - Q, V_D - V)
    np.testing.assert_allclose(s, s_ref, rtol=1e-12)
    np.testing.assert_allclose(tau, paper_inverse_dynamics(Q, V, A_D + w), rtol=1e-9, atol=1e-9)


def test_a4_torque_subtracts_the_disturbance_estimate(laws):
    """eq (56): the observer's Xi_hat enters as qddot_d + phi4 - Xi_hat + reaching."""
    ctrl, params, paper = laws["A4"]
    xi = np.array([1.5, -2.0, 0.7])
    tau, _, _ = update(ctrl, 0.0, np.r_[Q, V], np.r_[Q_D, V_D, A_D], np.r_[V, xi])
    w, _ = paper(params, Q_D - Q, V_D - V)
    np.testing.assert_allclose(
        tau, paper_inverse_dynamics(Q, V, A_D + w - xi), rtol=1e-9, atol=1e-9
    )


@pytest.mark.parametrize(
    "method, paper", [("A1", paper_a1), ("A2", paper_a2), ("A3", paper_a3), ("A4", paper_a4)]
)
def test_make_controller_passes_the_uncertainty_to_the_model(method, paper):
    """make_controller builds each model-based method on a nominal model scaled by the given
    factor (here 0.7), with Table 1's gains when no parameters are given."""
    ctrl = make_controller(method, None, scenario=_scenario(0.7))
    tau, _, _ = update(ctrl, 0.0, np.r_[Q, V], np.r_[Q_D, V_D, A_D])
    w, _ = paper(_table1(method), Q_D - Q, V_D - V)
    np.testing.assert_allclose(tau, paper_inverse_dynamics(Q, V, A_D + w, 0.7), rtol=1e-9)


def _scenario(model_uncertainty):
    from fara_drake.config.scenario import PAPER_CASES, apply_overrides

    return apply_overrides(
        PAPER_CASES["sinusoidal"], {"model_uncertainty": model_uncertainty, "control_period": T}
    )


def _table1(method):
    return {"A1": A1Params, "A2": A2Params, "A3": A3Params, "A4": A4Params}[method]()


def test_make_controller_for_the_model_free_method_and_wrong_parameters():
    a5 = make_controller("A5", None, scenario=_scenario(0.7))
    assert isinstance(a5, A5Controller) and a5.period == T
    with pytest.raises(ParameterError, match="A1 needs A1Params"):
        make_controller("A1", A5Params(), scenario=_scenario(0.9))


@pytest.mark.parametrize("steps", [0, -1, 2.5, True, "4"])
def test_a4_observer_substep_limit_must_be_a_whole_number(steps):
    with pytest.raises(InputError, match=f"observer_max_substeps = {steps!r} must be a whole"):
        A4Params(observer_max_substeps=steps)


def test_ctc_outer_loop():
    """tau = Hhat (qddot_d + kp e + kd edot + ki int e) + Vhat qdot + ghat with the state
    and the reference of the same sample; int e is the rectangle sum T (e_0 + ... e_(k-1))."""
    e, edot = Q_D - Q, V_D - V
    ctc = make_controller("CTC", CTCParams(), scenario=_scenario(0.9))
    tau, pd, integral = update(ctc, 0.0, np.r_[Q, V], np.r_[Q_D, V_D, A_D])
    np.testing.assert_allclose(
        tau, paper_inverse_dynamics(Q, V, A_D + 900 * e + 60 * edot), rtol=1e-9
    )
    np.testing.assert_allclose(pd, 900 * e + 60 * edot, rtol=1e-12)
    np.testing.assert_allclose(integral, T * e, rtol=1e-12)
    before = np.array([0.02, -0.01, 0.03])  # ki = 0 by default: the integral does not act
    later, _, _ = update(ctc, 0.5, np.r_[Q, V], np.r_[Q_D, V_D, A_D], memory=before)
    np.testing.assert_allclose(later, tau, rtol=1e-12)
    ctc = make_controller(
        "CTC",
        CTCParams(kp=(100.0, 200.0, 300.0), kd=5.0, ki=(40.0, 0.0, 7.0)),
        scenario=_scenario(0.9),
    )
    tau, _, integral = update(ctc, 0.5, np.r_[Q, V], np.r_[Q_D, V_D, A_D], memory=before)
    acceleration = (
        A_D
        + np.array([100.0, 200.0, 300.0]) * e
        + 5.0 * edot
        + np.array([40.0, 0.0, 7.0]) * before
    )
    np.testing.assert_allclose(tau, paper_inverse_dynamics(Q, V, acceleration), rtol=1e-9)
    np.testing.assert_allclose(integral, before + T * e, rtol=1e-12)


def test_ctc_reads_the_reference_of_its_own_sample():
    """In a closed loop the first torque (t = 0) acts on e(0), not on a zero reference."""
    from fara_drake.sim.simulation import simulate

    case = _scenario(0.9).replace(duration=0.002)
    run = simulate(case, "CTC")
    e0, edot0 = run.q_d[0] - run.q[0], run.v_d[0] - run.v[0]
    expected = paper_inverse_dynamics(run.q[0], run.v[0], run.a_d[0] + 900 * e0 + 60 * edot0)
    np.testing.assert_allclose(run.tau[0], expected, rtol=1e-9)


def test_a_failing_law_names_the_joint_with_the_largest_error():
    """Overflow inside the law (|e|^1.25 of 1e300) is a divergence on the joint with the
    largest |q_d - q| (joint 2 here; by |q_d + q| it would be joint 3)."""
    ctrl = A5Controller(A5Params(), 3, T)
    with pytest.raises(SimulationDiverged, match=r"t = 0.0030 s on joint 2: A5's control law"):
        update(ctrl, 0.003, [0.5, -1e300, 2e300, 0, 0, 0], [0.5, 1e300, -2.0] + [0.0] * 6)
    with pytest.raises(SimulationDiverged, match=r"joint 3: A5 computed a non-finite torque"):
        update(ctrl, 0.0, np.zeros(6), [0.0] * 6 + [0.0, 0.0, math.inf])


def test_controllers_sample_at_every_period_from_t_zero():
    """Digital control at t_k = k T (paper-notes, open choices): the first torque is computed
    at t = 0, the next at t = T, and held in between."""
    from pydrake.systems.analysis import Simulator

    ctrl = A1Controller(A1Params(), NominalModel(ArmSpec(), 0.9), T)
    simulator = Simulator(ctrl)
    context = simulator.get_mutable_context()
    ctrl.GetInputPort("state").FixValue(context, np.r_[Q, V])
    reference = ctrl.GetInputPort("reference").FixValue(context, np.r_[Q_D, V_D, A_D])
    w, _ = paper_a1(A1Params(), Q_D - Q, V_D - V)
    simulator.AdvanceTo(0.5 * T)
    first = paper_inverse_dynamics(Q, V, A_D + w)
    np.testing.assert_allclose(ctrl.GetOutputPort("torque").Eval(context), first, rtol=1e-9)
    reference.GetMutableData().set_value(np.r_[Q, V, A_D])  # e = edot = 0 from now on
    simulator.AdvanceTo(0.99 * T)
    np.testing.assert_allclose(ctrl.GetOutputPort("torque").Eval(context), first, rtol=1e-9)
    simulator.AdvanceTo(1.01 * T)
    np.testing.assert_allclose(
        ctrl.GetOutputPort("torque").Eval(context), paper_inverse_dynamics(Q, V, A_D), rtol=1e-9
    )


def test_period_must_be_positive(nominal):
    for period in (0.0, -1e-3, math.nan, math.inf):
        with pytest.raises(InputError, match="control_period = .*: must be a positive"):
            A1Controller(A1Params(), nominal, period)
