"""A5's time-delay estimate (33)-(34) with its delay line, and A4's observer (52), driven
sample by sample through the systems' own periodic updates, against sequences computed by
hand in the test."""

import math

import numpy as np
import pytest
from paper_equations import paper_a4, paper_a5, spow

from fara_drake.controllers.a4_global_fixed_time import A4Controller, A4Params
from fara_drake.controllers.a5_mf_nfxtsmc import A5Controller, A5Params, tde_estimate
from fara_drake.errors import InputError
from fara_drake.plant.model import ArmSpec
from fara_drake.plant.nominal import NominalModel

T = 1e-3
HBAR = np.array([0.4, 0.8, 0.2])


class Driver:
    """One context of a controller, updated sample by sample with inputs given by hand."""

    def __init__(self, system):
        self.system = system
        self.context = system.CreateDefaultContext()

    def step(self, t, state, reference):
        context = self.context
        context.SetTime(t)
        self.system.GetInputPort("state").FixValue(context, np.asarray(state, dtype=float))
        self.system.GetInputPort("reference").FixValue(context, np.asarray(reference, dtype=float))
        context.SetDiscreteState(self.system.EvalUniquePeriodicDiscreteUpdate(context))
        return self.system.GetOutputPort("torque").Eval(context).copy()

    def memory(self):
        return self.context.get_discrete_state(2).CopyToVector()


# ---------------------------------------------------------------- TDE, eqs (33)-(34)


def q_sequence(steps):
    """Joint positions with a non-zero, changing second difference."""
    k = np.arange(steps)[:, None]
    return 0.1 * np.sin(0.3 * k + np.array([0.0, 1.0, 2.0])) + 1e-3 * k**2 * [1, -2, 3]


def a_sequence(steps):
    k = np.arange(steps)[:, None]
    return np.cos(0.7 * k + np.array([0.5, 1.5, 2.5])) * [2.0, -1.0, 3.0]


@pytest.mark.parametrize("periods, P", [(1, 0.002), (2, 0.004), (2, 0.0055), (3, 0.006)])
def test_tde_delay_line_matches_eq_33_34(periods, P):
    """With the reference equal to the state (e = edot = 0, so s = psi = 0 and the reaching
    law (38) is zero), eq (37) leaves tau_k = phi_hat_k + Hbar qddot_d,k, and
    phi_hat_k = tau_(k-d) - [t_k > P] Hbar (q_k - 2 q_(k-d) + q_(k-2d)) / j^2,
    d = j / T samples; the torque before the first sample is zero."""
    j = periods * T
    ctrl = A5Controller(A5Params(j=j, P=P), 3, T)
    steps = 14
    q, qddot_d = q_sequence(steps), a_sequence(steps)
    v = np.full(3, 0.05)
    driver = Driver(ctrl)
    measured = [
        driver.step(k * T, np.r_[q[k], v], np.r_[q[k], v, qddot_d[k]]) for k in range(steps)
    ]
    expected = []
    for k in range(steps):
        tau_delayed = expected[k - periods] if k >= periods else np.zeros(3)
        phi_hat = tau_delayed.copy()
        if k * T > P + 1e-12:  # eq (34): the delayed acceleration is 0 while t <= P
            phi_hat -= HBAR * (q[k] - 2 * q[k - periods] + q[k - 2 * periods]) / j**2
        expected.append(phi_hat + HBAR * qddot_d[k])
    np.testing.assert_allclose(measured, expected, rtol=1e-11, atol=1e-9)
    # The estimate really switches on: the acceleration term is large after P.
    first = int(math.floor(P / T + 1e-9)) + 1
    assert np.all(np.abs(q[first] - 2 * q[first - periods] + q[first - 2 * periods]) > 1e-6)


def test_tde_by_hand_one_period():
    """j = T = 1 ms, P = 2 ms, joint 1 with Hbar = 0.4 and qddot_d = 0:
    k = 0, 1, 2 (t <= P): tau = phi_hat = tau_(k-1) = 0.
    k = 3: phi_hat = 0 - 0.4 (q3 - 2 q2 + q1) / 1e-6 = -0.4 (0.004 - 0.004 + 0.001) / 1e-6
    = -400 with q = 0, 0.001, 0.002, 0.004 (second difference 0.001).
    k = 4, q4 = 0.004: phi_hat = -400 - 0.4 (0.004 - 0.008 + 0.002) / 1e-6 = -400 + 800 = 400."""
    driver = Driver(A5Controller(A5Params(), 3, T))
    qs = [0.0, 0.001, 0.002, 0.004, 0.004]
    taus = [
        driver.step(k * T, [x, 0, 0, 0, 0, 0], [x, 0, 0, 0, 0, 0, 0, 0, 0])[0]
        for k, x in enumerate(qs)
    ]
    assert taus == pytest.approx([0.0, 0.0, 0.0, -400.0, 400.0], abs=1e-9)


