"""A1: conventional sliding mode control, eqs (45)-(46)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .base import ModelBasedController
from .params import ControllerParams, param


@dataclass(frozen=True)
class A1Params(ControllerParams):
    """Table 1: C0 = 6, M0 = 10, M1 = 6 (positive diagonal gains)."""

    method = "A1"
    C0: float | tuple = param(6.0)
    M0: float | tuple = param(10.0)
    M1: float | tuple = param(6.0)


class A1Controller(ModelBasedController):
    """s = edot + C0 e (45); tau = Hhat(qddot_d + C0 edot + M0 sign(s) + M1 s) + Vhat qdot + ghat (46)."""

    name = "A1"

    def __init__(self, params: A1Params, nominal, period: float):
        super().__init__(nominal, period)
        n = nominal.num_joints
        self.C0, self.M0, self.M1 = (params.per_joint(k, n) for k in ("C0", "M0", "M1"))

    def virtual_acceleration(self, e, edot):
        s = edot + self.C0 * e
        return self.C0 * edot + self.M0 * np.sign(s) + self.M1 * s, s
