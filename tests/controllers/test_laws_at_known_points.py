"""Control laws at points where the answer follows from the paper's equations."""

import numpy as np
import pytest

from fara_drake.controllers.a4_global_fixed_time import A4Controller, A4Params, iota
from fara_drake.controllers.a5_mf_nfxtsmc import A5Controller, A5Params, a5_law
from fara_drake.controllers.shaping import kappa, kappa_rate, sig
from fara_drake.plant.model import ArmSpec
from fara_drake.plant.nominal import NominalModel

GAINS = A5Controller(A5Params(), 3, 1e-3).gains
HBAR = np.array([0.4, 0.8, 0.2])


def surface(e, edot):
    """s of eq (22) with Table 1's A5 values, written from the paper independently of the
    controller."""
    pexp = 1.25 ** np.sign(np.abs(e) - 1)
    z = 0.5 + 0.5 * np.exp(-6.0 * np.abs(e))
    return edot + 2 * 6.0 / z * np.abs(e) ** pexp * np.sign(e)


def test_kappa_at_zero_takes_the_linear_branch():
    assert kappa(0.0, 0.8) == 0.0 and kappa(0.0, 1.25) == 0.0
    assert kappa_rate(0.0, 0.3, 0.8) == 0.3 and kappa_rate(0.0, -2.0, 1.25) == -2.0
    # Off zero the nonlinear branch holds, and stays finite even very close to zero.
    assert kappa_rate(1e-12, 1.0, 0.8) == pytest.approx(0.8 * 1e-12**-0.2)
    assert kappa(-0.5, 0.8) == pytest.approx(-(0.5**0.8))


def test_a5_law_at_zero_error():
    edot = [0.1, -0.2, 0.0]
    _, s, psi = a5_law(GAINS, [0.0] * 3, edot, [0.0] * 3, [0.0] * 3)
    np.testing.assert_array_equal(s, edot)  # kappa(0) = 0
    np.testing.assert_allclose(psi, 2 * 6.0 * np.array(edot))  # z(0) = 1, kappa_dot = edot


@pytest.mark.parametrize(
    "e, edot",
    [
        ([0.3, -1.7, 0.002], [0.5, 0.2, -0.01]),
        ([1.2, -0.05, 2.5], [-3.0, 0.0, 1.0]),
        ([-0.6, 0.9, -1e-4], [0.01, -0.4, 0.02]),
    ],
)
def test_a5_law_obeys_the_reaching_law(e, edot):
    """With phi_hat = phi (exact TDE) the closed loop has s_dot = -phi_bar sign(s) - K[s]^w
    (eq 39 with phi_tilde = 0). s_dot is measured by differentiating the surface (22)
    along the motion the torque produces on Hbar qddot + phi = tau (eq 2)."""
    e, edot = np.array(e), np.array(edot)
    phi = np.array([3.0, -7.0, 1.5])
    qddot_d = np.array([0.5, -0.2, 0.1])
    tau, s, _ = a5_law(GAINS, e.tolist(), edot.tolist(), qddot_d.tolist(), phi.tolist())
    tau, s = np.array(tau), np.array(s)
    qddot = (tau - phi) / HBAR
    eddot = qddot_d - qddot
    h = 1e-7
    s_dot = (surface(e + h * edot, edot + h * eddot) - surface(e - h * edot, edot - h * eddot)) / (
        2 * h
    )
    delta = 0.5 + 0.5 * np.exp(-6.0 * np.abs(s))
    omega = 1.25 ** np.sign(np.abs(s) - 1)
    expected = -0.01 * np.sign(s) - 2 * 6.0 / delta * np.abs(s) ** omega * np.sign(s)
    np.testing.assert_allclose(s, surface(e, edot), rtol=1e-12)
    np.testing.assert_allclose(s_dot, expected, rtol=1e-5, atol=1e-6)


