"""A4: global fixed-time nonsingular terminal SMC with a fixed-time disturbance
observer, eqs (52)-(56).

Readings of the printed equations (docs/paper-notes.md):
- eq (53) prints `C6 edot` in s; phi4 contains `C6 edot`, so s has `C6 e`.
- eq (52) prints `Xi_hat = C9(...)`; it is the derivative d/dt Xi_hat (a second-order
  fixed-time differentiator, hence C8 >= 2 sqrt(C9)).
- With `o` only inside the brackets, as printed, the integral channel is too weak at
  Table 1's gains. By default the observer runs in fast time t/o, i.e.
  d/dt Xi_hat = (C9 / o)(...); `observer_scaling = "as_printed"` keeps the printed form.
- eq (54)'s `iota2 [e]^2` is the sign-power |e| e (its derivative in eq 55 is 2 |e| edot).
- The observer is integrated by explicit Euler, one step per 1 ms sample while
  h * gain <= 1. Its first channel's gain grows with the error (theta9 > 1): at Table 1's
  gains that holds up to |qdot - x2_hat| = 0.14 rad/s, and a single step becomes unstable
  past h * gain = 2 (about 4.5 rad/s), so beyond 0.14 rad/s the update sub-steps (up to
  `observer_max_substeps`). Sub-steps hold the 1 ms measurement, which biases the steady
  state by a few per cent, so they are used only when needed.
- theta8 must exceed 0.5 (the paper prints 0 < theta8 < 1): the Xi_hat channel's exponent
  2 theta8 - 1 must be positive, or the observer is singular at zero error.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from ..errors import ParameterError
from .base import ModelBasedController, per_joint
from .params import ABOVE_ONE, UNIT_OPEN, ControllerParams, Rule, param
from .shaping import sig, sig_rate, sign

OBSERVER_SCALINGS = ("time_scaled", "as_printed")


@dataclass(frozen=True)
class A4Params(ControllerParams):
    """Table 1 values; admissible ranges as in the paper's text below eqs (52) and (56)."""

    method = "A4"
    C5: float | tuple = param(6.0)
    C6: float | tuple = param(6.0)
    C7: float | tuple = param(6.0)
    theta5: float | tuple = param(1.1, ABOVE_ONE)
    theta7: float | tuple = param(0.8, Rule(low=0.5, high=1.0))
    l: float | tuple = param(0.002, UNIT_OPEN)
    M3: float | tuple = param(0.05)
    M4: float | tuple = param(3.0)
    M5: float | tuple = param(3.0)
    M6: float | tuple = param(3.0)
    chi4: float | tuple = param(1.1, ABOVE_ONE)
    chi6: float | tuple = param(0.8, UNIT_OPEN)
    C8: float | tuple = param(2.0 * math.sqrt(6.0))
    C9: float | tuple = param(5.0)
    theta8: float | tuple = param(0.8, Rule(low=0.5, high=1.0))  # paper-notes reading 14
    theta9: float | tuple = param(1.2, Rule(low=1.0, high=1.5))
    o: float | tuple = param(0.01, UNIT_OPEN)
    observer_scaling: str = field(default="time_scaled")
    observer_max_substeps: int = field(default=32)

    def check_relations(self):
        if np.any(np.asarray(self.C8) < 2.0 * np.sqrt(np.asarray(self.C9))):
            self.fail("C8", self.C8, f"C8 >= 2 sqrt(C9) = {2.0 * np.sqrt(np.max(self.C9)):.4g}")
        if self.observer_scaling not in OBSERVER_SCALINGS:
            raise ParameterError(
                f"A4: parameter observer_scaling = {self.observer_scaling!r} must be "
                f"one of {', '.join(OBSERVER_SCALINGS)}"
            )
        steps = self.observer_max_substeps
        if isinstance(steps, bool) or not isinstance(steps, int) or steps < 1:
            raise ParameterError(
                f"A4: parameter observer_max_substeps = {steps!r} must be a whole number >= 1"
            )


def iota(theta7, l):
    """The coefficients iota1..3 of eq (54), which make omega C^1 at |e| = l."""
    return (
        (theta7 - 2.0) * (theta7 - 3.0) * l ** (theta7 - 1.0) / 2.0,
        (1.0 - theta7) * (theta7 - 3.0) * l ** (theta7 - 2.0),
        (theta7 - 1.0) * (theta7 - 2.0) * l ** (theta7 - 3.0) / 2.0,
    )


