"""The table `run`, `serve` and `plant` print: per joint RMSE, IAE, convergence time,
chattering and peak torque (sim/metrics.py); with the effort limits, the joint-limit
excursions and A5's settling-time bounds (eqs 25, 43, 44) where the run has them; and a
warning line per limit some joint went beyond."""

from __future__ import annotations

import numpy as np


def format_table(m, bounds=None, limits=None, ranges=None) -> str:
    """`m`: a run's Metrics; `bounds`: sim.run_record.settling_bounds; `limits`:
    sim.run_record.effort_check; `ranges`: metrics.json's `joint_limits`."""
    rows = [_header(bounds, limits, ranges)]
    for i in range(len(m.rmse)):
        rows.append(_row(m, i, bounds, limits, ranges))
    if bounds:
        times = np.array(m.convergence_time, dtype=float)
        worst = _num(np.nan if np.isnan(times).any() else times.max())
        rows.append(
            f"T_max (eq 44) = {bounds['t_max']:.3f} s; measured convergence "
            f"(|e| < 1e-3 rad), slowest joint: {worst}" + ("" if worst == "never" else " s")
        )
    if limits and any(limits["effort_limit_exceeded"]):
        joints = [str(i + 1) for i, x in enumerate(limits["effort_limit_exceeded"]) if x]
        rows.append(
            f"warning: the commanded torque exceeds the arm's effort limit on joint(s) "
            f"{', '.join(joints)} (marked !); Drake clamps the actuation to the limit, so "
            f"the arm received less torque than the controller commanded"
        )
    if ranges:
        rows += limit_warning(ranges)
    return "\n".join(rows)


def _header(bounds, limits, ranges) -> str:
    head = (
        f"{'joint':>5} {'RMSE rad':>11} {'IAE rad s':>11} {'conv s':>8} "
        f"{'chatter Nm':>11} {'peak Nm':>9} {'at s':>7}"
    )
    if limits:
        head += f" {'limit Nm':>9}"
    if ranges:
        head += f" {'q out rad':>10} {'v out r/s':>10}"
    if bounds:
        head += f" {'bound s':>8}"
    return head


def _row(m, i: int, bounds, limits, ranges) -> str:
    row = (
        f"{i + 1:>5} {m.rmse[i]:>11.4e} {m.iae[i]:>11.4e} "
        f"{_num(m.convergence_time[i]):>8} {m.chattering[i]:>11.4e} "
        f"{_torque(m.max_abs_torque[i]):>9} {m.max_torque_time[i]:>7.3f}"
    )
    if limits:
        over = limits["effort_limit_exceeded"][i]
        row += f" {limits['effort_limit'][i]:>8.0f}{'!' if over else ' '}"
    if ranges:
        q, v = ranges["position_excursion"][i], ranges["velocity_excursion"][i]
        row += f" {_amount(q):>10} {_amount(v):>10}"
    if bounds:
        row += f" {bounds['total'][i]:>8.3f}"
    return row


def limit_warning(record: dict) -> list[str]:
    """A line per kind of limit that some joint went beyond, naming the joints."""
    lines = []
    for key, what, unit in (
        ("position_excursion", "position range", "rad"),
        ("velocity_excursion", "velocity limit", "rad/s"),
    ):
        values = np.asarray(record[key], float)
        joints = [str(i + 1) for i in np.flatnonzero(values > 0)]
        if joints:
            lines.append(
                f"warning: joint(s) {', '.join(joints)} went beyond the arm's {what} "
                f"(column 'q out' / 'v out', largest {values.max():.3g} {unit})"
            )
    return lines


def _amount(x) -> str:
    return "0" if x == 0 else f"{x:.3g}"


def _torque(x) -> str:
    return f"{x:.2f}" if abs(x) < 1e6 else f"{x:.3e}"  # the column's width either way


def _num(x) -> str:
    return "never" if x is None or not np.isfinite(x) else f"{x:.3f}"
