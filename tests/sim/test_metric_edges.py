"""The metrics' windows at their edges: signals that change exactly at t = 1.5 s and at the
last sample, so that a window starting or ending one sample off gives another number."""

from types import SimpleNamespace

import numpy as np
import pytest

from fara_drake.errors import InputError
from fara_drake.sim import metrics

N = 15001  # 0 .. 15 s at 1 ms, as a paper run
START = 1500  # index of t = 1.5 s
GRIDS = {
    "k T": np.arange(N) * 1e-3,
    "linspace": np.linspace(0.0, 15.0, N),
    # the sample at 1.5 s a rounding below it (as an accumulated clock gives): still inside
    "1.5 from below": np.r_[
        np.arange(START) * 1e-3, 1.5 - 2.2e-16, np.arange(START + 1, N) * 1e-3
    ],
}


def edge_signal():
    """0 inside the window but 3 at t = 1.5 s and -4 at the end; 7 everywhere before 1.5 s."""
    e = np.zeros((N, 2))
    e[:START] = 7.0
    e[START] = 3.0
    e[-1] = -4.0
    e[:, 1] *= 0.5  # a second joint, half as large
    return e


@pytest.mark.parametrize("grid", GRIDS)
def test_rmse_window_is_1_5_s_to_the_last_sample_inclusive(grid):
    """13 501 samples from t = 1.5 s to 15 s: RMSE = sqrt((3^2 + 4^2) / 13501) = 0.0430316.
    Starting one sample late gives sqrt(16 / 13500), one early sqrt((49 + 25) / 13502),
    ending one sample early sqrt(9 / 13500)."""
    t = GRIDS[grid]
    r = metrics.rmse(t, edge_signal())
    assert r[0] == pytest.approx(np.sqrt(25.0 / 13501), rel=1e-12)
    assert r[0] == pytest.approx(0.0430316, rel=1e-5)
    assert r[1] == pytest.approx(0.5 * np.sqrt(25.0 / 13501), rel=1e-12)
    for wrong in (np.sqrt(16 / 13500), np.sqrt(74 / 13502), np.sqrt(9 / 13500)):
        assert abs(r[0] - wrong) > 1e-4


def test_rmse_other_start_and_a_single_sample_window():
    t = GRIDS["k T"]
    e = np.arange(N, dtype=float)[:, None]
    # From 14.998 s: samples 14998, 14999, 15000.
    expected = np.sqrt((14998.0**2 + 14999.0**2 + 15000.0**2) / 3)
    assert metrics.rmse(t, e, start=14.998)[0] == pytest.approx(expected, rel=1e-12)
    assert metrics.rmse(t, e, start=15.0)[0] == pytest.approx(15000.0, rel=1e-15)
    with pytest.raises(
        InputError,
        match=r"RMSE window t >= 15.001 s is empty: the run ends "
        r"at 15.000 s",
    ):
        metrics.rmse(t, e, start=15.001)


def test_iae_is_the_trapezoid_rule_to_both_ends():
    t = GRIDS["k T"]
    spike_end, spike_start, spike_mid = np.zeros((N, 1)), np.zeros((N, 1)), np.zeros((N, 1))
    spike_end[-1], spike_start[0], spike_mid[7000] = -1.0, 1.0, 1.0
    # A lone sample contributes half a step at either end, a whole step inside.
    assert metrics.iae(t, spike_end)[0] == pytest.approx(0.5e-3, rel=1e-9)
    assert metrics.iae(t, spike_start)[0] == pytest.approx(0.5e-3, rel=1e-9)
    assert metrics.iae(t, spike_mid)[0] == pytest.approx(1e-3, rel=1e-9)
    step = np.where(t >= 1.5 - 1e-12, -2.0, 0.0)[:, None]  # |e| = 2 from 1.5 s on
    assert metrics.iae(t, step)[0] == pytest.approx(2 * (13.5 + 0.5e-3), rel=1e-12)


