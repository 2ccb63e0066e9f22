"""Section 2.3 and 3.1 of the paper: the settling-time bounds (6), (8), (11), (25), (43),
(44), the scalar systems (5), (7), (9), and Remark 3 / Figure 1 simulated in Drake."""

import math
import re
import warnings

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from fara_drake.controllers.a5_mf_nfxtsmc import A5Params
from fara_drake.errors import InputError
from fara_drake.paper.fixed_time import (
    REMARK3,
    FixedTimeSystem,
    ScalarFixedTimeSystem,
    a5_settling_bounds,
    lemma1_bound,
    lemma1_rate,
    lemma2_bound,
    lemma2_rate,
    reaching_phase_bound,
    simulate_settling,
    sliding_phase_bound,
    theorem1_bound,
    theorem1_rate,
)

# The settling runs are simulated once per worker: keep their users on one.
pytestmark = pytest.mark.xdist_group("fixed_time")

L1 = dict(q1=1.0, q2=1.0, w1=1.6, w2=0.6)
T1 = dict(q=1.0, w=1.6, sigma=0.1, gamma=10.0)
R0S = (0.5, 1.0, 5.0, 20.0, 100.0, -0.5, -5.0, -100.0)
THRESHOLD = 1e-8


# ---------------------------------------------------------------- bounds


def test_remark3_bounds_are_the_printed_numbers():
    assert lemma1_bound(**L1) == pytest.approx(4.167, abs=1e-3)
    assert lemma2_bound(**L1) == pytest.approx(2.888, abs=1e-3)
    assert theorem1_bound(**T1) == pytest.approx(1.417, abs=1e-3)
    assert [REMARK3[k].bound() for k in ("L1", "L2", "T1")] == pytest.approx(
        [lemma1_bound(**L1), lemma2_bound(**L1), theorem1_bound(**T1)]
    )


def test_bounds_match_their_closed_forms_by_hand():
    assert lemma1_bound(2.0, 3.0, 1.5, 0.5) == pytest.approx(1 / (2 * 0.5) + 1 / (3 * 0.5))
    assert lemma2_bound(2.0, 3.0, 1.5, 0.5) == pytest.approx(
        math.log(1 + 3 / 2) / (3 * 0.5) + math.log(1 + 2 / 3) / (2 * 0.5)
    )
    sigma_bar = 0.1 + 0.9 * math.exp(-10.0)
    assert theorem1_bound(**T1) == pytest.approx((sigma_bar + 1.6) / (2 * 0.6))


def test_a5_table1_bounds_and_eq44():
    theta_bar = 0.5 + 0.5 * math.exp(-6.0)  # vartheta_bar = mu_bar for Table 1
    by_hand = (theta_bar + 1.25) / (2 * 6 * 0.25)
    assert sliding_phase_bound(6.0, 0.5, 6.0, 1.25) == pytest.approx(by_hand, rel=1e-12)
    assert reaching_phase_bound(6.0, 0.5, 6.0, 1.25) == pytest.approx(by_hand, rel=1e-12)
    bounds = a5_settling_bounds(A5Params(), 3)
    assert bounds.sliding == pytest.approx([by_hand] * 3)
    assert bounds.reaching == pytest.approx([by_hand] * 3)
    assert bounds.total == pytest.approx([2 * by_hand] * 3)
    assert bounds.t_max == pytest.approx(2 * by_hand, rel=1e-12)


def test_a5_bounds_are_per_joint_and_t_max_is_the_worst_joint():
    bounds = a5_settling_bounds(A5Params(a=(6.0, 3.0, 6.0), b=(6.0, 6.0, 2.0)), 3)
    one = sliding_phase_bound(6.0, 0.5, 6.0, 1.25)
    assert bounds.sliding == pytest.approx([one, 2 * one, one])
    assert bounds.reaching == pytest.approx([one, one, 3 * one])
    assert bounds.t_max == pytest.approx(4 * one)  # joint 3: T_s + 3 T_s


