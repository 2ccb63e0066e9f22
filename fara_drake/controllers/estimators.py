"""A5R's optional estimators of the lumped term phi of eq (3) (issue 21, item 2).

A5's TDE (33)-(34) takes the acceleration from the second difference of the measured
positions. It is exact to O(j) when the positions are clean and amplifies white position
noise by sqrt(6) / j^2. A5R's "lowpass" (its design before issue 21) follows it with a
fixed low-pass (`a5r_robust.py`, addition b1), which costs accuracy when the positions
are clean. The alternatives here are chosen by A5RParams.tde_estimator:

- "adaptive" (A5R's default): the same low-pass cascade, but its time constant follows an online
  estimate of the position noise, so it all but vanishes on clean measurements.
  * Noise. For white noise of std sigma the third difference q_k - 3 q_(k-1) + 3 q_(k-2)
    - q_(k-3) has variance 20 sigma^2 (1 + 9 + 9 + 1). A smooth motion leaves only
    j^3 q''' there. `noise_variance` averages its square / 20 exponentially over
    `noise_window` seconds.
  * Time constant. An m-th order filter of time constant tau after eq (34) leaves an
    acceleration noise of variance sigma^2 T / (2 pi) * int w^4 / (1 + w^2 tau^2)^m dw
    = sigma^2 T B(5/2, m - 5/2) / (2 pi tau^5) (m >= 3; the continuous-time limit,
    tau >> T). `adaptive_time_constant` solves it for the tau that leaves `tde_noise`
    (rad/s^2), capped at `tde_filter` (never heavier than the fixed filter; with
    tde_filter = 0 there is no filter to adapt and the estimator is off).
- "levant": Levant's robust exact differentiator of second order (Levant 2003), written
  as an observer of q with A5's own model (2): qddot = Hbar^-1 (tau - phi). Its states
  are z0 ~ q, z1 ~ qdot, z2 ~ -phi / Hbar, and phi_hat = -Hbar z2 replaces eq (33).
  `levant_step` is the explicit discretisation with the Taylor term of Livne & Levant
  (2014), which keeps the differentiator's accuracy asymptotics at the sample T. L bounds
  |d/dt (phi / Hbar)|.
- "kalman": a Kalman filter on the same model, the position variance the "adaptive"
  estimate (kalman.py).

Every function takes and returns plain floats of one joint; the controller keeps the
states in its declared discrete state (docs/paper-notes.md, "A5R's estimators of phi").
"""

from __future__ import annotations

import math

from ..errors import ParameterError
from . import kalman
from .shaping import sig, sign

ESTIMATORS = ("lowpass", "adaptive", "levant", "kalman")
# Levant (2003)'s parameters for the second-order differentiator, recursive form
# (lambda_2, lambda_1, lambda_0) = (2, 1.5, 1.1); non-recursive: (2, 1.5 sqrt(2), 1.1).
LEVANT_LAMBDAS = (2.0, 1.5 * math.sqrt(2.0), 1.1)


def third_difference(q: float, q1: float, q2: float, q3: float) -> float:
    """q_k - 3 q_(k-1) + 3 q_(k-2) - q_(k-3): 20 sigma^2 in variance for white noise."""
    return q - 3.0 * q1 + 3.0 * q2 - q3


def noise_variance(previous: float, d3: float, gain: float) -> float:
    """The next exponential average of d3^2 / 20 (the white-noise variance estimate);
    `gain` = 1 - exp(-T / noise_window)."""
    return previous + gain * (d3 * d3 / 20.0 - previous)


def filter_noise_integral(order: int) -> float:
    """B(5/2, m - 5/2) = int x^4 / (1 + x^2)^m dx over the real line (m >= 3)."""
    if order < 3:  # a bug: A5RParams refuses order < 3 for the adaptive filter (check)
        raise ValueError(f"order = {order}: the acceleration noise falls only for order >= 3")
    return math.gamma(2.5) * math.gamma(order - 2.5) / math.gamma(order)


def adaptive_time_constant(
    variance: float, period: float, order: int, target: float, ceiling: float
) -> float:
    """tau with sigma^2 T B / (2 pi tau^5) = target^2 (module docstring), <= ceiling;
    0 for a variance of 0."""
    if variance <= 0.0:
        return 0.0
    spread = math.sqrt(variance * period * filter_noise_integral(order) / (2.0 * math.pi))
    return min(ceiling, (spread / target) ** 0.4)


def levant_step(z: tuple, f: float, u: float, L: float, period: float) -> tuple:
    """(z0, z1, z2) one period on from the measurement f at this sample, with the known
    input u (Hbar^-1 tau held over the period), by Livne & Levant (2014):
        v0 = z1 - l2 L^(1/3) [z0 - f]^(2/3),  v1 = u + z2 - l1 L^(2/3) [z0 - f]^(1/3),
        v2 = -l0 L sign(z0 - f),
        z0+ = z0 + T v0 + T^2 / 2 (u + z2),   z1+ = z1 + T v1,   z2+ = z2 + T v2."""
    z0, z1, z2 = z
    l2, l1, l0 = LEVANT_LAMBDAS
    e = z0 - f
    v0 = z1 - l2 * L ** (1.0 / 3.0) * sig(e, 2.0 / 3.0)
    v1 = u + z2 - l1 * L ** (2.0 / 3.0) * sig(e, 1.0 / 3.0)
    v2 = -l0 * L * sign(e)
    return (
        z0 + period * v0 + 0.5 * period * period * (u + z2),
        z1 + period * v1,
        z2 + period * v2,
    )


