"""A first look at an arm (`fara-drake arm MODEL`): its joints and limits, rotors, the range
of H(q) and of gravity over the joint-limit box, whether it is fully actuated.

Computed here, printed by the command line. The box is each moving joint's position
limits, clipped to [-pi, pi] where a joint has none (or a wider range: a continuous joint
turns through every angle there); `BOX_SAMPLES` seeded uniform samples of it, its centre
and its corners up to 4 joints.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

BOX_SAMPLES = 2000


@dataclass(frozen=True)
class JointInfo:
    """One joint as the model gives it (limits in rad, rad/s, N m; inf where none)."""

    name: str
    kind: str
    lower: float
    upper: float
    velocity: float
    effort: float
    rotor_inertia: float
    gear_ratio: float
    damping: float
    actuated: bool


@dataclass(frozen=True)
class ArmReport:
    """What `inspect_arm` finds. Per-joint arrays are over the moving joints, in order."""

    source: str
    joints: tuple[JointInfo, ...]  # the moving joints
    fixed: tuple[str, ...]  # the welds, by name
    eigenvalues: tuple[float, float]  # min and max eigenvalue of H(q) over the box
    gravity_peak: tuple[float, ...]  # max |g_i(q)| over the box (N m)
    gravity_at: tuple[tuple[float, ...], ...]

    @property
    def fully_actuated(self) -> bool:
        return all(j.actuated for j in self.joints)

    @property
    def unactuated(self) -> list[str]:
        return [j.name for j in self.joints if not j.actuated]


def build_plant(arm):
    """The arm's plant (finalized), refusing joints it cannot drive and a model with no
    moving joint, but not requiring full actuation (the report says whether it is)."""
    from pydrake.multibody.plant import MultibodyPlant

    from .loading import check_joints
    from .model import add_arm, check_moving_joints

    plant = MultibodyPlant(0.0)
    add_arm(plant, arm)
    plant.Finalize()
    check_joints(plant, arm)
    check_moving_joints(plant, arm)
    return plant


def joint_infos(plant) -> tuple[JointInfo, ...]:
    """The moving joints with their limits, rotor and gear (actuator defaults)."""
    from pydrake.multibody.tree import JointActuatorIndex

    actuators = {}
    for k in range(plant.num_actuators()):
        a = plant.get_joint_actuator(JointActuatorIndex(k))
        actuators[a.joint().index()] = a
    out = []
    for index in plant.GetJointIndices():
        joint = plant.get_joint(index)
        if joint.num_velocities() != 1:
            continue
        a = actuators.get(index)
        out.append(
            JointInfo(
                joint.name(),
                joint.type_name(),
                float(joint.position_lower_limits()[0]),
                float(joint.position_upper_limits()[0]),
                float(joint.velocity_upper_limits()[0]),
                a.effort_limit() if a else 0.0,
                a.default_rotor_inertia() if a else 0.0,
                a.default_gear_ratio() if a else 0.0,
                float(joint.default_damping()),
                a is not None,
            )
        )
    return tuple(out)


def box(joints) -> tuple[np.ndarray, np.ndarray]:
    """(low, high) of the joint-limit box (module docstring)."""
    low = np.array(
        [
            j.lower if math.isfinite(j.lower) and j.upper - j.lower <= 2 * math.pi else -math.pi
            for j in joints
        ]
    )
    high = np.array(
        [
            j.upper if math.isfinite(j.upper) and j.upper - j.lower <= 2 * math.pi else math.pi
            for j in joints
        ]
    )
    return low, high


def box_samples(joints) -> np.ndarray:
    low, high = box(joints)
    n = len(low)
    samples = [0.5 * (low + high)]
    if n <= 4:
        corners = np.array(np.meshgrid(*[[0.0, 1.0]] * n, indexing="ij")).reshape(n, -1).T
        samples += list(low + (high - low) * corners)
    rng = np.random.default_rng(0)
    samples += list(low + (high - low) * rng.random((BOX_SAMPLES, n)))
    return np.array(samples)


def inspect_arm(arm) -> ArmReport:
    """The report of the arm `arm` (an ArmSpec) over its joint-limit box."""
    plant = build_plant(arm)
    joints = joint_infos(plant)
    context = plant.CreateDefaultContext()
    from .model import apply_arm_parameters

    if plant.num_actuators() == plant.num_velocities():
        apply_arm_parameters(plant, context, arm)
    low_eig, high_eig = math.inf, 0.0
    peak = np.zeros(len(joints))
    where = [None] * len(joints)
    for q in box_samples(joints):
        plant.SetPositions(context, q)
        eig = np.linalg.eigvalsh(plant.CalcMassMatrix(context))
        low_eig, high_eig = min(low_eig, eig[0]), max(high_eig, eig[-1])
        g = np.abs(plant.CalcGravityGeneralizedForces(context))
        for i in np.flatnonzero(g > peak):
            peak[i], where[i] = g[i], tuple(float(x) for x in q)
    fixed = tuple(
        plant.get_joint(j).name()
        for j in plant.GetJointIndices()
        if plant.get_joint(j).num_velocities() == 0
    )
    return ArmReport(
        arm.urdf,
        joints,
        fixed,
        (float(low_eig), float(high_eig)),
        tuple(float(x) for x in peak),
        tuple(where),
    )
