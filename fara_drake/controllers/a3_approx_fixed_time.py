"""A3: approximate fixed-time SMC, eqs (49)-(51)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .base import ModelBasedController
from .params import ABOVE_ONE, UNIT_OPEN, ControllerParams, param
from .shaping import sig, sig_rate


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
        n = nominal.num_joints
        (self.C3, self.C4, self.theta3, self.theta4, self.zeta, self.M0, self.M2,
         self.chi2) = (params.per_joint(k, n) for k in
                       ("C3", "C4", "theta3", "theta4", "zeta", "M0", "M2", "chi2"))

    def virtual_acceleration(self, e, edot):
        outer = np.abs(e) >= self.zeta
        # Inner branch of eq (50): zeta^(theta3 - 1) e, so v is continuous at |e| = zeta.
        slope = self.zeta ** (self.theta3 - 1.0)
        safe = np.where(outer, np.abs(e), 1.0)
        v = np.where(outer, sig(e, self.theta3), slope * e)
        v_rate = np.where(outer, self.theta3 * safe ** (self.theta3 - 1.0) * edot, slope * edot)
        s = edot + self.C3 * v + self.C4 * sig(e, self.theta4)
        phi3 = self.C3 * v_rate + self.C4 * sig_rate(e, edot, self.theta4)
        return phi3 + self.M0 * np.sign(s) + self.M2 * sig(s, self.chi2), s
