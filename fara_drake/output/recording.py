"""Replaying a finished run in Drake's Meshcat and saving it as one self-contained HTML file.

The run is not simulated again: a small visualization-only diagram (plant + SceneGraph +
MeshcatVisualizer, no dynamics) is posed frame by frame from the recorded q (the arm) and
q_d (a translucent orange "ghost" arm, with the desired tip path drawn as a line), and
Meshcat's recording turns those poses into an animation. The tip is the arm's own
(`ArmSpec.tip_link` and `tip_offset`), for any number of joints. `Meshcat.StaticHtml()` embeds
that animation, the scene and meshcat.js in one file, so it plays offline in a browser.
"""

from __future__ import annotations

import gc
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from pydrake.geometry import (
    IllustrationProperties,
    Meshcat,
    MeshcatVisualizer,
    MeshcatVisualizerParams,
    Rgba,
    Role,
)
from pydrake.multibody.parsing import Parser
from pydrake.multibody.plant import AddMultibodyPlantSceneGraph
from pydrake.systems.framework import DiagramBuilder

from ..errors import InputError
from ..plant.loading import weld_base
from ..plant.model import parse_arm, tip_body
from .capsules import add_link_capsules
from .results import atomic_write_text

GHOST_COLOR = Rgba(1.0, 0.55, 0.1, 0.35)  # the reference q_d: translucent orange
PATH_COLOR = Rgba(0.9, 0.4, 0.0, 1.0)  # the desired tip path
# From the target towards the camera: in front of the arm's x-z working plane, a little
# to the side and above, so the planar shoulder/elbow motion is seen nearly face-on.
VIEW_DIRECTION = (0.3, -1.0, 0.3)
CAMERA_FOV_DEG = 75.0  # meshcat's default perspective camera (vertical field of view)
FRAMING_MARGIN = 1.0  # camera distance over the distance at which the arm just fits
PREFIX = "recording"  # the Meshcat folder (under /drake) the recording draws in
# Each ghost link is drawn this much larger about its frame origin, so where it lies on
# the arm (tracking well) it is a thin shell over it instead of flickering in the depth
# test (z-fighting); at the three-joint arm's 0.38 m forearm the tip moves by 4 mm.
GHOST_INFLATION = 1.01


@dataclass(frozen=True)
class CameraView:
    """Where the camera is and what it looks at, in Drake's z-up world frame (m)."""

    camera: tuple[float, float, float]
    target: tuple[float, float, float]


@dataclass
class _Scene:
    """The visualization diagram and what posing it needs."""

    diagram: object
    context: object
    plant: object
    spec: object  # the ArmSpec both copies were parsed from (its tip)
    arm: object  # ModelInstanceIndex of the copy driven by q
    ghost: object  # ModelInstanceIndex of the copy driven by q_d


def write_recording(
    trajectory, path: str | Path, *, fps: float = 30.0, meshcat: Meshcat | None = None
) -> Path:
    """Writes the run as an HTML animation to `path` (atomically) and returns the path.

    `meshcat` may be reused across calls, since starting one costs time; its /drake scene
    and recording are replaced, and the last recording stays in it for live viewers.
    `fps` subsamples the 1 kHz record, which keeps a 15 s run near 3 MB (2.3 MB of it
    is meshcat.js). The desired path drawn is that of the arm's tip (`desired_tip_path`)."""
    html = recording_html(trajectory, fps=fps, meshcat=meshcat)
    return atomic_write_text(path, html)


def recording_html(trajectory, *, fps: float = 30.0, meshcat: Meshcat | None = None) -> str:
    """The self-contained HTML text of the recording (see write_recording)."""
    _check_fps(fps)
    meshcat = meshcat if meshcat is not None else Meshcat()
    try:
        meshcat.Delete()
        meshcat.DeleteRecording()
        scene = _build_scene(trajectory.scenario.arm, meshcat)
        t, q, q_d = _frames(trajectory, fps)
        tips = _tip_path(scene, q_d)
        set_stage(meshcat, _view(scene, q, q_d))
        meshcat.SetLine(f"/drake/{PREFIX}/desired_tip_path", tips.T, 3.0, PATH_COLOR)
        _record(meshcat, scene, t, q, q_d, fps)
        return meshcat.StaticHtml()
    finally:
        release_meshcat_references()


