"""A1: conventional sliding mode control, eqs (45)-(46)."""

from __future__ import annotations

from dataclasses import dataclass

from .base import ModelBasedController, per_joint
from .params import ControllerParams, param
from .shaping import sign


@dataclass(frozen=True)
class A1Params(ControllerParams):
    """Table 1: C0 = 6, M0 = 10, M1 = 6 (positive diagonal gains)."""

    method = "A1"
    C0: float | tuple = param(6.0)
    M0: float | tuple = param(10.0)
    M1: float | tuple = param(6.0)


class A1Controller(ModelBasedController):
    """s = edot + C0 e (45);
    tau = Hhat(qddot_d + C0 edot + M0 sign(s) + M1 s) + Vhat qdot + ghat (46)."""

    name = "A1"

    def __init__(self, params: A1Params, nominal, period: float):
        super().__init__(nominal, period)
        self.gains = list(zip(*per_joint(params, ("C0", "M0", "M1"), nominal.num_joints)))

    def virtual_acceleration(self, e, edot):
        w, s = [], []
        for (C0, M0, M1), ei, edi in zip(self.gains, e, edot):
            si = edi + C0 * ei
            w.append(C0 * edi + M0 * sign(si) + M1 * si)
            s.append(si)
        return w, s
