"""A5R's estimators of phi (issue 21, item 2): each function against values computed by
hand, the noise rule against a sampled filter, the parameter checks, and short closed
loops of each option."""

import functools
import math

import numpy as np
import pytest

from fara_drake.config.scenario import PAPER_CASES, apply_overrides
from fara_drake.controllers import estimators as est
from fara_drake.controllers import kalman
from fara_drake.controllers.a5r_robust import A5RController, A5RParams
from fara_drake.errors import InputError
from fara_drake.sim import metrics
from fara_drake.sim.simulation import simulate

T = 1e-3
SINUSOIDAL = PAPER_CASES["sinusoidal"]
NOISY = {"perturbations.noise_q": 6e-6, "perturbations.noise_v": 1e-3, "perturbations.seed": 1}


def test_third_difference_and_the_noise_average_by_hand():
    assert est.third_difference(8.0, 4.0, 2.0, 1.0) == 8 - 12 + 6 - 1
    assert est.third_difference(5.0, 4.0, 3.0, 2.0) == 0.0  # a ramp leaves nothing
    # 0.5 + 0.25 (2^2 / 20 - 0.5) = 0.5 - 0.075
    assert est.noise_variance(0.5, 2.0, 0.25) == pytest.approx(0.425, abs=1e-15)


def test_the_filter_noise_integral_is_the_beta_function():
    assert est.filter_noise_integral(3) == pytest.approx(3 * math.pi / 8, rel=1e-12)
    assert est.filter_noise_integral(4) == pytest.approx(math.pi / 16, rel=1e-12)
    with pytest.raises(ValueError, match="order >= 3"):
        est.filter_noise_integral(2)


def test_adaptive_time_constant_by_hand():
    # m = 3: variance of the filtered acceleration = sigma^2 T (3 pi / 8) / (2 pi tau^5)
    # = (3 / 16) sigma^2 T / tau^5 = target^2, so tau = (sigma sqrt(3 T / 16) / target)^(2/5).
    sigma, target = 6e-6, 0.073
    tau = (sigma * math.sqrt(3 * T / 16) / target) ** 0.4
    assert tau == pytest.approx(4.174e-3, rel=1e-3)  # about A5R's fixed 1/240 s
    got = est.adaptive_time_constant(sigma**2, T, 3, target, ceiling=1.0)
    assert got == pytest.approx(tau, rel=1e-12)
    assert est.adaptive_time_constant(sigma**2, T, 3, 0.01, ceiling=1 / 240) == 1 / 240
    assert est.adaptive_time_constant(0.0, T, 3, 0.01, ceiling=1 / 240) == 0.0


def test_the_noise_rule_holds_for_the_sampled_filter():
    """White position noise through eq (34) and three equal first-order stages of the tau
    the rule gives: the measured acceleration noise is the target to within 10 %."""
    sigma, target = 6e-6, 0.02
    tau = est.adaptive_time_constant(sigma**2, T, 3, target, ceiling=1.0)
    beta = 1 - math.exp(-T / tau)
    noise = np.random.default_rng(0).normal(0.0, sigma, 200_000)
    x = (noise[2:] - 2 * noise[1:-1] + noise[:-2]) / T**2
    for _ in range(3):
        y, out = 0.0, np.empty_like(x)
        for i, v in enumerate(x):
            y += beta * (v - y)
            out[i] = y
        x = out
    assert np.std(x[1000:]) == pytest.approx(target, rel=0.1)


def test_the_noise_estimate_measures_white_noise():
    """The average of d3^2 / 20 over white noise of std sigma is sigma^2."""
    sigma = 6e-6
    q = np.random.default_rng(1).normal(0.0, sigma, 20_000) + 0.3 * np.arange(20_000) * T
    v = 0.0
    for k in range(3, len(q)):
        v = est.noise_variance(
            v, est.third_difference(q[k], q[k - 1], q[k - 2], q[k - 3]), 1 - math.exp(-T / 0.1)
        )
    assert math.sqrt(v) == pytest.approx(sigma, rel=0.15)


