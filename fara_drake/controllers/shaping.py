"""The math every method shares, written once.

- sign-power  [x]^a = |x|^a sign(x)                       (section 2.1)
- adaptive exponent  a^sign(|x| - 1)                      (Lemma 2, eqs 9, 22, 38)
- fixed-time gain shape  y(x) = floor + (1 - floor) exp(-rate |x|)
  which is y(r) of eq (10), z(e) of eq (24) and delta(s) of eq (38).

These run once per joint in every 1 ms controller update, so they take and return
plain floats: for a handful of joints, Python's `math` is several times faster than
numpy's per-call overhead (benchmarks/, docs/performance.md).
"""

from __future__ import annotations

import math

import numpy as np


def sign(x: float) -> float:
    """sign(x) in {-1, 0, 1}."""
    return 1.0 if x > 0.0 else (-1.0 if x < 0.0 else 0.0)


def sig(x: float, a: float) -> float:
    """[x]^a = |x|^a sign(x); 0 at x = 0 for every a."""
    if x == 0.0:
        return 0.0
    return abs(x) ** a if x > 0.0 else -(abs(x) ** a)


def sig_rate(x: float, xdot: float, a: float) -> float:
    """d/dt [x]^a = a |x|^(a-1) xdot; callers use a >= 1, finite at x = 0."""
    return a * abs(x) ** (a - 1.0) * xdot


def adaptive_exponent(x: float, w: float) -> float:
    """w^sign(|x| - 1): w far from the origin (|x| > 1), 1/w near it, 1 on |x| = 1."""
    ax = abs(x)
    return w if ax > 1.0 else (1.0 / w if ax < 1.0 else 1.0)


def gain_shape(x: float, floor: float, rate: float) -> float:
    """floor + (1 - floor) exp(-rate |x|): eqs (10), (24) and delta of (38)."""
    return floor + (1.0 - floor) * math.exp(-rate * abs(x))


def gain_shape_rate(x: float, xdot: float, floor: float, rate: float) -> float:
    """d/dt of gain_shape: -rate (1 - floor) exp(-rate |x|) sign(x) xdot (below eq 30)."""
    return -rate * (1.0 - floor) * math.exp(-rate * abs(x)) * sign(x) * xdot


def gain_shape_bar(floor, rate):
    """The shape at |x| = 1: sigma_bar of eq (11), vartheta_bar of (25), mu_bar of (43).
    Set-up only, so it also takes per-joint arrays."""
    return floor + (1.0 - floor) * np.exp(-np.asarray(rate, dtype=float))


def kappa(e: float, p: float) -> float:
    """kappa(e) of eq (23): e where e = 0 (the nonsingular branch), [e]^p elsewhere."""
    return e if e == 0.0 else sig(e, p)


def kappa_rate(e: float, edot: float, p: float) -> float:
    """kappa_dot of eq (31): edot where e = 0, p |e|^(p-1) edot elsewhere."""
    return edot if e == 0.0 else p * abs(e) ** (p - 1.0) * edot
