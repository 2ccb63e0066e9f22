"""Timing as a result: distributions of latency, compute time and period jitter, deadline
misses. Every number is computed from wall times recorded with `time.monotonic` (the
same clock in every process on one machine) during the session just run.

- latency: from a status to the command that answers it (each side measures its own
  part, fara_drake/hardware/serve.py and arm.py say which);
- compute: the controller's time per step (the Simulator's advance over its update);
- jitter: the interval between consecutive samples minus their nominal interval;
- deadline misses: samples at which the arm's driver held an older command (arm side),
  or at which the controller was still busy when the next status had arrived (controller
  side).
"""

from __future__ import annotations

import numpy as np

PERCENTILES = (50, 99)


def distribution(values, scale: float = 1e3) -> dict:
    """{count, p50, p99, max, mean} of the finite `values` (s), times `scale` (ms by
    default); None entries where there are no values."""
    x = np.asarray(values, dtype=float)
    x = x[np.isfinite(x)] * scale
    if x.size == 0:
        return {"count": 0, "p50": None, "p99": None, "max": None, "mean": None}
    p50, p99 = np.percentile(x, PERCENTILES)
    return {
        "count": int(x.size),
        "p50": float(p50),
        "p99": float(p99),
        "max": float(x.max()),
        "mean": float(x.mean()),
    }


def jitter(wall, nominal) -> np.ndarray:
    """Interval minus nominal interval between consecutive samples (s); `nominal` holds the
    samples' nominal times (message times), so a skipped sample is not counted as jitter."""
    wall, nominal = np.asarray(wall, dtype=float), np.asarray(nominal, dtype=float)
    return np.diff(wall) - np.diff(nominal)


def misses(count: int, total: int) -> dict:
    """{count, total, fraction} of deadline misses."""
    return {
        "count": int(count),
        "total": int(total),
        "fraction": float(count / total) if total else None,
    }


def describe(name: str, d: dict, unit: str = "ms") -> str:
    """One line: `name p50 / p99 / max`."""
    if not d["count"]:
        return f"{name}: no samples"
    return (
        f"{name}: p50 {d['p50']:.3f} {unit}, p99 {d['p99']:.3f} {unit}, "
        f"max {d['max']:.3f} {unit} ({d['count']} samples)"
    )