def check(params) -> None:
    """A5RParams' rules for the estimator settings (its check_relations calls this)."""
    kind = params.tde_estimator
    if kind not in ESTIMATORS:
        raise ParameterError(
            f"A5R: parameter tde_estimator = {kind!r} must be one of "
            f"{', '.join(repr(x) for x in ESTIMATORS)}"
        )
    if kind == "adaptive" and params.tde_filter > 0 and params.tde_filter_order < 3:
        params.fail(
            "tde_filter_order",
            params.tde_filter_order,
            "tde_filter_order >= 3 with tde_estimator = 'adaptive' (the noise of "
            "eq (34) falls with frequency only from order 3)",
        )


class PhiEstimator:
    """The chosen estimator's arithmetic for A5RController; it holds settings only. Its
    state (per joint, newest first) lives in the controller's declared discrete state:
    adaptive [q_(k-3); variance], levant [z0; z1; z2], kalman [x (3); P (6); q_(k-3);
    variance] (kalman.py)."""

    SIZES = {"lowpass": 0, "adaptive": 2, "levant": 3, "kalman": 11}

    def __init__(self, kind: str, params, n: int, period: float, hbar: list):
        self.kind, self.n, self.period, self.hbar, self.params = kind, n, period, hbar, params
        self.size = self.SIZES[kind] * n
        self.levant_L = params.per_joint("levant_L", n).tolist()
        self.targets = params.per_joint("tde_noise", n).tolist()
        self.gain = 1.0 - math.exp(-period / params.noise_window)

    def first(self, q: list, qdot: list) -> list:
        """The state at the first sample: the arm moving at its measured velocity, no
        torque applied before (A5R's bumpless start), no noise measured yet."""
        n, back = self.n, [a - 3.0 * self.period * v for a, v in zip(q, qdot)]
        if self.kind == "adaptive":
            return back + [0.0] * n
        if self.kind == "levant":
            return list(q) + list(qdot) + [0.0] * n
        return list(q) + list(qdot) + [0.0] * (7 * n) + back + [0.0] * n

    def variance(self, tail: list, q: list, q1: list, q2: list) -> list:
        """[q_(k-2); variance] for the next sample from tail = [q_(k-3); variance]."""
        n = self.n
        return list(q2) + [
            noise_variance(v, third_difference(a, b, c, d), self.gain)
            for v, a, b, c, d in zip(tail[n:], q, q1, q2, tail[:n])
        ]

    def at_sample(self, state: list, q: list, q1: list, q2: list):
        """(phi_hat or None, filter gains or None, state): phi_hat replaces eq (33)'s,
        the gains the fixed filter's; q1, q2 are the previous two measured positions."""
        n = self.n
        if self.kind == "levant":
            return [-h * z for h, z in zip(self.hbar, state[2 * n :])], None, state
        tail = self.variance(state[-2 * n :], q, q1, q2)
        if self.kind == "adaptive":
            order, ceiling = self.params.tde_filter_order, self.params.tde_filter
            taus = [
                adaptive_time_constant(v, self.period, order, target, ceiling)
                for v, target in zip(tail[n:], self.targets)
            ]
            return (
                None,
                [1.0 - math.exp(-self.period / tau) if tau > 0 else 1.0 for tau in taus],
                tail,
            )
        xs, ps = [], []
        for i in range(n):
            x, p = kalman.update(
                tuple(state[i::n][:3]), tuple(state[3 * n + i :: n][:6]), q[i], tail[n + i]
            )
            xs.append(x)
            ps.append(p)
        return (
            [-h * x[2] for h, x in zip(self.hbar, xs)],
            None,
            _columns(xs) + _columns(ps) + tail,
        )

    def to_next(self, state: list, q: list, tau_held: list) -> list:
        """The state at the next sample, under the torque held over the period that the
        measurement q opens (d periods old with a sensor delay)."""
        n, T = self.n, self.period
        u = [t / h for t, h in zip(tau_held, self.hbar)]
        if self.kind == "levant":
            return _columns(
                [
                    levant_step(tuple(state[i::n][:3]), q[i], u[i], self.levant_L[i], T)
                    for i in range(n)
                ]
            )
        if self.kind == "kalman":
            jerk = self.params.per_joint("kalman_jerk", n).tolist()
            out = [
                kalman.predict(
                    tuple(state[i::n][:3]), tuple(state[3 * n + i :: n][:6]), u[i], jerk[i], T
                )
                for i in range(n)
            ]
            return _columns([o[0] for o in out]) + _columns([o[1] for o in out]) + state[9 * n :]
        return state


def _columns(rows: list) -> list:
    """[(a0, b0), (a1, b1)] -> [a0, a1, b0, b1]: per-joint tuples to the state layout."""
    return [x for column in zip(*rows) for x in column]
