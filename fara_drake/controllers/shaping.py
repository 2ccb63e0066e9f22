"""The math every method shares, written once.

- sign-power  [x]^a = |x|^a sign(x)                       (section 2.1)
- adaptive exponent  a^sign(|x| - 1)                      (Lemma 2, eqs 9, 22, 38)
- fixed-time gain shape  y(x) = floor + (1 - floor) exp(-rate |x|)
  which is y(r) of eq (10), z(e) of eq (24) and delta(s) of eq (38).
"""

from __future__ import annotations

import numpy as np


def sig(x, a):
    """[x]^a = |x|^a sign(x), element-wise (a may be per element)."""
    return np.abs(x) ** a * np.sign(x)


def sig_rate(x, xdot, a):
    """d/dt [x]^a = a |x|^(a-1) xdot for x != 0 (a >= 1 keeps it finite at 0)."""
    return a * np.abs(x) ** (a - 1.0) * xdot


def adaptive_exponent(x, w):
    """w^sign(|x| - 1): w far from the origin (|x| > 1), 1/w near it, 1 on |x| = 1."""
    return w ** np.sign(np.abs(x) - 1.0)


def gain_shape(x, floor, rate):
    """floor + (1 - floor) exp(-rate |x|): eqs (10), (24) and delta of (38)."""
    return floor + (1.0 - floor) * np.exp(-rate * np.abs(x))


def gain_shape_rate(x, xdot, floor, rate):
    """d/dt of gain_shape: -rate (1 - floor) exp(-rate |x|) sign(x) xdot (below eq 30)."""
    return -rate * (1.0 - floor) * np.exp(-rate * np.abs(x)) * np.sign(x) * xdot


def gain_shape_bar(floor, rate):
    """The shape's value at |x| = 1: sigma_bar of eq (11), vartheta_bar of (25), mu_bar of (43)."""
    return floor + (1.0 - floor) * np.exp(-rate)


def kappa(e, p):
    """kappa(e) of eq (23): e where e = 0 (the nonsingular branch), [e]^p elsewhere."""
    return np.where(e == 0.0, e, sig(e, p))


def kappa_rate(e, edot, p):
    """kappa_dot of eq (31): edot where e = 0, p |e|^(p-1) edot elsewhere."""
    safe = np.where(e == 0.0, 1.0, np.abs(e))
    return np.where(e == 0.0, edot, p * safe ** (p - 1.0) * edot)