def release_meshcat_references() -> None:
    """Collects the diagrams that hold a Meshcat now, on this thread. Drake aborts when a
    Meshcat dies on another thread than its own, which a later garbage-collection pass
    (in a worker pool's manager thread, say) would otherwise do."""
    gc.collect()


def camera_view(trajectory, *, fps: float = 30.0) -> CameraView:
    """The camera a recording of `trajectory` opens with (to stage a comparable scene)."""
    _check_fps(fps)
    scene = _build_scene(trajectory.scenario.arm, None)
    _, q, q_d = _frames(trajectory, fps)
    return _view(scene, q, q_d)


def desired_tip_path(trajectory, *, fps: float = 30.0) -> np.ndarray:
    """World positions (m), one row per frame, of the arm's tip posed at q_d: the line a
    recording of `trajectory` draws."""
    _check_fps(fps)
    scene = _build_scene(trajectory.scenario.arm, None)
    _, _, q_d = _frames(trajectory, fps)
    return _tip_path(scene, q_d)


def _check_fps(fps) -> None:
    if not fps > 0:
        raise InputError(f"fps = {fps!r}: must be positive")


def set_stage(meshcat: Meshcat, view: CameraView) -> None:
    """Light background, no grid or axes triad (clutter at this scale), camera on `view`."""
    meshcat.SetProperty("/Background/<object>", "top_color", [1.0, 1.0, 1.0])
    meshcat.SetProperty("/Background/<object>", "bottom_color", [0.86, 0.89, 0.93])
    meshcat.SetProperty("/Axes", "visible", False)
    meshcat.SetProperty("/Grid", "visible", False)
    meshcat.SetCameraPose(np.asarray(view.camera, float), np.asarray(view.target, float))


def frame_points(points: np.ndarray, pad: float = 0.06) -> CameraView:
    """A camera along VIEW_DIRECTION, aimed at the middle of the points' picture and just
    far enough that every point, padded by `pad` (m, about the links' half-thickness),
    fits the field of view: vertically, and horizontally for a square window (a wider
    one only adds room). So the arm fills the picture in all its poses."""
    back = np.asarray(VIEW_DIRECTION, float) / np.linalg.norm(VIEW_DIRECTION)
    right = np.cross(-back, [0.0, 0.0, 1.0])
    right /= np.linalg.norm(right)
    up = np.cross(right, -back)
    p = np.asarray(points, float)
    across = p @ np.column_stack([right, up])  # picture coordinates (m)
    middle = (across.min(axis=0) + across.max(axis=0)) / 2
    depth = p @ back
    target = middle @ np.vstack([right, up]) + (depth.min() + depth.max()) / 2 * back
    half = np.abs(across - middle) + pad
    tan_half = np.tan(np.radians(CAMERA_FOV_DEG) / 2)
    distance = np.max(half / tan_half + (depth - target @ back + pad)[:, None])
    return CameraView(tuple(target + FRAMING_MARGIN * distance * back), tuple(target))


def _view(scene: _Scene, q, q_d) -> CameraView:
    """Frames every link origin and tip position of both arms over the whole run."""
    points = [_tip_path(scene, qs) for qs in (q, q_d)]
    points += [_origins(scene, qs) for qs in (q, q_d)]
    return frame_points(np.vstack(points))


def _build_scene(arm, meshcat: Meshcat | None) -> _Scene:
    """Two copies of the URDF, "arm" and "reference" (the ghost), welded at the origin."""
    builder = DiagramBuilder()
    plant, scene_graph = AddMultibodyPlantSceneGraph(builder, 0.0)
    instances = [_add_copy(plant, arm, name) for name in ("arm", "reference")]
    plant.Finalize()
    for body in plant.GetBodyIndices(instances[1]):
        _tint(plant, scene_graph, body, GHOST_COLOR)
    if meshcat is not None:
        MeshcatVisualizer.AddToBuilder(
            builder, scene_graph, meshcat, MeshcatVisualizerParams(prefix=PREFIX)
        )
    diagram = builder.Build()
    return _Scene(diagram, diagram.CreateDefaultContext(), plant, arm, *instances)


def _add_copy(plant, arm, name: str):
    """Parses the arm as model scope `name` (so two copies coexist) and welds its base; a
    link without visual geometry is drawn as a capsule (output/capsules.py)."""
    parser = Parser(plant, name)
    (instance,) = parse_arm(parser, arm)
    add_link_capsules(plant, instance)
    weld_base(plant, arm, [instance])
    return instance


