"""The controller side's record of a session: the trajectory as the controller saw it,
the stop, its timing."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..sim.simulation import Trajectory
from .timing import distribution, jitter, misses


@dataclass
class ServeSession:
    """What `ControllerLoop.run` measured. `trajectory` is the run as the controller saw
    it: the statuses it answered (t_k, measured q and qdot), the reference, and the
    command for each t_k; `wall` the arrival time of each of those statuses (s since the
    first); `stop` one line when it stopped early (stale status), else None."""

    trajectory: Trajectory
    wall: np.ndarray
    latency: np.ndarray
    compute: np.ndarray
    stop: str | None
    timing: dict


def serve_session(loop) -> ServeSession:
    period = loop.period
    rows = np.flatnonzero(np.isfinite(loop.recv) & np.isfinite(loop.tau).all(axis=1))
    rows = rows[rows <= loop.steps]  # the arm's status after its end only closes the session
    t = rows * period
    q_d, v_d, a_d = loop.scenario.reference.evaluate(t[:, None])
    trajectory = Trajectory(
        loop.scenario,
        loop.parts.name,
        t,
        loop.q[rows],
        loop.v[rows],
        q_d,
        v_d,
        a_d,
        loop.tau[rows],
        None,
    )
    answered = np.flatnonzero(np.isfinite(loop.recv))
    latency = loop.done - loop.recv
    timing = serve_timing(loop, answered, latency)
    epoch = loop.recv[answered[0]] if answered.size else np.nan
    return ServeSession(
        trajectory, loop.recv[rows] - epoch, latency[rows], loop.compute[rows], loop.stop, timing
    )


def serve_timing(loop, answered: np.ndarray, latency: np.ndarray) -> dict:
    """The controller side's timing: latency from a status's arrival to its command's
    publication, compute time per step, jitter of the status's arrival, and deadline
    misses as this side sees them: statuses it answered without publishing (a newer one
    had arrived) or never received, and answers published after the next status had
    arrived (overruns). Lost statuses are the gaps in the stamps of the statuses answered
    (a jump of g > 1 periods loses g - 1), filled by `loop.lost_policy`; repeated ones
    came again, or out of order, within the session."""
    period = loop.period
    recv, done = loop.recv[answered], loop.done[answered]
    consecutive = np.diff(answered) == 1
    overruns = int(np.sum(done[:-1][consecutive] > recv[1:][consecutive]))
    expected = int(answered[-1] - answered[0] + 1) if answered.size else 0
    gaps = np.diff(answered) - 1
    gaps = gaps[gaps > 0]
    lost = int(gaps.sum())  # statuses that never arrived
    skipped = loop.skipped + lost
    return {
        "latency_ms": distribution(latency[answered]),
        "compute_ms": distribution(loop.compute[answered]),
        "jitter_ms": distribution(np.abs(jitter(recv, answered * period))),
        "deadline_misses": misses(overruns + skipped, expected),
        "overruns": overruns,
        "skipped_statuses": int(skipped),
        "lost_statuses": lost,
        "lost_gaps": int(gaps.size),
        "longest_gap_periods": int(gaps.max()) if gaps.size else 0,
        "lost_policy": loop.lost_policy,
        "repeated_statuses": int(loop.repeated),
        "budget_ms": period * 1e3,
        "wall_s": float(recv[-1] - recv[0]) if answered.size else None,
    }
