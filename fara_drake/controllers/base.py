"""Digital controllers: a LeafSystem that samples [q; qdot] and [q_d; qdot_d; qddot_d]
every control period and holds its torque until the next sample (zero-order hold).

All memory lives in declared discrete state: group `torque`, group `sliding_surface`
and, for methods that need it, one `memory` group (A4's observer, A5's delayed samples).
The update works on lists of floats, one entry per joint (see shaping.py for why).
"""

from __future__ import annotations

import math

import numpy as np
from pydrake.systems.framework import LeafSystem

from ..errors import INTERRUPTIONS, ControllerFailure, ScenarioError, SimulationDiverged


class SampledController(LeafSystem):
    """Base of A1-A5. Subclasses implement `control`."""

    name = "?"

    def __init__(self, num_joints: int, period: float, initial_memory=None):
        super().__init__()
        if not (np.isfinite(period) and period > 0):
            raise ScenarioError(f"control_period = {period}: must be a positive number of seconds")
        n = num_joints
        self.num_joints = n
        self.period = period
        self._state = self.DeclareVectorInputPort("state", 2 * n)
        self._reference = self.DeclareVectorInputPort("reference", 3 * n)
        self._tau = self.DeclareDiscreteState(n)
        self._s = self.DeclareDiscreteState(n)
        self._memory = None
        self._applied = None
        if initial_memory is not None and len(initial_memory):
            self._memory = self.DeclareDiscreteState(np.asarray(initial_memory, dtype=float))
        self.DeclareStateOutputPort("torque", self._tau)
        self.DeclareStateOutputPort("sliding_surface", self._s)
        self.DeclarePeriodicDiscreteUpdateEvent(period, 0.0, self._update)

    def declare_applied_torque_input(self) -> None:
        """An input port `applied_torque` (n): the torque the actuators delivered over the
        last period (build_diagram connects it); `control` then gets it as `applied`."""
        self._applied = self.DeclareVectorInputPort("applied_torque", self.num_joints)

    def control(self, t, q, qdot, q_d, qdot_d, qddot_d, memory):
        """(tau, s, new_memory) for one sample; all arguments are lists of floats."""
        raise NotImplementedError

    def _update(self, context, discrete_state):
        n = self.num_joints
        x = self._state.Eval(context).tolist()
        r = self._reference.Eval(context).tolist()
        memory = None
        if self._memory is not None:
            memory = context.get_discrete_state(self._memory).get_value().tolist()
        t = context.get_time()
        extra = {} if self._applied is None else {"applied": self._applied.Eval(context).tolist()}
        try:
            tau, s, memory = self.control(
                t, x[:n], x[n:], r[:n], r[n : 2 * n], r[2 * n :], memory, **extra
            )
        except ArithmeticError as err:  # overflow, 0 ** -a: the state has run away
            errors = [abs(a - b) for a, b in zip(r[:n], x[:n])]
            joint = errors.index(max(errors)) + 1
            raise SimulationDiverged(
                t,
                joint,
                f"{self.name}'s control law failed ({err}); largest tracking error on this joint",
            ) from None
        except (SimulationDiverged, SystemExit, *INTERRUPTIONS):  # SystemExit: sim/simulation.py
            raise
        except BaseException as err:  # anything else is a bug in the law, not a divergence
            raise ControllerFailure(self.name, t, err) from err
        if not math.isfinite(math.fsum(abs(v) for v in tau)):
            joint = next(i for i, v in enumerate(tau) if not math.isfinite(v)) + 1
            raise SimulationDiverged(t, joint, f"{self.name} computed a non-finite torque")
        discrete_state.get_mutable_vector(self._tau).SetFromVector(tau)
        discrete_state.get_mutable_vector(self._s).SetFromVector(s)
        if memory is not None:
            discrete_state.get_mutable_vector(self._memory).SetFromVector(memory)


class ModelBasedController(SampledController):
    """tau = Hhat (qddot_d + w) + Vhat qdot + ghat, the common form of eqs (46), (48), (51),
    (56), evaluated as the nominal model's inverse dynamics at acceleration qddot_d + w.

    Subclasses give the method's virtual acceleration w and sliding surface s per joint."""

    def __init__(self, nominal, period: float, initial_memory=None):
        super().__init__(nominal.num_joints, period, initial_memory)
        self.nominal = nominal

    def control(self, t, q, qdot, q_d, qdot_d, qddot_d, memory):
        w, s = self.virtual_acceleration(
            [a - b for a, b in zip(q_d, q)], [a - b for a, b in zip(qdot_d, qdot)]
        )
        tau = self.nominal.inverse_dynamics(q, qdot, [a + b for a, b in zip(qddot_d, w)])
        return tau, s, memory

    def virtual_acceleration(self, e, edot):
        """(w, s), lists over the joints."""
        raise NotImplementedError


def per_joint(params, names, n):
    """The named parameters as lists of n floats (a scalar is broadcast)."""
    return [params.per_joint(name, n).tolist() for name in names]
