"""A3: approximate fixed-time SMC, eqs (49)-(51)."""

from __future__ import annotations

from dataclasses import dataclass

from .base import ModelBasedController, per_joint
from .params import ABOVE_ONE, UNIT_OPEN, ControllerParams, param
from .shaping import sig, sig_rate, sign


@dataclass(frozen=True)
class A3Params(ControllerParams):
    """Table 1: C3 = 6, C4 = 6, theta3 = 0.8, theta4 = 1.1, zeta = 0.002, M0 = 10, M2 = 6,
    chi2 = 1.1; the paper requires 0 < theta3 < 1, theta4 > 1, 0 < zeta < 1, chi2 > 1."""

    method = "A3"
    C3: float | tuple = param(6.0)
    C4: float | tuple = param(6.0)
    theta3: float | tuple = param(0.8, UNIT_OPEN)
    theta4: float | tuple = param(1.1, ABOVE_ONE)
    zeta: float | tuple = param(0.002, UNIT_OPEN)
    M0: float | tuple = param(10.0)
    M2: float | tuple = param(6.0)
    chi2: float | tuple = param(1.1, ABOVE_ONE)


class A3Controller(ModelBasedController):
    """s = edot + C3 v(e) + C4 [e]^theta4 (49), v linear inside |e| < zeta (50);
    tau = Hhat(qddot_d + phi3 + M0 sign(s) + M2 [s]^chi2) + Vhat qdot + ghat (51)."""

    name = "A3"

    def __init__(self, params: A3Params, nominal, period: float):
        super().__init__(nominal, period)
        self.gains = list(
            zip(
                *per_joint(
                    params,
                    ("C3", "C4", "theta3", "theta4", "zeta", "M0", "M2", "chi2"),
                    nominal.num_joints,
                )
            )
        )

    def virtual_acceleration(self, e, edot):
        w, s = [], []
        for (C3, C4, th3, th4, zeta, M0, M2, chi2), ei, edi in zip(self.gains, e, edot):
            if abs(ei) >= zeta:
                v, v_rate = sig(ei, th3), th3 * abs(ei) ** (th3 - 1.0) * edi
            else:  # eq (50)'s inner branch keeps v continuous at |e| = zeta
                slope = zeta ** (th3 - 1.0)
                v, v_rate = slope * ei, slope * edi
            si = edi + C3 * v + C4 * sig(ei, th4)
            phi3 = C3 * v_rate + C4 * sig_rate(ei, edi, th4)
            w.append(phi3 + M0 * sign(si) + M2 * sig(si, chi2))
            s.append(si)
        return w, s
