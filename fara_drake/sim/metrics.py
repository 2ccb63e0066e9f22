"""Performance indices of a run (paper section 4.3, plus convergence and chattering).

All are per joint and computed from the 1 ms samples of a Trajectory:
- RMSE of e = q_d - q over rmse_start <= t <= end (paper: 1.5 s to 15 s);
- IAE = integral of |e| over the whole run (trapezoidal rule);
- convergence time: first sample time after which |e| stays below `threshold` (1e-3 rad),
  NaN if it never does;
- chattering: mean |tau_k - tau_(k-1)| over the samples after rmse_start;
- peak |tau| over the run, and the time of that peak.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

import numpy as np

from ..errors import InputError

RMSE_START = 1.5
CONVERGENCE_THRESHOLD = 1e-3


@dataclass(frozen=True)
class Metrics:
    rmse: list[float]
    iae: list[float]
    convergence_time: list[float]
    chattering: list[float]
    max_abs_torque: list[float]
    max_torque_time: list[float]

    def as_dict(self) -> dict:
        return asdict(self)


def rmse(t, e, start: float = RMSE_START) -> np.ndarray:
    window = t >= start - 1e-12
    if not window.any():
        raise InputError(f"RMSE window t >= {start} s is empty: the run ends at {t[-1]:.3f} s")
    return np.sqrt(np.mean(e[window] ** 2, axis=0))


def iae(t, e) -> np.ndarray:
    a = np.abs(e)
    return np.sum(0.5 * (a[1:] + a[:-1]) * np.diff(t)[:, None], axis=0)


def convergence_time(t, e, threshold: float = CONVERGENCE_THRESHOLD) -> np.ndarray:
    """First time after which |e| stays below threshold; NaN where it ends above it."""
    out = np.full(e.shape[1], np.nan)
    for i in range(e.shape[1]):
        above = np.flatnonzero(np.abs(e[:, i]) >= threshold)
        if above.size == 0:
            out[i] = t[0]
        elif above[-1] < len(t) - 1:
            out[i] = t[above[-1] + 1]
    return out


def chattering(t, tau, start: float = RMSE_START) -> np.ndarray:
    window = t >= start - 1e-12
    if window.sum() < 2:
        raise InputError(f"chattering window t >= {start} s has fewer than 2 samples")
    return np.mean(np.abs(np.diff(tau[window], axis=0)), axis=0)


def compute(
    trajectory, rmse_start: float = RMSE_START, threshold: float = CONVERGENCE_THRESHOLD
) -> Metrics:
    t, e, tau = trajectory.t, trajectory.e, trajectory.tau
    peak = np.argmax(np.abs(tau), axis=0)
    return Metrics(
        rmse=rmse(t, e, rmse_start).tolist(),
        iae=iae(t, e).tolist(),
        convergence_time=convergence_time(t, e, threshold).tolist(),
        chattering=chattering(t, tau, rmse_start).tolist(),
        max_abs_torque=np.abs(tau).max(axis=0).tolist(),
        max_torque_time=t[peak].tolist(),
    )


def compute_if_measurable(trajectory):
    """The metrics of a session that ran past RMSE_START by a control period, else None (a
    session stopped early, by its watchdog or a stale status, has no window to measure)."""
    if len(trajectory.t) < 2 or trajectory.t[-1] < RMSE_START + trajectory.scenario.control_period:
        return None
    return compute(trajectory)