def test_levant_two_steps_by_hand():
    l2, l1, l0 = 2.0, 1.5 * math.sqrt(2.0), 1.1  # Levant (2003), n = 2
    z = est.levant_step((0.0, 0.0, 0.0), 1.0, 0.0, 1.0, 0.1)
    # e = -1: v0 = 0 + l2, v1 = 0 + 0 + l1, v2 = l0; z0 = 0.1 l2 + 0.005 (0 + 0)
    assert z == pytest.approx((0.1 * l2, 0.1 * l1, 0.1 * l0), abs=1e-15)
    z = est.levant_step(z, 1.0, 0.5, 8.0, 0.1)
    e = 0.1 * l2 - 1.0  # -0.8
    v0 = 0.1 * l1 + l2 * 8 ** (1 / 3) * 0.8 ** (2 / 3)  # z1 - l2 L^(1/3) [e]^(2/3)
    v1 = 0.5 + 0.1 * l0 + l1 * 8 ** (2 / 3) * 0.8 ** (1 / 3)
    assert e == pytest.approx(-0.8)
    assert z == pytest.approx(
        (
            0.1 * l2 + 0.1 * v0 + 0.005 * (0.5 + 0.1 * l0),
            0.1 * l1 + 0.1 * v1,
            0.1 * l0 + 0.1 * l0 * 8,
        ),
        abs=1e-14,
    )


def levant_error(L, period):
    """Largest |z2 - qddot| over 2-4 s for q = sin 2t, u = 0 (z2 -> qddot = -4 sin 2t)."""
    z, worst = (0.0, 0.0, 0.0), 0.0
    for k in range(int(round(4.0 / period))):
        t = k * period
        if t > 2.0:
            worst = max(worst, abs(z[2] + 4 * math.sin(2 * t)))
        z = est.levant_step(z, math.sin(2 * t), 0.0, L, period)
    return worst


def test_levant_is_exact_on_a_clean_signal():
    """L = 16 >= |q'''| = 8. After the transient the error is of order L T (Livne & Levant
    2014: T^(n + 1 - i) for the i = 2nd derivative of n = 2), so it halves with the
    sample; at 1 ms it is far below the second difference's noise for 6e-6 rad
    (sqrt(6) 6e-6 / T^2 = 15 rad/s^2)."""
    at_1ms, at_half = levant_error(16.0, T), levant_error(16.0, T / 2)
    assert at_1ms < 4 * 16.0 * T, at_1ms
    assert at_1ms / at_half == pytest.approx(2.0, rel=0.05)


def test_the_first_adaptive_sample_filters_nothing():
    """Bumpless start: the history is the arm at its measured velocity, so the third
    difference is 0, no noise is measured and every stage passes (beta = 1)."""
    q, qdot = [0.1, 0.2], [1.0, -2.0]
    phi = est.PhiEstimator("adaptive", A5RParams(), 2, T, [0.4, 0.8])
    hist = [[a - m * T * v for a, v in zip(q, qdot)] for m in (1, 2)]
    phi_hat, betas, new = phi.at_sample(phi.first(q, qdot), q, hist[0], hist[1])
    assert phi_hat is None and betas == [1.0, 1.0]
    assert new == pytest.approx(hist[1] + [0.0, 0.0], abs=1e-15)


def test_an_adaptive_sample_by_hand():
    """One joint; state [q_(k-3) = 0, variance = 1e-14], q = (3e-7, 0, 0) newest first:
    d3 = 3e-7, variance = 1e-14 + g (9e-14 / 20 - 1e-14), g = 1 - exp(-T / 0.1); tau by
    the rule with m = 3 and target tde_noise = 0.01 (1.8 ms, under the 1/240 s ceiling);
    beta = 1 - exp(-T / tau)."""
    phi = est.PhiEstimator(
        "adaptive", A5RParams().with_overrides({"tde_noise": 0.01}), 1, T, [0.4]
    )
    g = 1 - math.exp(-T / 0.1)
    variance = 1e-14 + g * (9e-14 / 20 - 1e-14)
    tau = (math.sqrt(variance) * math.sqrt(3 * T / 16) / 0.01) ** 0.4
    assert tau == pytest.approx(1.79e-3, rel=1e-2)
    _, betas, new = phi.at_sample([0.0, 1e-14], [3e-7], [0.0], [0.0])
    assert new == pytest.approx([0.0, variance], rel=1e-12)
    assert betas == pytest.approx([1 - math.exp(-T / tau)], rel=1e-12)


