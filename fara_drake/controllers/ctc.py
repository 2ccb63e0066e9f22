"""CTC: computed-torque control, the project's baseline (not one of the paper's methods).
The nominal (uncertain) model's inverse dynamics at a PD(+I)-corrected acceleration,
sampled and held every control period like A1-A5:

    tau = Hhat (qddot_d + kp e + kd edot + ki int e) + Vhat qdot + ghat

It reads the state and the reference at the same sample t_k, as A1-A5 do. (Built from
Drake's InverseDynamicsController between zero-order holds, it got q(t_k) but q_d(t_(k-1)):
Drake's simultaneous discrete updates all read the state from before the update.)
int e is the rectangle sum T (e_0 + ... + e_(k-1)), kept as declared state."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .base import ModelBasedController, per_joint
from .params import ControllerParams, Rule, param

NON_NEGATIVE = Rule(low=0.0, low_closed=True)


@dataclass(frozen=True)
class CTCParams(ControllerParams):
    """PD gains of the outer loop: kp = 900, kd = 60 (critically damped at 30 rad/s), which
    keep the offset the 10 % model error and d(t) leave below 1e-2 rad (ki = 0)."""

    method = "CTC"
    kp: float | tuple = param(900.0)
    kd: float | tuple = param(60.0)
    ki: float | tuple = param(0.0, NON_NEGATIVE)


class CTCController(ModelBasedController):
    """Output `sliding_surface` is the PD term kp e + kd edot of the outer loop; memory is
    int e."""

    name = "CTC"

    def __init__(self, params: CTCParams, nominal, period: float):
        n = nominal.num_joints
        super().__init__(nominal, period, initial_memory=np.zeros(n))
        self.gains = list(zip(*per_joint(params, ("kp", "kd", "ki"), n)))

    def control(self, t, q, qdot, q_d, qdot_d, qddot_d, memory):
        w, pd, integral = [], [], []
        for (kp, kd, ki), a, b, c, d, i in zip(self.gains, q_d, q, qdot_d, qdot, memory):
            e, edot = a - b, c - d
            pd.append(kp * e + kd * edot)
            w.append(pd[-1] + ki * i)
            integral.append(i + self.period * e)
        tau = self.nominal.inverse_dynamics(q, qdot, [a + b for a, b in zip(qddot_d, w)])
        return tau, pd, integral


def make_ctc(params: CTCParams, nominal, period: float) -> CTCController:
    """A system with input ports `state`, `reference` and output port `torque`."""
    return CTCController(params, nominal, period)