def test_tde_switch_time_is_decided_on_the_sample_not_the_float():
    """t = P is still 'not started', even with the clock a hair past it (1e-13 s)."""
    args = ([1.0, 2.0], [0.4, 0.8], [0.3, 0.1], [0.2, 0.05], [0.0, 0.2], 1e-3)
    assert tde_estimate(*args, started=False) == [1.0, 2.0]
    by_hand = [1.0 - 0.4 * (0.3 - 0.4 + 0.0) / 1e-6, 2.0 - 0.8 * (0.1 - 0.1 + 0.2) / 1e-6]
    assert tde_estimate(*args, started=True) == pytest.approx(by_hand, rel=1e-12)
    for t, started in (
        (0.002, False),
        (0.002 + 1e-13, False),
        (0.002 - 1e-13, False),
        (0.003, True),
    ):
        driver = Driver(A5Controller(A5Params(), 3, T))
        tau = driver.step(t, [1e-3, 0, 0, 0, 0, 0], [1e-3, 0, 0, 0, 0, 0, 0, 0, 0])
        # memory is empty, so the second difference is q_t = 1e-3: phi_hat = -0.4 (1e-3) / j^2.
        assert tau[0] == pytest.approx(-400.0 if started else 0.0, abs=1e-9), t


def test_a5_update_with_tracking_error_uses_the_estimate():
    """One update at t = 3 ms after three samples: the law (36)-(38) at e = q_d - q,
    edot = qdot_d - qdot, with phi_hat from the delay line computed by hand."""
    driver = Driver(A5Controller(A5Params(), 3, T))
    q = q_sequence(4)
    v = np.array([0.1, -0.2, 0.3])
    taus = [driver.step(k * T, np.r_[q[k], v], np.r_[q[k], v, 0, 0, 0]) for k in range(3)]
    q_d, v_d, a_d = q[3] + [0.05, -0.3, 1.2], v + [0.2, 0.1, -0.5], np.array([0.3, 0.2, -0.1])
    tau = driver.step(3 * T, np.r_[q[3], v], np.r_[q_d, v_d, a_d])
    phi_hat = taus[2] - HBAR * (q[3] - 2 * q[2] + q[1]) / T**2
    expected, _, _ = paper_a5(A5Params(), q_d - q[3], v_d - v, a_d, phi_hat)
    np.testing.assert_allclose(tau, expected, rtol=1e-11)


def test_delay_must_be_whole_periods():
    with pytest.raises(InputError, match="j = 0.0015 must be a whole number of control periods"):
        A5Controller(A5Params(j=0.0015, P=0.003), 3, T)
    with pytest.raises(InputError, match="j = 0.0005"):
        A5Controller(A5Params(j=0.0005, P=0.002), 3, T)
    with pytest.raises(InputError, match="j = 0.001 must be a whole number"):  # 1e-9 s off
        A5Controller(A5Params(j=1.000001e-3, P=0.003), 3, T)
    assert A5Controller(A5Params(j=0.003, P=0.006), 3, T).k == 3
    assert A5Controller(A5Params(j=3 * 0.1, P=0.6), 3, 0.1).k == 3  # 0.30000000000000004


# ---------------------------------------------------------------- A4's observer, eq (52)

OBSERVER = dict(
    C8=(5.0, 6.0, 4.5),
    C9=(5.0, 8.0, 3.0),
    theta8=(0.8, 0.7, 0.9),
    theta9=(1.2, 1.3, 1.1),
    o=(0.01, 0.02, 0.05),
)


