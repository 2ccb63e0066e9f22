"""A controller you bring: PD with gravity compensation, sampled every control period.

    tau = Kp e + Kd edot + ghat(q)

with ghat from the nominal model fara-drake hands to every factory (the arm scaled by the
scenario's model-error factor). Run it like a built-in method:

    fara-drake run --case sinusoidal --controller examples/pd_gravity.py:make_controller
    fara-drake run --case sinusoidal --param kp=400 \
        --controller examples.pd_gravity:make_controller

or register it from an installed package, under a name of your choice:

    [project.entry-points."fara_drake.controllers"]
    PDG = "my_package.pd_gravity:make_controller"
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from pydrake.systems.framework import LeafSystem

from fara_drake.controllers.params import ControllerParams, param


@dataclass(frozen=True)
class PDGravityParams(ControllerParams):
    """Gains per joint (scalars are spread over the joints); both must be positive."""

    method = "PD+g"
    kp: float | tuple = param(400.0)
    kd: float | tuple = param(40.0)


class PDGravity(LeafSystem):
    """Samples `state` and `reference`, holds `torque` until the next sample."""

    def __init__(self, params: PDGravityParams, nominal, period: float):
        super().__init__()
        n = nominal.num_joints
        self._nominal = nominal
        self._kp, self._kd = params.per_joint("kp", n), params.per_joint("kd", n)
        self._state = self.DeclareVectorInputPort("state", 2 * n)
        self._reference = self.DeclareVectorInputPort("reference", 3 * n)
        self._tau = self.DeclareDiscreteState(n)
        self.DeclareStateOutputPort("torque", self._tau)
        self.DeclarePeriodicDiscreteUpdateEvent(period, 0.0, self._update)

    def _update(self, context, discrete_state):
        n = len(self._kp)
        x, r = self._state.Eval(context), self._reference.Eval(context)
        q, qdot = x[:n], x[n:]
        gravity = np.asarray(self._nominal.inverse_dynamics(q, np.zeros(n), np.zeros(n)))
        tau = self._kp * (r[:n] - q) + self._kd * (r[n : 2 * n] - qdot) + gravity
        discrete_state.get_mutable_vector(self._tau).SetFromVector(tau)


def make_controller(*, num_joints: int, period: float, nominal, params: PDGravityParams):
    """PD with gravity compensation (examples/pd_gravity.py)."""
    assert nominal.num_joints == num_joints
    return PDGravity(params, nominal, period)


make_controller.params = PDGravityParams
