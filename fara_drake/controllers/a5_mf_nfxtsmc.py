"""A5: the proposed model-free nonsingular fixed-time SMC (MF-NFxTSMC),
eqs (22)-(24), (29)-(38).

The only model information is the user-chosen diagonal Hbar of eq (2); everything
else (H, V, g, friction, disturbance) is the lumped term phi of eq (3), estimated by
time-delay estimation (TDE) from the arm's own delayed samples.

Readings of the printed equations (docs/paper-notes.md):
- eq (33) prints the delayed *velocity*; TDE needs the delayed acceleration of eq (34).
- Table 1's "zeta_i = 6" is varsigma of eq (24) and its "H_hat" is Hbar.
- The delay j must be a whole number of control periods (the samples are at hand only then).
- tau(t-j) in eq (33) is A5's own command by default (`tde_torque = "commanded"`); with
  actuators that clamp it, `tde_torque = "applied"` reads the torque they delivered instead
  (docs/paper-notes.md, "Saturated actuators"). Without limits the two are the same run.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ..errors import ParameterError
from .base import SampledController, per_joint
from .params import ABOVE_ONE, AT_LEAST_ONE, UNIT_OPEN, ControllerParams, Rule, param
from .shaping import adaptive_exponent, gain_shape, gain_shape_rate, kappa, kappa_rate, sig, sign


@dataclass(frozen=True)
class A5Params(ControllerParams):
    """Table 1: a = 6, vartheta = 0.5, varsigma = 6, alpha = 1.25, phi_bar = 0.01, b = 6,
    mu = 0.5, epsilon = 6, lambda = 1.25, Hbar = diag(0.4, 0.8, 0.2), j = 0.001 s, P = 0.002 s."""

    method = "A5"
    aliases = {"lambda": "lambda_"}
    a: float | tuple = param(6.0)
    vartheta: float | tuple = param(0.5, UNIT_OPEN)
    varsigma: float | tuple = param(6.0, AT_LEAST_ONE)
    alpha: float | tuple = param(1.25, Rule(low=1.0, high=2.0))
    phi_bar: float | tuple = param(0.01)
    b: float | tuple = param(6.0)
    mu: float | tuple = param(0.5, UNIT_OPEN)
    epsilon: float | tuple = param(6.0, AT_LEAST_ONE)
    lambda_: float | tuple = param(1.25, ABOVE_ONE)
    Hbar: float | tuple = param((0.4, 0.8, 0.2))
    j: float = param(0.001, tune=False)  # the TDE delay and window: timing, not gains
    P: float = param(0.002, tune=False)
    # Which torque eq (33)'s tau(t-j) is: A5's command (the paper's text) or the torque
    # the actuators delivered (input port `applied_torque`). A setting, not a gain.
    tde_torque: str = field(default="commanded")

    def check_relations(self):
        if self.tde_torque not in TDE_TORQUES:
            raise ParameterError(
                f"{self.method}: parameter tde_torque = {self.tde_torque!r} must be one "
                f"of {', '.join(repr(x) for x in TDE_TORQUES)}"
            )
        for name in ("j", "P"):
            if isinstance(getattr(self, name), tuple):
                self.fail(name, getattr(self, name), f"{name} is one number for all joints")
        if self.P < 2.0 * self.j - 1e-15:
            self.fail("P", self.P, f"P >= 2 j = {2.0 * self.j:g}")


TDE_TORQUES = ("commanded", "applied")
GAIN_NAMES = (
    "a",
    "vartheta",
    "varsigma",
    "alpha",
    "phi_bar",
    "b",
    "mu",
    "epsilon",
    "lambda_",
    "Hbar",
)


def a5_joint_law(g, e, edot, qddot_d, phi_hat):
    """(tau, s, psi) of one joint, eqs (22)-(24), (30), (36)-(38), given phi_hat.

    `g` holds that joint's (a, vartheta, varsigma, alpha, phi_bar, b, mu, epsilon,
    lambda, Hbar)."""
    a, vartheta, varsigma, alpha, phi_bar, b, mu, epsilon, lam, hbar = g
    p = adaptive_exponent(e, alpha)  # p_i below (24)
    z = gain_shape(e, vartheta, varsigma)  # (24)
    z_rate = gain_shape_rate(e, edot, vartheta, varsigma)
    k, k_rate = kappa(e, p), kappa_rate(e, edot, p)  # (23), (31)
    s = edot + 2.0 * a / z * k  # (22)
    psi = 2.0 * a / (z * z) * (k_rate * z - k * z_rate)  # (30)
    K = 2.0 * b / gain_shape(s, mu, epsilon)  # K below (38)
    reaching = phi_bar * sign(s) + K * sig(s, adaptive_exponent(s, lam))  # (38) / Hbar
    return phi_hat + hbar * (qddot_d + psi + reaching), s, psi  # (36)-(38)


def a5_law(gains, e, edot, qddot_d, phi_hat):
    """a5_joint_law over the joints: lists (tau, s, psi)."""
    out = [a5_joint_law(*args) for args in zip(gains, e, edot, qddot_d, phi_hat)]
    return [o[0] for o in out], [o[1] for o in out], [o[2] for o in out]


def tde_estimate(tau_delayed, hbar, q, q_delayed, q_delayed2, j, started: bool):
    """phi_hat = tau(t-j) - Hbar qddot(t-j) (33), qddot(t-j) by eq (34) (0 until t > P)."""
    if not started:
        return list(tau_delayed)
    return [
        tau - h * (x - 2.0 * x1 + x2) / (j * j)
        for tau, h, x, x1, x2 in zip(tau_delayed, hbar, q, q_delayed, q_delayed2)
    ]


def delay_samples(method: str, j: float, period: float) -> int:
    """k = j / T, the TDE delay of eqs (33)-(34) in control periods; j must be a whole
    number (>= 1) of them."""
    k = round(j / period)
    if k < 1 or abs(k * period - j) > 1e-9 * period:
        raise ParameterError(
            f"{method}: parameter j = {j:g} must be a whole number of "
            f"control periods ({period:g} s)"
        )
    return k


class A5Controller(SampledController):
    """TDE + fixed-time sliding surface + fixed-time reaching law. Model-free: no plant
    terms, only Hbar. Memory = the last 2k samples of q and the last k torques (j = k T),
    newest first.

    Torque line. "commanded": after the update at t_m it holds tau_m, ..., tau_(m-k+1),
    the commands, so at t_m' = t_(m+1) its k-th entry is tau(t - j). "applied": the input
    port `applied_torque` read at the update at t_m is what the actuators delivered over
    [t_(m-1), t_m), i.e. in response to the held tau_(m-1) (every discrete update sees
    the state before that instant's updates); it is shifted in first, so the k-th entry
    is the delivered torque over [t_(m-k), t_(m-k+1)), the same sample index as the
    command it replaces. With no actuator limits the port is tau_(m-1) itself, bit for
    bit, and both settings give the same run."""

    name = "A5"

    def __init__(self, params: A5Params, num_joints: int, period: float):
        k = delay_samples("A5", params.j, period)
        n = num_joints
        super().__init__(n, period, initial_memory=np.zeros(3 * k * n))
        self.k = k
        self.gains = list(zip(*per_joint(params, GAIN_NAMES, n)))
        self.hbar = [g[-1] for g in self.gains]
        self.j, self.P = params.j, params.P
        self.applied = params.tde_torque == "applied"
        if self.applied:
            self.declare_applied_torque_input()

    def control(self, t, q, qdot, q_d, qdot_d, qddot_d, memory, applied=None):
        n, k = self.num_joints, self.k
        q_hist, tau_hist = memory[: 2 * k * n], memory[2 * k * n :]
        if self.applied:
            tau_hist = applied + tau_hist[:-n]
        started = t > self.P + 1e-9 * self.period
        phi_hat = tde_estimate(
            tau_hist[(k - 1) * n : k * n],
            self.hbar,
            q,
            q_hist[(k - 1) * n : k * n],
            q_hist[(2 * k - 1) * n :],
            self.j,
            started,
        )
        e = [a - b for a, b in zip(q_d, q)]
        edot = [a - b for a, b in zip(qdot_d, qdot)]
        tau, s, _ = a5_law(self.gains, e, edot, qddot_d, phi_hat)
        memory = q + q_hist[:-n] + (tau_hist if self.applied else tau + tau_hist[:-n])
        return tau, s, memory
