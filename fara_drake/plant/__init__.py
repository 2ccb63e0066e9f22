"""The arm and what acts on it: the URDF in a MultibodyPlant, the nominal model the
model-based methods believe in, disturbance and friction, references, actuators, sensors."""

from .model import ArmSpec, add_arm, make_plant, effort_limits, worst_tde_condition
from .nominal import NominalModel
from .forces import DisturbanceSpec, FrictionSpec
from .references import ReferenceSpec, ReferenceSource
from .actuators import ActuatorSpec
from .sensors import SensorSpec

__all__ = ["ArmSpec", "add_arm", "make_plant", "effort_limits", "worst_tde_condition",
           "NominalModel", "DisturbanceSpec", "FrictionSpec", "ReferenceSpec",
           "ReferenceSource", "ActuatorSpec", "SensorSpec"]