@pytest.mark.parametrize(
    "call, message",
    [
        (
            lambda: theorem1_bound(q=1, w=0.9, sigma=0.1, gamma=10),
            re.escape("theorem1_bound: w = 0.9 is out of range (requires w > 1)"),
        ),
        (lambda: theorem1_bound(q=1, w=1.6, sigma=1.0, gamma=10), "sigma = 1 .*0 < sigma < 1"),
        (lambda: theorem1_bound(q=1, w=1.6, sigma=0.1, gamma=0.5), "gamma = 0.5 .*gamma >= 1"),
        (lambda: theorem1_bound(q=0, w=1.6, sigma=0.1, gamma=10), "q = 0 .*q > 0"),
        (lambda: lemma1_bound(q1=-1, q2=1, w1=1.6, w2=0.6), "lemma1_bound: q1 = -1"),
        (lambda: lemma1_bound(q1=1, q2=1, w1=1.0, w2=0.6), "w1 = 1 .*w1 > 1"),
        (lambda: lemma1_bound(q1=1, q2=1, w1=1.6, w2=1.0), "w2 = 1 .*0 < w2 < 1"),
        (lambda: lemma2_bound(q1=1, q2=0, w1=1.6, w2=0.6), "lemma2_bound: q2 = 0"),
        (lambda: lemma2_bound(q1=1, q2=1, w1=1.6, w2=float("nan")), "w2 = nan is not a finite"),
        (lambda: sliding_phase_bound(6, 0.5, 6, 2.0), "alpha = 2 .*1 < alpha < 2"),
        (lambda: sliding_phase_bound(6, 0.0, 6, 1.25), "vartheta = 0"),
        (lambda: sliding_phase_bound(6, 0.5, 0.9, 1.25), "varsigma = 0.9"),
        (lambda: sliding_phase_bound((6, -1, 6), 0.5, 6, 1.25), r"a = \(6, -1, 6\)"),
        (lambda: reaching_phase_bound(6, 0.5, 6, 1.0), "lambda = 1 .*lambda > 1"),
        (lambda: reaching_phase_bound(6, 1.5, 6, 1.25), "mu = 1.5"),
        (lambda: reaching_phase_bound(6, 0.5, 0.5, 1.25), "epsilon = 0.5"),
        (lambda: reaching_phase_bound(0, 0.5, 6, 1.25), "b = 0"),
        (lambda: a5_settling_bounds(A5Params(), 0), "num_joints = 0"),
        (lambda: FixedTimeSystem("T2", T1), "kind = 'T2'"),
        (lambda: FixedTimeSystem("T1", L1), "must be exactly"),
        (lambda: FixedTimeSystem("L2", dict(L1, w1=0.5)), "lemma2_bound: w1 = 0.5"),
        (lambda: simulate_settling(lambda r: -r, 1.0, t_end=-1.0), "t_end = -1"),
    ],
)
def test_bad_arguments_name_the_parameter(call, message):
    with pytest.raises(InputError, match=message):
        call()


# ---------------------------------------------------------------- rates


def test_rates_at_known_points():
    y2 = 0.1 + 0.9 * math.exp(-10 * 2.0)
    assert theorem1_rate(2.0, **T1) == pytest.approx(-2 / y2 * 2.0**1.6, rel=1e-12)
    y_half = 0.1 + 0.9 * math.exp(-10 * 0.5)
    assert theorem1_rate(0.5, **T1) == pytest.approx(-2 / y_half * 0.5 ** (1 / 1.6), rel=1e-12)
    assert lemma1_rate(2.0, **L1) == pytest.approx(-(2.0**1.6) - 2.0**0.6)
    assert lemma1_rate(0.5, **L1) == pytest.approx(-(0.5**1.6) - 0.5**0.6)
    for rate, p in ((lemma1_rate, L1), (lemma2_rate, L1), (theorem1_rate, T1)):
        assert rate(0.0, **p) == 0.0


def test_lemma2_exponents_switch_at_one():
    # |r| > 1: m1 = w1, m2 = 1/w2 (both above 1); |r| < 1: m1 = 1/w1, m2 = w2.
    assert lemma2_rate(2.0, **L1) == pytest.approx(-(2.0**1.6) - 2.0 ** (1 / 0.6))
    assert lemma2_rate(0.5, **L1) == pytest.approx(-(0.5 ** (1 / 1.6)) - 0.5**0.6)
    assert lemma2_rate(1.0, **L1) == -2.0  # sign(0) = 0: both exponents 1
    # the switch changes the exponent, not the value: |r|^m = 1 on |r| = 1
    for r in (1 - 1e-9, 1 + 1e-9, -1 - 1e-9):
        assert lemma2_rate(r, **L1) == pytest.approx(-2.0 * np.sign(r), abs=1e-6)
        assert theorem1_rate(r, **T1) == pytest.approx(theorem1_rate(np.sign(r), **T1), abs=1e-6)


