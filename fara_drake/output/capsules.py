"""An arm drawn from its kinematic tree, so that an arm without meshes is visible.

A link that has no visual geometry of its own (a URDF without `<visual>`, or one whose
meshes could not be found) gets a capsule, a cylinder with a sphere at each end, from its
inboard joint's frame to each outboard joint's frame, all in the link's own frame. A last
link, with no joint after it, or one whose joint frames all coincide, also reaches to its
centre of mass, the only other point of it that the dynamics know (a link whose centre of
mass is there too is a sphere). The radius follows the size of the arm (`capsule_radius`).
Only illustration geometry is added: no collision
geometry and no inertia, so the dynamics are those of the URDF.
"""

from __future__ import annotations

import numpy as np
from pydrake.geometry import Cylinder, Sphere
from pydrake.math import RigidTransform, RotationMatrix

LINK_COLOR = np.array([0.55, 0.62, 0.72, 1.0])  # a light steel blue
JOINT_COLOR = np.array([0.20, 0.24, 0.30, 1.0])  # the joints, darker
RADIUS_PER_LENGTH = 0.04  # capsule radius over the sum of the arm's link lengths ...
MIN_RADIUS, MAX_RADIUS = 0.01, 0.05  # ... within these (m)
JOINT_SCALE = 1.3  # a joint's sphere over the link radius
SHORTEST = 1e-6  # m: a segment shorter than this is a point


def link_segments(plant, instance) -> dict:
    """{body index: [(start, end), ...]} (points in the body's frame, m) of every body of
    `instance` that has no visual geometry; call before Finalize."""
    inboard, outboard = {}, {}
    for index in plant.GetJointIndices(instance):
        joint = plant.get_joint(index)
        child, parent = joint.child_body().index(), joint.parent_body().index()
        inboard[child] = joint.frame_on_child().GetFixedPoseInBodyFrame().translation()
        outboard.setdefault(parent, []).append(
            joint.frame_on_parent().GetFixedPoseInBodyFrame().translation()
        )
    out = {}
    for index in plant.GetBodyIndices(instance):
        body = plant.get_body(index)
        if index == plant.world_body().index() or plant.GetVisualGeometriesForBody(body):
            continue
        start = np.asarray(inboard.get(index, np.zeros(3)), float)
        ends = [np.asarray(end, float) for end in outboard.get(index, [])]
        if all(np.linalg.norm(end - start) < SHORTEST for end in ends):
            ends.append(np.asarray(body.default_com(), float))  # a last link, or a point
        out[index] = [(start, end) for end in ends]
    return out


def capsule_radius(segments: dict) -> float:
    """RADIUS_PER_LENGTH times the summed segment lengths, within MIN_RADIUS..MAX_RADIUS."""
    total = sum(np.linalg.norm(b - a) for pairs in segments.values() for a, b in pairs)
    return float(np.clip(RADIUS_PER_LENGTH * total, MIN_RADIUS, MAX_RADIUS))


def add_link_capsules(plant, instance, radius: float | None = None) -> int:
    """Registers a capsule for every link of `instance` without visual geometry (before
    Finalize; the plant must be a SceneGraph source). Returns how many links got one."""
    segments = link_segments(plant, instance)
    r = radius if radius is not None else capsule_radius(segments)
    for index, pairs in segments.items():
        body = plant.get_body(index)
        for k, (a, b) in enumerate(pairs):
            _register_capsule(plant, body, a, b, r, f"capsule{k}")
    return len(segments)


def _register_capsule(plant, body, a: np.ndarray, b: np.ndarray, r: float, name: str) -> None:
    """A cylinder from a to b (body frame) with a sphere at each end."""
    plant.RegisterVisualGeometry(
        body, RigidTransform(a), Sphere(JOINT_SCALE * r), f"{name}_start", JOINT_COLOR
    )
    length = float(np.linalg.norm(b - a))
    if length < SHORTEST:
        return
    axis = RotationMatrix.MakeFromOneVector((b - a) / length, 2)  # a cylinder's axis is z
    plant.RegisterVisualGeometry(
        body, RigidTransform(axis, (a + b) / 2), Cylinder(r, length), f"{name}_link", LINK_COLOR
    )
    plant.RegisterVisualGeometry(body, RigidTransform(b), Sphere(r), f"{name}_end", LINK_COLOR)
