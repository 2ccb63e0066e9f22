"""The figure `fara-drake run` draws of its run: per joint, the tracking error e = q_d - q
(rad) and the torque (N m, the controller's command, and what the actuators delivered
where they changed it), against time, from the 1 ms samples just simulated. The RMSE
window (`rmse_start`, sim.metrics.RMSE_START, to the end) is shaded, and the arm's effort
limit is drawn where the torque comes near it."""

from __future__ import annotations

import numpy as np

from .plotting import png_bytes, styled, subplots

WIDTH, ROW_HEIGHT = 10.0, 1.7  # inches: the figure grows with the number of joints
NEAR_LIMIT = 0.5  # an effort limit is drawn when the peak torque reaches this fraction of it


@styled
def tracking_figure(trajectory, rmse_start: float, effort_limits=None):
    """A Figure with one row per joint: error (left) and torque (right)."""
    n = trajectory.q.shape[1]
    fig, axes = subplots(n, 2, figsize=(WIDTH, 1.0 + ROW_HEIGHT * n), sharex=True, squeeze=False)
    t = trajectory.t
    for i in range(n):
        error, torque = axes[i]
        error.plot(t, trajectory.e[:, i], lw=0.8, color="#d62728")
        error.set_ylabel(f"e{i + 1} (rad)")
        torque.plot(t, trajectory.tau[:, i], lw=0.6, color="#1f77b4", label="commanded")
        if trajectory.tau_applied is not None:
            torque.plot(
                t, trajectory.tau_applied[:, i], lw=0.6, color="#ff7f0e", label="delivered"
            )
        torque.set_ylabel(f"tau{i + 1} (N m)")
        _effort_limit(torque, trajectory.tau[:, i], effort_limits, i)
        for ax in (error, torque):
            ax.axvspan(rmse_start, t[-1], color="0.9", zorder=0)
    axes[0, 0].set_title("tracking error q_d - q (shaded: the RMSE window)")
    axes[0, 1].set_title("torque")
    if trajectory.tau_applied is not None:
        axes[0, 1].legend(loc="upper right")
    for ax in axes[-1]:
        ax.set_xlabel("t (s)")
    fig.suptitle(f"{trajectory.scenario.name} under {trajectory.controller}")
    return fig


def _effort_limit(ax, tau, limits, i: int) -> None:
    if limits is None or not np.isfinite(limits[i]):
        return
    if np.max(np.abs(tau)) >= NEAR_LIMIT * limits[i]:
        for sign in (1, -1):
            ax.axhline(sign * limits[i], color="k", ls="--", lw=0.8)


def tracking_png(trajectory, rmse_start: float, effort_limits=None) -> bytes:
    """The figure as PNG data."""
    return png_bytes(tracking_figure(trajectory, rmse_start, effort_limits))