@settings(max_examples=200, deadline=None)
@given(st.floats(min_value=-1e3, max_value=1e3, allow_nan=False))
def test_rates_are_odd_and_point_to_the_origin(r):
    for rate, p in ((lemma1_rate, L1), (lemma2_rate, L1), (theorem1_rate, T1)):
        assert rate(-r, **p) == -rate(r, **p)
        assert np.sign(rate(r, **p)) == -np.sign(r)  # also for subnormal r


def test_fixed_time_system_rate_is_the_kind_rate():
    assert REMARK3["L2"].rate(3.0) == lemma2_rate(3.0, **L1)
    assert REMARK3["T1"].rate(-0.3) == theorem1_rate(-0.3, **T1)


def test_scalar_system_has_state_r_and_port_r():
    system = ScalarFixedTimeSystem(REMARK3["T1"].rate, r0=2.0)
    context = system.CreateDefaultContext()
    assert system.GetOutputPort("r").Eval(context) == pytest.approx([2.0])
    derivative = system.EvalTimeDerivatives(context).CopyToVector()
    assert derivative == pytest.approx([theorem1_rate(2.0, **T1)])


# ---------------------------------------------------------------- Remark 3 / Figure 1


@pytest.fixture(scope="module")
def settling():
    """Measured settling time per system and initial condition (one Drake run each)."""
    return {
        (kind, r0): REMARK3[kind].simulate(r0, threshold=THRESHOLD)
        for kind in REMARK3
        for r0 in R0S
    }


def _quadrature_settling(system, r0, threshold, n=40001):
    """T = int_threshold^|r0| dr / |r'| = int r / |r'| d(ln r), smooth in ln r."""
    log_r = np.linspace(math.log(threshold), math.log(abs(r0)), n)
    r = np.exp(log_r)
    rates = np.abs([system.rate(x) for x in r.tolist()])
    return float(np.trapezoid(r / rates, log_r))


@pytest.mark.parametrize("kind", ["L1", "L2", "T1"])
def test_every_run_settles_before_its_bound(settling, kind):
    bound = REMARK3[kind].bound()
    for r0 in R0S:
        run = settling[kind, r0]
        assert 0.0 < run.settling_time < bound, (kind, r0, run.settling_time, bound)
        after = run.t >= run.settling_time + 2e-3  # and it stays at the origin
        assert np.all(np.abs(run.r[after]) <= THRESHOLD)


@pytest.mark.parametrize("kind", ["L1", "L2", "T1"])
def test_simulated_settling_matches_quadrature(settling, kind):
    """Measured: within 1.1e-4 s of the quadrature for every kind and r0 (1 ms samples,
    crossing interpolated); the tolerance is about three times that."""
    for r0 in R0S:
        expected = _quadrature_settling(REMARK3[kind], r0, THRESHOLD)
        assert settling[kind, r0].settling_time == pytest.approx(expected, abs=3e-4), (kind, r0)


def test_runs_are_odd_in_r0(settling):
    for kind in REMARK3:
        for r0 in (0.5, 5.0, 100.0):
            plus, minus = settling[kind, r0], settling[kind, -r0]
            assert minus.settling_time == pytest.approx(plus.settling_time, abs=1e-9)
            assert minus.r == pytest.approx(-plus.r, abs=1e-9)


def test_figure1_ordering_t1_fastest_then_l2_then_l1(settling):
    for r0 in R0S:
        t_l1, t_l2, t_t1 = (settling[k, r0].settling_time for k in ("L1", "L2", "T1"))
        assert t_t1 < t_l2 < t_l1, (r0, t_t1, t_l2, t_l1)


def test_settling_time_grows_with_r0_but_stays_bounded(settling):
    for kind in REMARK3:
        times = [settling[kind, r0].settling_time for r0 in (0.5, 1.0, 5.0, 20.0, 100.0)]
        assert times == sorted(times)
        assert times[-1] < REMARK3[kind].bound()


# ---------------------------------------------------------------- by hand


