"""A5R's "kalman" estimator of phi (issue 21, item 2): a Kalman filter on A5's own model.

Per joint, eq (2) read as A5's TDE reads it: qddot = Hbar^-1 tau - phi / Hbar. The state
x = (q, qdot, w), w = -phi / Hbar, with the torque held over each period (zero-order
hold) and w a random walk: dw/dt is white noise of intensity `kalman_jerk`^2
(rad^2 s^-5), the one modelling choice. The measurement is q, with the variance the
"adaptive" estimator measures online from the third difference (estimators.py), so the
filter trusts clean positions (its gain tends to the measurement's) and averages noisy
ones. phi_hat = -Hbar w replaces eq (33). (Kalman 1960; the lumped term as an extra state
of a known-input model is the extended-state observer of Han 2009, with the gain of a
Kalman filter.)

Discretisation (exact for the held input): F = [[1, T, T^2/2], [0, 1, T], [0, 0, 1]],
G = (T^2/2, T, 0), Q = kalman_jerk^2 [[T^5/20, T^4/8, T^3/6], [T^4/8, T^3/3, T^2/2],
[T^3/6, T^2/2, T]]. P is kept as its six distinct entries (p00, p01, p02, p11, p12, p22).
"""

from __future__ import annotations

# Positions are doubles near 1 rad (eps 2e-16): a measured variance below (1e-10 rad)^2
# is rounding, not noise, and would make the update divide by almost nothing.
VARIANCE_FLOOR = 1e-20


def update(x: tuple, p: tuple, y: float, variance: float):
    """(x, P) after the measurement y of q with the given variance (H = [1, 0, 0])."""
    p00, p01, p02, p11, p12, p22 = p
    s = p00 + max(variance, VARIANCE_FLOOR)
    k0, k1, k2 = p00 / s, p01 / s, p02 / s
    r = y - x[0]
    x = (x[0] + k0 * r, x[1] + k1 * r, x[2] + k2 * r)
    p = (
        p00 - k0 * p00,
        p01 - k0 * p01,
        p02 - k0 * p02,
        p11 - k1 * p01,
        p12 - k1 * p02,
        p22 - k2 * p02,
    )
    return x, p


def predict(x: tuple, p: tuple, u: float, jerk: float, period: float):
    """(x, P) one period on under the held input u = Hbar^-1 tau (module docstring)."""
    a, b = period, 0.5 * period * period
    p00, p01, p02, p11, p12, p22 = p
    x = (x[0] + a * x[1] + b * (x[2] + u), x[1] + a * (x[2] + u), x[2])
    r0 = (p00 + a * p01 + b * p02, p01 + a * p11 + b * p12, p02 + a * p12 + b * p22)
    r1 = (p01 + a * p02, p11 + a * p12, p12 + a * p22)  # rows of F P (symmetric P)
    q = jerk * jerk
    t2, t3, t4, t5 = period**2, period**3, period**4, period**5
    p = (
        r0[0] + a * r0[1] + b * r0[2] + q * t5 / 20.0,
        r0[1] + a * r0[2] + q * t4 / 8.0,
        r0[2] + q * t3 / 6.0,
        r1[1] + a * r1[2] + q * t3 / 3.0,
        r1[2] + q * t2 / 2.0,
        p22 + q * period,
    )
    return x, p
