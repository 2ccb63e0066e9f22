"""Which points are near the best, and what each unknown's spread over them says
(calibrate/run.py's docstring, "Spread")."""

from __future__ import annotations

import math
from dataclasses import dataclass

from .spec import Unknown

BOUND_SHARE = 0.02  # a spread this close to an end of the range (share of it) reaches it
UNIDENTIFIED_SHARE = 0.5  # a spread this wide (share of the range) is not identified
MIN_NEAR = 3  # fewer near-best trials than this leave the spread unresolved


@dataclass
class UnknownResult:
    unknown: Unknown
    best: float
    low: float  # the spread: range over the near-best trials
    high: float
    base: object  # the base model's value (None: the case has none)
    status: str  # identified | bounded below | bounded above | not identified |
    # unresolved (fewer than MIN_NEAR near-best trials)


def finite(v) -> bool:
    return v is not None and math.isfinite(v)


def near_best(done, tolerance: float):
    """(objective bound, keys of the points within it) over `done` = [(key, objective,
    params)]: sqrt(objective) <= sqrt(best) + tolerance (calibrate/run.py's docstring,
    "Spread")."""
    best = min(v for _, v, _ in done)
    bound = (math.sqrt(best) + tolerance) ** 2
    return bound, [n for n, v, _ in done if v <= bound]


def spread(unknown: Unknown, best: float, values, base) -> UnknownResult:
    """An unknown's spread over the near-best trials' `values`, and what it says."""
    low, high = min(values), max(values)
    lower = unknown.width(unknown.low, low) <= BOUND_SHARE
    upper = unknown.width(high, unknown.high) <= BOUND_SHARE
    if unknown.width(low, high) >= UNIDENTIFIED_SHARE or (lower and upper):
        status = "not identified"
    elif lower:
        status = "bounded above"  # the low end of the range is as good: only an upper bound
    elif upper:
        status = "bounded below"
    else:
        status = "identified"
    return UnknownResult(unknown, float(best), float(low), float(high), base, status)