def test_rates_with_gains_other_than_one():
    """q scales each rate: T1 with q = 2.5 at r = 2: -2 (2.5) / y(2) 2^1.6; L1 and L2 with
    q1 = 2, q2 = 3 at r = 2 and r = 0.5."""
    y2 = 0.1 + 0.9 * math.exp(-20.0)
    assert theorem1_rate(2.0, 2.5, 1.6, 0.1, 10.0) == pytest.approx(
        -5.0 / y2 * 2.0**1.6, rel=1e-14
    )
    assert lemma1_rate(2.0, 2.0, 3.0, 1.6, 0.6) == pytest.approx(-2 * 2**1.6 - 3 * 2**0.6)
    assert lemma2_rate(2.0, 2.0, 3.0, 1.6, 0.6) == pytest.approx(-2 * 2**1.6 - 3 * 2 ** (1 / 0.6))
    assert lemma2_rate(-0.5, 2.0, 3.0, 1.6, 0.6) == pytest.approx(
        2 * 0.5 ** (1 / 1.6) + 3 * 0.5**0.6
    )


def test_first_crossing_interpolates_between_samples():
    """|r| = 4, 3, 1, 0.5 at t = 0, 1, 2, 3 crosses 2 between t = 1 and 2, at
    1 + (3 - 2) / (3 - 1) = 1.5; |r| = 4, 1 crosses it at (4 - 2) / (4 - 1) = 2/3; below the
    threshold from the start: t[0]; never: inf."""
    from fara_drake.paper.fixed_time import _first_crossing

    t = np.array([0.0, 1.0, 2.0, 3.0])
    assert _first_crossing(t, np.array([4.0, 3.0, 1.0, 0.5]), 2.0) == 1.5
    assert _first_crossing(t, np.array([4.0, 3.0, 2.0, 0.5]), 2.0) == 2.0  # lands on it
    assert _first_crossing(t, np.array([4.0, 1.0, 0.5, 0.2]), 2.0) == pytest.approx(2 / 3)
    assert _first_crossing(t + 7.0, np.array([1.0, 3.0, 1.0, 0.5]), 2.0) == 7.0
    assert _first_crossing(t, np.array([4.0, 3.0, 2.5, 2.1]), 2.0) == math.inf


def test_simulate_settling_steps_over_a_discontinuous_field():
    """r' = -sign(r) from 0.5 (defaults: RK3, accuracy 1e-8, log every 1 ms, minimum step
    1e-7 s): |r| = 0.5 - t reaches 1e-6 at t = 0.499999 s. At r = 0 the error control would
    shrink the step without end; the minimum step lets it continue, and r stays at zero."""
    run = simulate_settling(
        lambda r: -math.copysign(1.0, r) if r else 0.0, 0.5, 0.5015, threshold=1e-6
    )
    assert run.settling_time == pytest.approx(0.499999, abs=1e-5)
    assert run.t[-1] == pytest.approx(0.501) and np.all(np.diff(run.t) == pytest.approx(1e-3))
    assert np.all(np.abs(run.r[run.t > 0.5]) < 1e-6) and np.sum(run.t > 0.5) == 1


def test_default_threshold_is_1e_minus_8():
    """Without a threshold both entry points measure |r| <= 1e-8 (Figure 1's criterion),
    and FixedTimeSystem.simulate runs to the bound."""
    system = REMARK3["T1"]
    expected = _quadrature_settling(system, 5.0, 1e-8)
    run = system.simulate(5.0)
    assert run.settling_time == pytest.approx(expected, abs=3e-4)
    assert run.t[-1] == pytest.approx(system.bound(), abs=1e-3)
    direct = simulate_settling(system.rate, 5.0, 1.0)
    assert direct.settling_time == pytest.approx(expected, abs=3e-4)


def test_bounds_for_a_single_joint_and_the_default_state():
    assert a5_settling_bounds(A5Params(), 1).t_max == pytest.approx(
        2 * sliding_phase_bound(6.0, 0.5, 6.0, 1.25)
    )
    system = ScalarFixedTimeSystem(lambda r: -r)
    assert system.GetOutputPort("r").Eval(system.CreateDefaultContext()) == pytest.approx([0])


def test_a_gain_so_small_that_the_bound_overflows_gives_inf_without_a_warning():
    """q = 1e-320 (admissible: q > 0) makes eq (11)'s 1 / (2 q (w - 1)) overflow; the bound
    is then its limit, inf, and no numpy RuntimeWarning reaches the user's terminal."""
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        assert theorem1_bound(**{**T1, "q": np.float64(1e-320)}) == math.inf
