"""The arm and what acts on it: the URDF in a MultibodyPlant, the nominal model the
model-based methods believe in, disturbance and friction, references, actuators, sensors."""