def _tint(plant, scene_graph, body, color: Rgba) -> None:
    """Recolors every visual of `body`: the URDF's materials would beat a default_color.

    Remove-then-assign, because RoleAssign.kReplace logs a warning meant for a live
    visualizer."""
    inspector, source = scene_graph.model_inspector(), plant.get_source_id()
    for geometry in plant.GetVisualGeometriesForBody(plant.get_body(body)):
        props = IllustrationProperties(inspector.GetIllustrationProperties(geometry))
        props.UpdateProperty("phong", "diffuse", color)
        scene_graph.RemoveRole(source, geometry, Role.kIllustration)
        scene_graph.AssignRole(source, geometry, props)


def _frames(trajectory, fps: float):
    """Frame times from 0 and q, q_d there, linearly interpolated from the record."""
    t = np.asarray(trajectory.t, float)
    frame_t = np.arange(0.0, t[-1] - t[0] + 1e-9, 1.0 / fps)

    def sample(x):
        x = np.asarray(x, float)
        return np.column_stack([np.interp(frame_t + t[0], t, x[:, j]) for j in range(x.shape[1])])

    return frame_t, sample(trajectory.q), sample(trajectory.q_d)


def _plant_context(scene: _Scene):
    return scene.plant.GetMyMutableContextFromRoot(scene.context)


def _tip_path(scene: _Scene, qs: np.ndarray) -> np.ndarray:
    """Forward kinematics of the arm's tip (ArmSpec.tip_link, tip_offset), (len(qs), 3).

    Kinematics only: it poses the ghost copy, whichever arm the poses belong to."""
    plant, ctx = scene.plant, _plant_context(scene)
    frame = tip_body(plant, scene.spec, scene.ghost).body_frame()
    tip = np.asarray(scene.spec.drawn_tip, float).reshape(3, 1)
    rows = []
    for q in qs:
        plant.SetPositions(ctx, scene.ghost, q)
        rows.append(plant.CalcPointsPositions(ctx, frame, tip, plant.world_frame())[:, 0])
    return np.array(rows)


def _origins(scene: _Scene, qs: np.ndarray) -> np.ndarray:
    """World positions of every link origin at each pose, stacked (posing the ghost)."""
    plant, ctx = scene.plant, _plant_context(scene)
    bodies = [plant.get_body(b) for b in plant.GetBodyIndices(scene.ghost)]
    rows = []
    for q in qs:
        plant.SetPositions(ctx, scene.ghost, q)
        rows += [plant.EvalBodyPoseInWorld(ctx, body).translation() for body in bodies]
    return np.array(rows)


def _record(meshcat: Meshcat, scene: _Scene, t, q, q_d, fps: float) -> None:
    """Poses both arms at each frame and publishes them into Meshcat's recording.

    Frame k is published at time (k + 1/2)/fps: Meshcat maps a time to a frame with
    floor(time * fps), so k/fps itself lands on frame k - 1 for some k (rounding)."""
    _publish(scene, q[0], q_d[0], 0.0)  # the still scene, shown before the animation runs
    _inflate_ghost(meshcat, scene)
    meshcat.StartRecording(frames_per_second=fps, set_visualizations_while_recording=False)
    for k in range(len(t)):
        _publish(scene, q[k], q_d[k], (k + 0.5) / fps)
    meshcat.StopRecording()
    meshcat.PublishRecording()


def _inflate_ghost(meshcat: Meshcat, scene: _Scene) -> None:
    """Scales the ghost's link frames in Meshcat (not the recorded poses: the animation
    sets position and rotation only). A link Meshcat does not have keeps its size."""
    plant = scene.plant
    model = plant.GetModelInstanceName(scene.ghost).replace("::", "/")
    for body in plant.GetBodyIndices(scene.ghost):
        path = f"/drake/{PREFIX}/{model}/{plant.get_body(body).name()}"
        if meshcat.HasPath(path):
            meshcat.SetProperty(path, "scale", [GHOST_INFLATION] * 3)


def _publish(scene: _Scene, q, q_d, time: float) -> None:
    plant, ctx = scene.plant, _plant_context(scene)
    plant.SetPositions(ctx, scene.arm, q)
    plant.SetPositions(ctx, scene.ghost, q_d)
    scene.context.SetTime(time)
    scene.diagram.ForcedPublish(scene.context)