def paper_observer(p, v, a, x2, xi, scaling="time_scaled", max_substeps=32):
    """Explicit Euler of eq (52) over the samples: d/dt x2_hat = C8([u]^th8 + [u]^th9) + Xi_hat
    + a, d/dt Xi_hat = C9' ([u]^(2 th8 - 1) + [u]^(2 th9 - 1)), u = (qdot - x2_hat) / o, with
    C9' = C9 / o (the observer in time t/o, paper-notes reading 7) or C9 as printed.
    Each 1 ms sample takes n Euler steps, n the least with (T/n) * (the theta9 channel's
    gain C8 th9 |u|^(th9-1) / o) <= 1, at most max_substeps. Returns the (x2, Xi) history."""
    C8, C9, th8, th9, o = (
        np.asarray(p[k], dtype=float) for k in ("C8", "C9", "theta8", "theta9", "o")
    )
    rate = C9 / o if scaling == "time_scaled" else C9
    x2, xi = np.array(x2, dtype=float), np.array(xi, dtype=float)
    history = []
    for vk, ak in zip(v, a):
        gain = C8 * th9 * (np.abs(vk - x2) / o) ** (th9 - 1) / o
        n = np.minimum(max_substeps, np.maximum(1, np.ceil(T * gain))).astype(int)
        for i in range(3):
            h = T / n[i]
            for _ in range(n[i]):
                u = (vk[i] - x2[i]) / o[i]
                dx2 = C8[i] * (spow(u, th8[i]) + spow(u, th9[i])) + xi[i] + ak[i]
                dxi = rate[i] * (spow(u, 2 * th8[i] - 1) + spow(u, 2 * th9[i] - 1))
                x2[i], xi[i] = x2[i] + h * dx2, xi[i] + h * dxi
        history.append(np.r_[x2, xi])
    return np.array(history)


def observer_inputs(steps, v0):
    t = np.arange(steps)[:, None] * T
    v = v0 * np.exp(-8 * t) + 0.05 * np.sin(40 * t + np.array([0.0, 1.0, 2.0]))
    a = 0.3 * np.cos(25 * t + np.array([0.5, 0.0, -0.5])) + np.array([2.0, -5.0, 0.5])
    return v, a


def code_observer(params, v, a, memory=None):
    ctrl = A4Controller(params, NominalModel(ArmSpec(), 0.9), T)
    memory = [0.0] * 6 if memory is None else list(memory)
    history = []
    for vk, ak in zip(v, a):
        memory = ctrl.observe(vk.tolist(), memory[:3], memory[3:], ak.tolist())
        history.append(memory)
    return np.array(history)


@pytest.mark.parametrize("scaling", ["time_scaled", "as_printed"])
@pytest.mark.parametrize("v0", [0.0, 3.0])  # 3 rad/s: Euler sub-steps in the first samples
def test_observer_transient_matches_an_independent_euler_integration(scaling, v0):
    steps = 120
    v, a = observer_inputs(steps, v0)
    params = A4Params(observer_scaling=scaling, **OBSERVER)
    expected = paper_observer(OBSERVER, v, a, np.zeros(3), np.zeros(3), scaling)
    measured = code_observer(params, v, a)
    np.testing.assert_allclose(measured, expected, rtol=1e-9, atol=1e-12)
    # A transient, not a steady state: Xi_hat is still far from its input's mean.
    assert np.max(np.abs(expected[-1, 3:] - [2.0, -5.0, 0.5])) > 0.05


@pytest.mark.parametrize(
    "name, factor", [("theta8", 0.95), ("theta9", 1.03), ("C8", 1.02), ("C9", 1.02), ("o", 1.02)]
)
def test_observer_transient_depends_on_every_observer_parameter(name, factor):
    """The transient above would notice a wrong exponent or gain: a 2-5 % change of any one
    moves x2_hat or Xi_hat after 120 samples far beyond the tolerance used there."""
    v, a = observer_inputs(120, 3.0)
    base = paper_observer(OBSERVER, v, a, np.zeros(3), np.zeros(3))[-1]
    changed = dict(OBSERVER, **{name: tuple(factor * x for x in OBSERVER[name])})
    moved = paper_observer(changed, v, a, np.zeros(3), np.zeros(3))[-1]
    assert np.max(np.abs(moved - base) / (np.abs(base) + 1e-3)) > 1e-4


def signed(x, a):
    return math.copysign(abs(x) ** a, x)


def test_observer_substep_counts_by_hand():
    """Table 1 (C8 = 2 sqrt 6, theta9 = 1.2, o = 0.01): the theta9 channel's gain at
    |qdot - x2_hat| = E is C8 (1.2) (E / 0.01)^0.2 / 0.01, so T gain = 0.5879 (100 E)^0.2:
    E = 0.1: 0.932 (one step); E = 1: 1.477 (two); E = 50: 3.229 (four). A sample's result
    equals that many Euler steps of h = T / n, computed here by hand."""
    ctrl = A4Controller(A4Params(), NominalModel(ArmSpec(), 0.9), T)
    C8, o = 2 * math.sqrt(6), 0.01
    for error, n in ((0.1, 1), (1.0, 2), (50.0, 4)):
        assert T * C8 * 1.2 * (error / o) ** 0.2 / o == pytest.approx(
            {1: 0.932, 2: 1.477, 4: 3.229}[n], abs=1e-3
        )
        x2, xi, a, h = 0.0, 0.3, -1.0, T / n
        for _ in range(n):
            u = (error - x2) / o  # may change sign: an Euler step can overshoot
            dx2 = C8 * (signed(u, 0.8) + signed(u, 1.2)) + xi + a
            dxi = 5.0 / o * (signed(u, 0.6) + signed(u, 1.4))
            x2, xi = x2 + h * dx2, xi + h * dxi
        out = ctrl.observe([error] * 3, [0.0] * 3, [0.3] * 3, [a] * 3)
        assert out[0] == pytest.approx(x2, rel=1e-12) and out[3] == pytest.approx(xi, rel=1e-12)