class A4Controller(ModelBasedController):
    """s = edot + C5 [e]^theta5 + C6 e + C7 omega(e) (53-55);
    tau = Hhat(qddot_d + phi4 - Xi_hat + M3 sign(s) + M4 [s]^chi4 + M5 s + M6 [s]^chi6)
          + Vhat qdot + ghat (56), Xi_hat from the observer (52)."""

    name = "A4"

    def __init__(self, params: A4Params, nominal, period: float):
        n = nominal.num_joints
        # memory = [x2_hat; Xi_hat], both zero at t = 0 (the arm starts at rest).
        super().__init__(nominal, period, initial_memory=np.zeros(2 * n))
        theta7, l = params.per_joint("theta7", n), params.per_joint("l", n)
        iotas = np.transpose(iota(theta7, l)).tolist()
        self.surface_gains = [
            tuple(g) + tuple(i)
            for g, i in zip(
                zip(*per_joint(params, ("C5", "C6", "C7", "theta5", "theta7", "l"), n)), iotas
            )
        ]
        self.reaching_gains = list(
            zip(*per_joint(params, ("M3", "M4", "M5", "M6", "chi4", "chi6"), n))
        )
        C9 = params.per_joint("C9", n)
        o = params.per_joint("o", n)
        C9_rate = C9 / o if params.observer_scaling == "time_scaled" else C9
        self.observer_gains = list(
            zip(*per_joint(params, ("C8", "theta8", "theta9", "o"), n), C9_rate.tolist())
        )
        # |qdot - x2_hat| up to which one Euler step per sample keeps h * gain <= 1.
        self.single_step_limit = [
            o * (o / (period * C8 * th9)) ** (1.0 / (th9 - 1.0))
            for C8, _, th9, o, _ in self.observer_gains
        ]
        self.max_substeps = params.observer_max_substeps

    def sliding_terms(self, e, edot):
        """(s, phi4) of eqs (53)-(55), lists over the joints."""
        s, phi4 = [], []
        for (C5, C6, C7, th5, th7, l, i1, i2, i3), ei, edi in zip(self.surface_gains, e, edot):
            if abs(ei) >= l:
                omega, omega_rate = sig(ei, th7), th7 * abs(ei) ** (th7 - 1.0) * edi
            else:
                omega = i1 * ei + i2 * abs(ei) * ei + i3 * ei**3
                omega_rate = (i1 + 2.0 * i2 * abs(ei) + 3.0 * i3 * ei * ei) * edi
            s.append(edi + C5 * sig(ei, th5) + C6 * ei + C7 * omega)
            phi4.append(C5 * sig_rate(ei, edi, th5) + C6 * edi + C7 * omega_rate)
        return s, phi4

    def virtual_acceleration(self, e, edot):
        s, phi4 = self.sliding_terms(e, edot)
        w = [
            p + M3 * sign(si) + M4 * sig(si, chi4) + M5 * si + M6 * sig(si, chi6)
            for (M3, M4, M5, M6, chi4, chi6), si, p in zip(self.reaching_gains, s, phi4)
        ]
        return w, s

    def control(self, t, q, qdot, q_d, qdot_d, qddot_d, memory):
        n = self.num_joints
        x2_hat, xi_hat = memory[:n], memory[n:]
        w, s = self.virtual_acceleration(
            [a - b for a, b in zip(q_d, q)], [a - b for a, b in zip(qdot_d, qdot)]
        )
        # Hhat^-1 (tau - Vhat qdot - ghat) of eq (52) is exactly qddot_d + w - Xi_hat.
        nominal_acceleration = [a + b - c for a, b, c in zip(qddot_d, w, xi_hat)]
        tau = self.nominal.inverse_dynamics(q, qdot, nominal_acceleration)
        return tau, s, self.observe(qdot, x2_hat, xi_hat, nominal_acceleration)

    def observe(self, qdot, x2_hat, xi_hat, nominal_acceleration):
        """Eq (52) over one sample per joint, the measured qdot and the torque held
        (explicit Euler); returns [x2_hat; Xi_hat] at the next sample."""
        x2_next, xi_next = [], []
        for (C8, th8, th9, o, C9_rate), limit, v, x2, xi, a in zip(
            self.observer_gains, self.single_step_limit, qdot, x2_hat, xi_hat, nominal_acceleration
        ):
            substeps = 1 if abs(v - x2) <= limit else self.substeps_needed(v - x2, C8, th9, o)
            h = self.period / substeps
            for _ in range(substeps):
                u = (v - x2) / o
                dx2 = C8 * (sig(u, th8) + sig(u, th9)) + xi + a
                dxi = C9_rate * (sig(u, 2.0 * th8 - 1.0) + sig(u, 2.0 * th9 - 1.0))
                x2, xi = x2 + h * dx2, xi + h * dxi
            x2_next.append(x2)
            xi_next.append(xi)
        return x2_next + xi_next

    def substeps_needed(self, error, C8, theta9, o) -> int:
        """Euler sub-steps so that h * (gain of the theta9 channel) <= 1."""
        gain = C8 * theta9 * (abs(error) / o) ** (theta9 - 1.0) / o
        return int(min(self.max_substeps, max(1, math.ceil(self.period * gain))))
