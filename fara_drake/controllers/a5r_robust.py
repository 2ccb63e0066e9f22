"""A5R: the paper's A5 (MF-NFxTSMC) with three additions for real actuators and sensors.

A5R uses A5's sliding surface (22)-(24), reaching law (38) and time-delay estimate (33)-(34)
unchanged (`a5_joint_law`, `tde_estimate`). The additions (docs/paper-notes.md, "A5R",
gives the sources and the reasons for the defaults):

(a) anti-windup: A5R clamps its command to its actuators' limits (`torque_limit`, or the
    scenario's when 0) and feeds the clamped torque to the TDE, so tau(t-j) in eq (33) is
    the torque the actuators were asked for within their range, not a command they never
    delivered. Without it the estimate integrates the difference and winds up.
(b) measurement filters: the TDE estimate passes a `tde_filter_order`-th order low-pass
    (equal first-order stages of time constant `tde_filter`), and the velocity the surface
    uses passes a first-order low-pass (`velocity_filter`). Eq (34) amplifies position
    noise by 4/j^2 at the Nyquist frequency; its noise grows as omega^2, so only a filter of
    order >= 3 makes it fall with frequency.
(c) bumpless start: the TDE history is initialised from the first measurement (the arm
    moving at its measured velocity before t = 0, no torque applied), so the estimate is
    valid from the first sample and eq (34)'s start window t <= P, in which A5 integrates
    its own command into 3-4 times its first torque, is not used. With (a), the start-up
    command stays within the limits from the first sample.
(d) delay compensation: with a sensor delay of d periods (the scenario's sensors.delay),
    the position is propagated to now with the measured velocity, q + d T qdot, and the
    measured acceleration is paired with the torque of its own time, tau(t - j - d T).

(e) the estimator of phi (`tde_estimator`, estimators.py): "adaptive" (the default since
    issue 21), (b1)'s filter with its time constant following an online estimate of the
    position noise, at most `tde_filter`, so that it all but vanishes on clean sensors;
    "lowpass", (b1)'s fixed filter (A5R before issue 21); "levant", Levant's
    differentiator as an observer of q; "kalman", a Kalman filter on the same model
    (kalman.py).

Every addition has a switch; with all of them off (anti_windup = 0, tde_filter = 0,
velocity_filter = 0, bumpless_start = 0, delay_compensation = 0) A5R computes exactly
A5's torques (with tde_filter = 0 the default "adaptive" has no filter to adapt; "levant"
and "kalman" replace eq (33) and are additions of their own).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from ..errors import ParameterError, ScenarioError
from . import estimators as est
from .a5_mf_nfxtsmc import GAIN_NAMES, A5Params, a5_law, delay_samples, tde_estimate
from .base import SampledController, per_joint
from .params import POSITIVE, Rule, param

NON_NEGATIVE = Rule(low=0.0, low_closed=True)
# Filter corners a decade above A5's fastest designed rate, 2a/vartheta = 2b/mu = 24 rad/s
# at Table 1's gains: tau = 1 / (10 * 24) s (docs/paper-notes.md, "A5R").
MEASUREMENT_FILTER = 1.0 / 240.0


@dataclass(frozen=True)
class A5RParams(A5Params):
    """A5's Table 1 gains plus the additions' parameters (module docstring):
    torque_limit = 0 (N m; 0: the scenario's actuator limits), anti_windup = 1,
    tde_filter = 1/240 s with tde_filter_order = 3, velocity_filter = 1/240 s,
    bumpless_start = 1, delay_compensation = 1; tde_estimator = "adaptive" with
    tde_noise = 0.0025 rad/s^2 and noise_window = 0.1 s (levant_L = 100, kalman_jerk = 1
    for the others: estimators.py)."""

    method = "A5R"
    # A scenario's [params.A5] serves A5R too, unless [params.A5R] sets the parameter;
    # tde_torque is A5's own (A5R feeds the TDE its clamped command, anti_windup).
    inherits = "A5"
    not_inherited = ("tde_torque",)
    torque_limit: float | tuple = param(0.0, NON_NEGATIVE)
    anti_windup: int = field(default=1)
    tde_filter: float = param(MEASUREMENT_FILTER, NON_NEGATIVE)
    tde_filter_order: int = field(default=3)
    velocity_filter: float = param(MEASUREMENT_FILTER, NON_NEGATIVE)
    bumpless_start: int = field(default=1)
    delay_compensation: int = field(default=1)
    # (e): "adaptive" won all three tests of issue 21 (docs/a5r-estimators/SUMMARY.md)
    tde_estimator: str = field(default="adaptive")
    # rad/s^2, "adaptive": the noise its filter may leave in phi_hat / Hbar (phi_bar / 4)
    tde_noise: float | tuple = param(0.0025, POSITIVE, tune=False)
    noise_window: float = param(0.1, POSITIVE, tune=False)  # s, "adaptive"
    levant_L: float | tuple = param(100.0, POSITIVE, tune=False)  # rad/s^3, "levant"
    kalman_jerk: float | tuple = param(1.0, POSITIVE, tune=False)  # rad/s^2.5, "kalman"

    def check_relations(self):
        super().check_relations()
        if self.tde_torque != "commanded":  # A5's setting, inherited; A5R has anti_windup
            raise ParameterError(
                f"A5R: parameter tde_torque = {self.tde_torque!r}: A5R feeds "
                f"the TDE the torque it clamps to its actuators' limits "
                f"(anti_windup); tde_torque is A5's"
            )
        for name in ("anti_windup", "bumpless_start", "delay_compensation"):
            if getattr(self, name) not in (0, 1) or isinstance(getattr(self, name), float):
                raise ParameterError(
                    f"A5R: parameter {name} = {getattr(self, name)!r} must be 0 (off) or 1 (on)"
                )
        order = self.tde_filter_order
        if isinstance(order, bool) or not isinstance(order, int) or not 1 <= order <= 4:
            raise ParameterError(
                f"A5R: parameter tde_filter_order = {order!r} must be a whole number from 1 to 4"
            )
        limits = np.atleast_1d(self.torque_limit)
        if np.any(limits == 0) and np.any(limits > 0):
            self.fail(
                "torque_limit",
                self.torque_limit,
                "torque_limit > 0 on every joint, or 0 for the scenario's limits",
            )
        est.check(self)
        for name in ("tde_filter", "velocity_filter", "noise_window"):
            if isinstance(getattr(self, name), tuple):
                self.fail(name, getattr(self, name), f"{name} is one number for all joints")


def low_pass_gain(time_constant: float, period: float) -> float:
    """beta of x_k = x_(k-1) + beta (u_k - x_(k-1)): the exact sampling of a first-order
    lag of `time_constant` driven by samples held over `period`; 0 when off."""
    return 1.0 - math.exp(-period / time_constant) if time_constant > 0 else 0.0


class A5RController(SampledController):
    """A5 with anti-windup, measurement filters, a bumpless TDE start and delay
    compensation. Memory: A5's (q over 2k samples, tau over k + d, newest first), then
    the filtered velocity error (n) and the TDE filter stages (order x n) when on."""

    name = "A5R"

    def __init__(
        self,
        params: A5RParams,
        num_joints: int,
        period: float,
        torque_limit=(),
        sensor_delay: int = 0,
    ):
        k = delay_samples("A5R", params.j, period)
        n = num_joints
        self.beta_v = low_pass_gain(params.velocity_filter, period)
        self.beta_f = low_pass_gain(params.tde_filter, period)
        self.order = params.tde_filter_order if self.beta_f else 0
        if isinstance(sensor_delay, bool) or not isinstance(sensor_delay, int) or sensor_delay < 0:
            raise ScenarioError(
                f"A5R: sensor_delay = {sensor_delay!r} must be a whole number of "
                f"control periods >= 0"
            )
        self.d = sensor_delay if params.delay_compensation else 0
        kind = params.tde_estimator
        self.estimator = "lowpass" if kind == "adaptive" and not self.order else kind
        self.gains = list(zip(*per_joint(params, GAIN_NAMES, n)))
        self.hbar = [g[-1] for g in self.gains]
        self.phi = est.PhiEstimator(self.estimator, params, n, period, self.hbar)
        self.own = self.phi.size
        extra = (n if self.beta_v else 0) + self.order * n + self.own
        super().__init__(n, period, initial_memory=np.zeros((3 * k + self.d) * n + extra))
        self.k = k
        self.j, self.P = params.j, params.P
        self.bumpless = bool(params.bumpless_start)
        self.limit = _limits(params, torque_limit, n) if params.anti_windup else None

    def control(self, t, q, qdot, q_d, qdot_d, qddot_d, memory):
        n, k, d = self.num_joints, self.k, self.d
        q_hist, tau_hist = memory[: 2 * k * n], memory[2 * k * n : (3 * k + d) * n]
        rest = memory[(3 * k + d) * n :]
        first = t < 0.5 * self.period
        own, rest = rest[len(rest) - self.own :], rest[: len(rest) - self.own]
        if self.bumpless and first:  # the arm moved at its measured qdot before t = 0
            q_hist = [
                x - (i // n + 1) * self.period * v
                for i, (x, v) in enumerate(zip(q * (2 * k), qdot * (2 * k)))
            ]
        started = self.bumpless or t > self.P + 1e-9 * self.period
        # The measured acceleration is d periods old: pair it with the torque of its time.
        phi_hat = tde_estimate(
            tau_hist[(k + d - 1) * n : (k + d) * n],
            self.hbar,
            q,
            q_hist[(k - 1) * n : k * n],
            q_hist[(2 * k - 1) * n :],
            self.j,
            started,
        )
        betas = [self.beta_f] * n
        if self.own:  # (e) another phi_hat, or the filter's gains from the noise measured
            phi_hat, betas, own = self._own_estimate(first, q, qdot, q_hist, own, phi_hat, betas)
        edot = [a - b for a, b in zip(qdot_d, qdot)]
        edot, phi_hat, extra = self._filtered(first, edot, phi_hat, betas, rest)
        # (d) q now, from the d-period-old measurement and its velocity.
        now = q if not d else [a + d * self.period * v for a, v in zip(q, qdot)]
        e = [a - b for a, b in zip(q_d, now)]
        tau, s, _ = a5_law(self.gains, e, edot, qddot_d, phi_hat)
        if self.limit is not None:
            tau = [min(max(x, -L), L) for x, L in zip(tau, self.limit)]
        if self.own:  # on to the next sample, under the torque held from the measurement on
            own = self.phi.to_next(own, q, (tau + tau_hist)[d * n : (d + 1) * n])
        return tau, s, q + q_hist[:-n] + tau + tau_hist[:-n] + extra + own

    def _filtered(self, first, edot, phi_hat, betas, rest):
        """(edot, phi_hat, their new filter states): the velocity error and eq (33)'s
        estimate through the filters that are on, from their states `rest`."""
        n, extra = self.num_joints, []
        if self.beta_v:  # the velocity error, filtered: no lag bias while tracking
            previous = edot if first else rest[:n]
            edot = [a + self.beta_v * (x - a) for a, x in zip(previous, edot)]
            rest, extra = rest[n:], edot
        for m in range(self.order):  # cascade of equal first-order stages, eq (33) filtered
            stage = rest[m * n : (m + 1) * n]
            phi_hat = [a + beta * (x - a) for a, x, beta in zip(stage, phi_hat, betas)]
            extra = extra + phi_hat
        return edot, phi_hat, extra

    def _own_estimate(self, first, q, qdot, q_hist, own, phi_hat, betas):
        """(phi_hat, filter gains, estimator state) of the chosen tde_estimator; at the
        first sample its state and history are the arm's at its measured velocity."""
        n = self.num_joints
        if first:
            own = self.phi.first(q, qdot)
            q_hist = [a - m * self.period * v for m in (1, 2) for a, v in zip(q, qdot)]
        phi_own, betas_own, own = self.phi.at_sample(own, q, q_hist[:n], q_hist[n : 2 * n])
        return phi_own or phi_hat, betas_own or betas, own


def _limits(params: A5RParams, scenario_limits, n: int):
    """A5R's own torque_limit, else the scenario's; None when neither gives one."""
    own = params.per_joint("torque_limit", n)
    if np.all(own > 0):
        return own.tolist()
    if not len(scenario_limits):
        return None
    if len(scenario_limits) not in (1, n):
        raise ScenarioError(
            f"A5R: the scenario's torque limit has {len(scenario_limits)} values; give 1 or {n}"
        )
    return np.broadcast_to(np.asarray(scenario_limits, dtype=float), (n,)).tolist()
