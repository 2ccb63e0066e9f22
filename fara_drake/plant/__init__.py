"""The arm and what acts on it: the URDF in a MultibodyPlant, the nominal model the
model-based methods believe in, disturbance and friction, references, actuators, sensors."""

from .actuators import ActuatorSpec
from .forces import DisturbanceSpec, FrictionSpec
from .model import ArmSpec, add_arm, effort_limits, make_plant, worst_tde_condition
from .nominal import NominalModel
from .references import ReferenceSource, ReferenceSpec
from .sensors import SensorSpec

__all__ = [
    "ArmSpec",
    "add_arm",
    "make_plant",
    "effort_limits",
    "worst_tde_condition",
    "NominalModel",
    "DisturbanceSpec",
    "FrictionSpec",
    "ReferenceSpec",
    "ReferenceSource",
    "ActuatorSpec",
    "SensorSpec",
]