def test_kalman_update_and_predict_by_hand():
    # Update: P = I, R = 1, y - x0 = 2: S = 2, K = (1/2, 0, 0), x0 += 1, p00 = 1/2.
    x, p = kalman.update((0.0, 0.0, 0.0), (1.0, 0.0, 0.0, 1.0, 0.0, 1.0), 2.0, 1.0)
    assert x == (1.0, 0.0, 0.0) and p == (0.5, 0.0, 0.0, 1.0, 0.0, 1.0)
    # Predict, T = 0.1, u = 2, jerk = 0, from x = (1, 1, 1), P = I:
    # x = (1 + 0.1 + 0.005 (1 + 2), 1 + 0.1 (1 + 2), 1); P' = F F^T.
    x, p = kalman.predict((1.0, 1.0, 1.0), (1.0, 0.0, 0.0, 1.0, 0.0, 1.0), 2.0, 0.0, 0.1)
    F = np.array([[1, 0.1, 0.005], [0, 1, 0.1], [0, 0, 1]])
    FFt = F @ F.T
    assert x == pytest.approx((1.115, 1.3, 1.0), abs=1e-15)
    assert p == pytest.approx(
        [FFt[0, 0], FFt[0, 1], FFt[0, 2], FFt[1, 1], FFt[1, 2], FFt[2, 2]], abs=1e-15
    )
    # The process noise alone: jerk = 2, P = 0: 4 (T^5/20, T^4/8, T^3/6, T^3/3, T^2/2, T).
    _, p = kalman.predict((0.0, 0.0, 0.0), (0.0,) * 6, 0.0, 2.0, 0.1)
    assert p == pytest.approx(
        [4 * 1e-5 / 20, 4 * 1e-4 / 8, 4 * 1e-3 / 6, 4 * 1e-3 / 3, 4 * 1e-2 / 2, 4 * 0.1], rel=1e-12
    )


def test_the_kalman_filter_is_consistent_with_its_model():
    """Simulated from the filter's own model (w a random walk of intensity jerk^2, q
    measured with noise sigma): the error of w has the variance P says, within 20 %."""
    rng, jerk, sigma = np.random.default_rng(2), 50.0, 6e-6
    F = np.array([[1, T, T * T / 2], [0, 1, T], [0, 0, 1]])
    Q = jerk**2 * np.array(
        [[T**5 / 20, T**4 / 8, T**3 / 6], [T**4 / 8, T**3 / 3, T**2 / 2], [T**3 / 6, T**2 / 2, T]]
    )
    chol = np.linalg.cholesky(Q)
    truth, x, p, errors, p22 = np.zeros(3), (0.0, 0.0, 0.0), (0.0,) * 6, [], []
    for k in range(20_000):
        x, p = kalman.update(x, p, truth[0] + sigma * rng.normal(), sigma**2)
        if k > 2000:
            errors.append(x[2] - truth[2])
            p22.append(p[5])
        u = math.sin(k * T)
        x, p = kalman.predict(x, p, u, jerk, T)
        truth = F @ truth + np.array([T * T / 2, T, 0.0]) * u + chol @ rng.normal(size=3)
    assert np.var(errors) == pytest.approx(np.mean(p22), rel=0.2)


@pytest.mark.parametrize(
    "overrides, message",
    [
        (
            {"tde_estimator": "ekf"},
            "tde_estimator = 'ekf' must be one of 'lowpass', 'adaptive', 'levant', 'kalman'",
        ),
        ({"kalman_jerk": 0.0}, r"kalman_jerk = 0 is out of range"),
        (
            {"tde_estimator": "adaptive", "tde_filter_order": 2},
            r"tde_filter_order = 2 is out of "
            r"range .* tde_filter_order >= 3",
        ),
        (
            {"noise_window": 0.0},
            r"noise_window = 0 is out of range .the paper requires "
            r"noise_window > 0",
        ),
        ({"levant_L": -1.0}, r"levant_L = -1 is out of range"),
        ({"tde_noise": 0.0}, r"tde_noise = 0 is out of range .* tde_noise > 0"),
    ],
)
def test_the_estimator_parameters_are_checked(overrides, message):
    with pytest.raises(InputError, match=message):
        A5RParams().with_overrides(overrides)


