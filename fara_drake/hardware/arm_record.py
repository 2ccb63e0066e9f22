"""The simulated arm's record of a session: its trajectory, the stop, its timing."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..sim.simulation import Trajectory
from .safety import STOP_NONE, STOP_RANGE, STOP_WATCHDOG
from .timing import distribution, jitter, misses


@dataclass
class ArmSession:
    """What `run_arm` measured: the arm's own trajectory (true state, latched and applied
    torque), why it stopped early (one line, or None), and its timing."""

    trajectory: Trajectory
    wall: np.ndarray  # s since the clock started, at which each t_k was reached
    latency: np.ndarray  # status of t_k to the command for t_k+1 first seen (s)
    jitter: np.ndarray  # status interval minus T (s)
    age: np.ndarray  # of the command latched at t_k (periods)
    stop: str | None
    timing: dict


def arm_session(parts, context, scenario, epoch: float, watchdog: float) -> ArmSession:
    """ArmSession of a finished or stopped run (fara_drake/hardware/arm.py)."""
    period = scenario.control_period
    planned = int(round(scenario.duration / period))
    watch = parts.latch.watch(context)
    reached = int(np.floor(context.get_time() / period + 1e-9))
    steps = min(planned, reached - 1) if watch[2] != STOP_NONE else planned
    steps = min(steps, parts.loggers["state"].FindLog(context).num_samples() - 2)
    trajectory, age = arm_trajectory(parts, context, scenario, max(steps, 1))
    stop = describe_stop(watch, watchdog)
    timing = arm_timing(parts, age, steps, period, epoch)
    timing["stop"] = (
        None
        if stop is None
        else {
            "kind": {STOP_WATCHDOG: "watchdog", STOP_RANGE: "range"}[int(watch[2])],
            "time": watch[3],
            "last_command_time": watch[0],
            "last_command_latched": watch[1],
            "joint": int(watch[4]) or None,
            "wall": float(parts.clock.wall[int(round(watch[3] / period))] - epoch),
            "monotonic": float(parts.clock.wall[int(round(watch[3] / period))]),
        }
    )
    timing["clamped_periods"] = int(watch[5])
    status = parts.clock.wall[: len(trajectory.t)]
    latency = parts.arrivals.wall[1 : len(trajectory.t) + 1] - status
    return ArmSession(
        trajectory, status - epoch, latency, jitter(status, trajectory.t), age, stop, timing
    )


def arm_trajectory(parts, context, scenario, steps: int):
    """(Trajectory of the arm's true state and torques over t_0..t_steps, command ages)."""
    n = scenario.num_joints
    logs = {k: v.FindLog(context) for k, v in parts.loggers.items()}
    t = logs["state"].sample_times()[: steps + 1].copy()
    x = logs["state"].data()[:, : steps + 1].T.copy()
    # A logger at t_k sees the state before that instant's update: shift by one sample.
    tau = logs["torque"].data()[:, 1 : steps + 2].T.copy()
    applied = logs["applied_torque"].data()[:, 1 : steps + 2].T.copy()
    age = logs["command_age"].data()[0, 1 : steps + 2].copy()
    q_d, v_d, a_d = scenario.reference.evaluate(t[:, None])
    same = np.array_equal(applied, tau)
    trajectory = Trajectory(
        scenario, "arm", t, x[:, :n], x[:, n:], q_d, v_d, a_d, tau, None, None if same else applied
    )
    return trajectory, age


def describe_stop(watch, watchdog: float) -> str | None:
    """One line for a driver stop, None when it did not stop."""
    stamp, fresh_at, kind, when = watch[:4]
    if kind == STOP_WATCHDOG:
        return (
            f"watchdog: no new command for {watchdog:g} s (the last, for t = {stamp:.3f} s, "
            f"latched at t = {fresh_at:.3f} s); torque zero and brakes on at "
            f"t = {when:.3f} s"
        )
    if kind == STOP_RANGE:
        return (
            f"range stop: joint {int(watch[4])} left its position range at "
            f"t = {when:.3f} s; torque zero and brakes on"
        )
    return None


def arm_timing(parts, age, steps: int, period: float, epoch: float) -> dict:
    """The arm side's timing: status-to-command latency (status published at t_k to the
    command for t_k+1 first seen; resolution one integration step, when Drake polls LCM),
    period jitter of the status, lag behind real time, deadline misses (latches that held
    an older command)."""
    status = parts.clock.wall[: steps + 1]
    answer = parts.arrivals.wall[1 : steps + 2]
    t = np.arange(steps + 1) * period
    late = status - epoch - t
    return {
        "latency_ms": distribution(answer - status),
        "jitter_ms": distribution(np.abs(jitter(status, t))),
        "behind_real_time_ms": distribution(late - np.nanmin(late)),
        "deadline_misses": misses(int(np.sum(age[1:] >= 1)), max(len(age) - 1, 0)),
        "commands_received": int(parts.arrivals.count),
        "wall_s": float(np.nanmax(status) - epoch) if np.isfinite(status).any() else None,
    }