def test_iae_uses_the_actual_sample_spacing():
    t = np.array([0.0, 1.0, 3.0])
    e = np.array([[1.0, 0.0], [-3.0, 2.0], [1.0, -2.0]])
    # joint 1: (1 + 3)/2 * 1 + (3 + 1)/2 * 2 = 6; joint 2: 1 + 4 = 5.
    np.testing.assert_allclose(metrics.iae(t, e), [6.0, 5.0], rtol=1e-15)


def test_convergence_time_edges():
    t = GRIDS["k T"]
    threshold = metrics.CONVERGENCE_THRESHOLD
    e = np.zeros((N, 5))
    e[:1200, 0] = 0.1  # leaves the band for good at sample 1200
    e[3000, 1] = -threshold  # |e| equal to the threshold counts as outside
    e[-1, 2] = 2 * threshold  # outside at the last sample: never converged
    e[-2, 3] = 2 * threshold  # outside only at the second-to-last sample
    e[:, 4] = 0.999 * threshold  # inside from the start
    conv = metrics.convergence_time(t, e)
    assert conv[0] == t[1200] == pytest.approx(1.2)
    assert conv[1] == t[3001]
    assert np.isnan(conv[2])
    assert conv[3] == t[-1] == 15.0
    assert conv[4] == 0.0
    assert metrics.convergence_time(t, e, threshold=0.2)[0] == 0.0


@pytest.mark.parametrize("grid", GRIDS)
def test_chattering_counts_only_steps_inside_the_window(grid):
    """Mean |tau_k - tau_(k-1)| over the 13 500 steps between the 13 501 samples from 1.5 s:
    a jump onto the first sample of the window (k = 1500) is outside it, a jump onto the
    last sample is inside."""
    t = GRIDS[grid]
    tau = np.zeros((N, 1))
    tau[START:] = 100.0  # the step from 1.499 s to 1.5 s: not counted
    tau[-1] += 7.0  # the step onto the last sample: counted
    tau[START + 10] -= 1.0  # an interior blip: two steps of 1
    assert metrics.chattering(t, tau)[0] == pytest.approx((7.0 + 2.0) / 13500, rel=1e-12)


def test_chattering_window_needs_two_samples():
    t = GRIDS["k T"]
    assert metrics.chattering(t, np.arange(N, dtype=float)[:, None], start=14.999)[0] == 1.0
    with pytest.raises(InputError, match="chattering window t >= 15.0 s has fewer than 2"):
        metrics.chattering(t, np.zeros((N, 1)), start=15.0)


def test_compute_peak_torque_is_by_magnitude_and_timed():
    t = GRIDS["k T"]
    e = edge_signal()
    tau = np.zeros((N, 2))
    tau[4321, 0], tau[10, 0] = -50.0, 49.0  # the negative peak is the larger
    tau[15000, 1] = 3.0
    m = metrics.compute(SimpleNamespace(t=t, e=e, tau=tau))
    assert m.max_abs_torque == [50.0, 3.0]
    assert m.max_torque_time == [pytest.approx(4.321), 15.0]
    assert m.rmse == pytest.approx(list(metrics.rmse(t, e)), rel=1e-15)
    assert m.iae == pytest.approx(list(metrics.iae(t, e)), rel=1e-15)
    late = metrics.compute(SimpleNamespace(t=t, e=e, tau=tau), rmse_start=14.0, threshold=5.0)
    assert late.rmse[0] == pytest.approx(4.0 / np.sqrt(1001), rel=1e-12)
    assert late.convergence_time[0] == pytest.approx(1.5)  # |e| = 7 >= 5 until 1.499 s
    assert late.chattering[1] == pytest.approx(3.0 / 1000, rel=1e-12)
    assert set(m.as_dict()) == {
        "rmse",
        "iae",
        "convergence_time",
        "chattering",
        "max_abs_torque",
        "max_torque_time",
    }