def test_the_default_estimator_and_its_per_joint_targets():
    assert A5RParams().tde_estimator == "adaptive" and A5RParams().tde_noise == 0.0025
    assert A5RController(A5RParams(), 3, T).phi.targets == [0.0025] * 3
    own = A5RParams().with_overrides({"tde_noise": (0.01, 0.02, 0.03)})
    assert A5RController(own, 3, T).phi.targets == [0.01, 0.02, 0.03]


def short_run(estimator, noisy=False):
    """Metrics of a 2.5 s Case 2 run of A5R with `estimator` (each run once per session)."""
    return _short_run(tuple(sorted(estimator.items())), noisy)


@functools.cache
def _short_run(estimator, noisy):
    scenario = apply_overrides(SINUSOIDAL, {"duration": 2.5, **(NOISY if noisy else {})})
    params = A5RParams().with_overrides(dict(estimator))
    return metrics.compute(simulate(scenario, "A5R", params))


FIXED = {"tde_estimator": "lowpass"}  # A5R's fixed filter (1/240 s)
ADAPTIVE = {"tde_estimator": "adaptive"}
LEVANT = {"tde_estimator": "levant", "tde_filter": 0.0, "levant_L": 100.0}


def test_adaptive_a5r_is_accurate_on_clean_sensors_and_filters_under_noise():
    """Closed loop, Case 2, 2.5 s: clean, the adaptive filter all but vanishes (RMSE a
    fraction of the fixed filter's); noisy, it filters as the fixed one does."""
    fixed, adaptive = short_run(FIXED), short_run(ADAPTIVE)
    assert np.all(np.array(adaptive.rmse) < 0.1 * np.array(fixed.rmse)), (
        adaptive.rmse,
        fixed.rmse,
    )
    fixed, adaptive = short_run(FIXED, noisy=True), short_run(ADAPTIVE, noisy=True)
    assert np.all(np.array(adaptive.chattering) <= 1.05 * np.array(fixed.chattering)), (
        adaptive.chattering,
        fixed.chattering,
    )


def test_levant_a5r_tracks_on_clean_and_noisy_sensors():
    clean, noisy = short_run(LEVANT), short_run(LEVANT, noisy=True)
    assert max(clean.rmse) < 1e-5 and max(noisy.rmse) < 1e-4, (clean.rmse, noisy.rmse)
    assert max(noisy.chattering) < 1.0, noisy.chattering  # A5's own is 12 N m here


KALMAN = {"tde_estimator": "kalman", "tde_filter": 0.0, "kalman_jerk": 1.0}


def test_kalman_a5r_is_accurate_on_clean_sensors_and_smooth_under_noise():
    """Closed loop, Case 2, 2.5 s: the filter trusts clean positions (RMSE a fraction of
    the fixed filter's) and averages noisy ones (chattering below the fixed filter's)."""
    fixed, kalman_run = short_run(FIXED), short_run(KALMAN)
    assert np.all(np.array(kalman_run.rmse) < 0.1 * np.array(fixed.rmse)), kalman_run.rmse
    fixed, kalman_run = short_run(FIXED, noisy=True), short_run(KALMAN, noisy=True)
    assert np.all(np.array(kalman_run.chattering) < np.array(fixed.chattering)), (
        kalman_run.chattering,
        fixed.chattering,
    )


@pytest.mark.parametrize(
    "flag, message",
    [
        ("tde_estimator=foo", "A5R: parameter tde_estimator = 'foo' must be one of"),
        ("anti_windup=2", "A5R: parameter anti_windup = 2 must be 0 (off) or 1 (on)"),
        ("kalman_jerk=-1", "A5R: parameter kalman_jerk = -1 is out of range"),
    ],
)
def test_bad_estimator_settings_exit_2_with_one_line(tmp_path, capsys, flag, message):
    from fara_drake.cli.main import main

    out = tmp_path / "run"
    code = main(
        ["run", "--case", "sinusoidal", "--controller", "A5R", "--param", flag, "--out", str(out)]
    )
    err = capsys.readouterr().err.strip()
    assert code == 2 and message in err and len(err.splitlines()) == 1, err
    assert not out.exists()