def test_observer_single_step_limit_is_where_h_gain_is_one():
    """Just above the limit |qdot - x2_hat| where T * gain = 1 a sample takes two steps,
    just below it one. E* = o (o / (T C8 theta9))^(1/(theta9 - 1)) = 0.1424 rad/s here."""
    ctrl = A4Controller(A4Params(), NominalModel(ArmSpec(), 0.9), T)
    C8, o = 2 * math.sqrt(6), 0.01
    limit = o * (o / (T * C8 * 1.2)) ** 5
    assert limit == pytest.approx(0.1424, abs=1e-4)
    for error, n in ((limit * 0.99, 1), (limit * 1.01, 2)):
        x2, xi, h = 0.0, 0.0, T / n
        for _ in range(n):
            u = (error - x2) / o
            x2, xi = (
                x2 + h * (C8 * (signed(u, 0.8) + signed(u, 1.2)) + xi),
                xi + h * 5.0 / o * (signed(u, 0.6) + signed(u, 1.4)),
            )
        out = ctrl.observe([error] * 3, [0.0] * 3, [0.0] * 3, [0.0] * 3)
        assert out[0] == pytest.approx(x2, rel=1e-12) and out[3] == pytest.approx(xi, rel=1e-12)


@pytest.mark.parametrize("qdot, x2_hat", [(0.1, -0.1), (-0.3, 0.25), (1.0, 0.9), (-4.0, -0.5)])
def test_observer_substeps_follow_the_estimate_error_not_the_velocity(qdot, x2_hat):
    """The sub-step count depends on |qdot - x2_hat| only: with an estimate of the opposite
    sign (|qdot + x2_hat| small, |qdot - x2_hat| past the 0.1424 rad/s limit) a sample still
    takes two steps; with one close to qdot, one."""
    v, a = np.array([[qdot] * 3]), np.array([[0.4, -0.2, 1.0]])
    x2, xi = np.full(3, x2_hat), np.array([0.5, -1.0, 2.0])
    table1 = dict(
        C8=(2 * math.sqrt(6),) * 3,
        C9=(5.0,) * 3,
        theta8=(0.8,) * 3,
        theta9=(1.2,) * 3,
        o=(0.01,) * 3,
    )
    expected = paper_observer(table1, v, a, x2, xi)[-1]
    measured = code_observer(A4Params(), v, a, np.r_[x2, xi])[-1]
    np.testing.assert_allclose(measured, expected, rtol=1e-12)


def test_a4_update_feeds_the_observer_the_applied_acceleration():
    """Through the system's periodic update: the observer's input a of eq (52) is
    Hhat^-1 (tau - Vhat qdot - ghat) = qddot_d + w - Xi_hat, with tau held over the sample;
    the memory after N updates is the independent Euler integration of that sequence."""
    params = A4Params(**OBSERVER)
    driver = Driver(A4Controller(params, NominalModel(ArmSpec(), 0.9), T))
    steps = 40
    k = np.arange(steps)[:, None]
    q = 0.1 + 0.01 * np.sin(0.2 * k + [0.0, 1.0, 2.0])
    v = 0.02 * np.cos(0.2 * k + [0.0, 1.0, 2.0])
    q_d, v_d = q + 0.002 * np.cos(0.1 * k), v + 0.01
    a_d = 0.5 * np.sin(0.3 * k + [0.0, 0.5, 1.0])
    memory = np.zeros(6)
    for i in range(steps):
        driver.step(i * T, np.r_[q[i], v[i]], np.r_[q_d[i], v_d[i], a_d[i]])
        w, _ = paper_a4(params, q_d[i] - q[i], v_d[i] - v[i])
        acceleration = a_d[i] + w - memory[3:]
        memory = paper_observer(OBSERVER, [v[i]], [acceleration], memory[:3], memory[3:])[-1]
    np.testing.assert_allclose(driver.memory(), memory, rtol=1e-9, atol=1e-12)
    assert np.max(np.abs(memory[3:])) > 1.0  # the estimate has moved well away from zero
