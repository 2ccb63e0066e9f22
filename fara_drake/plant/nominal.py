"""The model the model-based methods (A1-A4, CTC) believe in (paper section 4.3).

The paper's uncertainty is Hhat = 0.9 H, Vhat = 0.9 V, ghat = 0.9 g. H, V and g
are linear in the inertial parameters, so a copy of the plant whose every mass,
link inertia and rotor inertia is scaled by the factor has exactly those terms;
it is also a plant context Drake's own controllers accept. H, V and g are those of
the arm as the scenario specifies it (its ArmSpec inertial parameters applied first):
the model-based methods know the arm, off by the factor. A URDF's joint damping is the
arm's and stays in the copy, unscaled; the scenario's friction f(qdot) is unknown to it
(fara_drake/plant/forces.py, the damping rule).
"""

from __future__ import annotations

import numpy as np
from pydrake.multibody.tree import BodyIndex, JointActuatorIndex, MultibodyForces, SpatialInertia

from ..errors import ScenarioError
from .model import ArmSpec, apply_arm_parameters, make_plant


class NominalModel:
    """Hhat(q), Vhat(q, qdot) qdot and ghat(q) of eq (1) from a scaled plant copy.

    Its plant context is scratch space, not state: every call overwrites q and qdot before
    it reads anything, and nothing carries over between calls. One NominalModel therefore
    belongs to one controller instance (`make_controller` builds one per controller), so
    the contexts of that controller (a Simulator's, a Monte Carlo copy's) may share it;
    two threads evaluating the same controller at once may not."""

    def __init__(self, arm: ArmSpec, factor: float):
        if not (np.isfinite(factor) and factor > 0):
            raise ScenarioError(f"model_uncertainty = {factor}: must be a positive number")
        self.factor = factor
        self.plant = make_plant(arm)
        self.context = self.plant.CreateDefaultContext()
        apply_arm_parameters(self.plant, self.context, arm)
        _scale_inertial_parameters(self.plant, self.context, factor)
        self.num_joints = self.plant.num_positions()
        self._forces = MultibodyForces(self.plant)

    def terms(self, q: np.ndarray, qdot: np.ndarray):
        """(Hhat, Vhat qdot, ghat) at one state, in the sign convention of eq (1)."""
        self.plant.SetPositionsAndVelocities(self.context, np.concatenate([q, qdot]))
        H = self.plant.CalcMassMatrix(self.context)
        Vqdot = self.plant.CalcBiasTerm(self.context)
        # Drake returns the generalized gravity *force*; eq (1) has g on the left side.
        g = -self.plant.CalcGravityGeneralizedForces(self.context)
        return H, Vqdot, g

    def inverse_dynamics(self, q, qdot, qddot) -> np.ndarray:
        """Hhat(q) qddot + Vhat(q, qdot) qdot + ghat(q) in one recursive Newton-Euler pass
        (cheaper than forming Hhat); its force elements are gravity and the URDF's joint
        damping, if any (the damping rule of fara_drake/plant/forces.py)."""
        self.plant.SetPositionsAndVelocities(self.context, list(q) + list(qdot))
        self.plant.CalcForceElementsContribution(self.context, self._forces)
        return self.plant.CalcInverseDynamics(self.context, qddot, self._forces).tolist()


def _scale_inertial_parameters(plant, context, factor: float) -> None:
    for i in range(1, plant.num_bodies()):  # body 0 is the world
        body = plant.get_body(BodyIndex(i))
        M = body.CalcSpatialInertiaInBodyFrame(context)
        body.SetSpatialInertiaInBodyFrame(
            context, SpatialInertia(M.get_mass() * factor, M.get_com(), M.get_unit_inertia())
        )
    for i in range(plant.num_actuators()):
        actuator = plant.get_joint_actuator(JointActuatorIndex(i))
        actuator.SetRotorInertia(context, actuator.rotor_inertia(context) * factor)