def test_a4_omega_is_c1_at_l():
    ctrl = A4Controller(A4Params(), NominalModel(ArmSpec(), 0.9), 1e-3)
    l = 0.002
    for side in (1, -1):
        e_in, e_out = [side * l * (1 - 1e-9)] * 3, [side * l * (1 + 1e-9)] * 3
        s_in, phi_in = ctrl.sliding_terms(e_in, [1.0] * 3)
        s_out, phi_out = ctrl.sliding_terms(e_out, [1.0] * 3)
        np.testing.assert_allclose(s_in, s_out, rtol=1e-6)  # omega continuous
        np.testing.assert_allclose(phi_in, phi_out, rtol=1e-6)  # omega_dot continuous
    i1, i2, i3 = iota(0.8, l)
    assert i1 * l + i2 * l * l + i3 * l**3 == pytest.approx(l**0.8)


def test_a4_sliding_terms_are_consistent():
    """phi4 is the time derivative of s - edot (so s has C6 e, reading 5 of paper-notes)."""
    ctrl = A4Controller(A4Params(), NominalModel(ArmSpec(), 0.9), 1e-3)
    e, edot, h = np.array([0.3, -0.001, 0.0015]), np.array([0.4, 0.2, -0.3]), 1e-8
    s_plus, _ = ctrl.sliding_terms((e + h * edot).tolist(), edot.tolist())
    s_minus, _ = ctrl.sliding_terms((e - h * edot).tolist(), edot.tolist())
    _, phi4 = ctrl.sliding_terms(e.tolist(), edot.tolist())
    np.testing.assert_allclose((np.array(s_plus) - s_minus) / (2 * h), phi4, rtol=1e-5)


def run_observer(scaling, xi, seconds, v0=0.0, max_substeps=32):
    """A4's observer on qddot = u + Xi with u = 0 and constant Xi, sampled every 1 ms."""
    params = A4Params(observer_scaling=scaling, observer_max_substeps=max_substeps)
    ctrl = A4Controller(params, NominalModel(ArmSpec(), 0.9), 1e-3)
    memory, v = [0.0] * 6, np.full(3, v0)
    estimates = []
    for _ in range(int(seconds / 1e-3)):
        memory = ctrl.observe(v.tolist(), memory[:3], memory[3:], [0.0] * 3)
        v = v + 1e-3 * xi
        estimates.append(memory[3:])
    return np.array(estimates)


def test_a4_observer_converges_to_a_constant_disturbance():
    xi = np.array([2.0, -5.0, 0.5])
    estimates = run_observer("time_scaled", xi, 0.5)
    # Discrete finite-time observers chatter at steady state: within 0.5 % here.
    np.testing.assert_allclose(estimates[-100:], np.tile(xi, (100, 1)), rtol=5e-3)


def test_a4_observer_substeps_keep_large_errors_stable():
    xi = np.array([2.0, -5.0, 0.5])
    with pytest.raises(OverflowError):  # one 1 ms Euler step blows up
        run_observer("time_scaled", xi, 0.2, v0=100.0, max_substeps=1)
    adaptive = run_observer("time_scaled", xi, 0.5, v0=100.0)
    np.testing.assert_allclose(adaptive[-100:], np.tile(xi, (100, 1)), rtol=5e-3)


def test_a4_observer_scalings():
    """As printed (o only inside the brackets) the integral channel is far slower."""
    xi = np.array([2.0, -5.0, 0.5])
    fast = run_observer("time_scaled", xi, 0.1)[-1]
    slow = run_observer("as_printed", xi, 0.1)[-1]
    assert np.max(np.abs(fast - xi) / np.abs(xi)) < 0.05
    assert np.max(np.abs(slow - xi) / np.abs(xi)) > 0.5


@pytest.mark.parametrize("x", [-2.0, -0.5, 0.0, 0.5, 2.0])
def test_sig_is_odd_and_keeps_sign(x):
    assert sig(x, 1.5) == pytest.approx(np.sign(x) * abs(x) ** 1.5)
    assert sig(-x, 0.7) == -sig(x, 0.7)
    assert sig(0.0, -0.4) == 0.0  # [0]^a = 0 even where |x|^a alone is singular
