"""A2: finite-time (nonsingular terminal) SMC, eqs (47)-(48)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .base import ModelBasedController, per_joint
from .params import ControllerParams, Rule, param
from .shaping import sig, sign

THETA2_RANGE = Rule(low=1.0, high=2.0)


@dataclass(frozen=True)
class A2Params(ControllerParams):
    """Table 1: C1 = 6, C2 = 0.8, theta1 = 1.1, theta2 = 1.08, M0 = 10, M1 = 6;
    the paper requires theta1 > theta2 and 1 < theta2 < 2."""

    method = "A2"
    C1: float | tuple = param(6.0)
    C2: float | tuple = param(0.8)
    theta1: float | tuple = param(1.1)
    theta2: float | tuple = param(1.08, THETA2_RANGE)
    M0: float | tuple = param(10.0)
    M1: float | tuple = param(6.0)

    def check_relations(self):
        if np.any(np.asarray(self.theta1) <= np.asarray(self.theta2)):
            self.fail("theta1", self.theta1, f"theta1 > theta2 = {self.theta2}")


class A2Controller(ModelBasedController):
    """s = e + C1 [e]^theta1 + C2 [edot]^theta2 (47);
    tau = Hhat(qddot_d + phi2 + M0 sign(s) + M1 s) + Vhat qdot + ghat (48), with
    phi2 = (1 + C1 theta1 |e|^(theta1-1)) [edot]^(2-theta2) / (C2 theta2)."""

    name = "A2"

    def __init__(self, params: A2Params, nominal, period: float):
        super().__init__(nominal, period)
        self.gains = list(
            zip(
                *per_joint(
                    params, ("C1", "C2", "theta1", "theta2", "M0", "M1"), nominal.num_joints
                )
            )
        )

    def virtual_acceleration(self, e, edot):
        w, s = [], []
        for (C1, C2, th1, th2, M0, M1), ei, edi in zip(self.gains, e, edot):
            si = ei + C1 * sig(ei, th1) + C2 * sig(edi, th2)
            phi2 = (1.0 + C1 * th1 * abs(ei) ** (th1 - 1.0)) * sig(edi, 2.0 - th2) / (C2 * th2)
            w.append(phi2 + M0 * sign(si) + M1 * si)
            s.append(si)
        return w, s
