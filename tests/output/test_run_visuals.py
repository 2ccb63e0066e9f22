"""`run` shows its run (issue 19, item 6): `--record` writes recording.html, `--meshcat`
serves a live Meshcat, every run draws tracking.png, and an arm without meshes is drawn
from its kinematic tree as capsules, so it is visible in a browser."""

from __future__ import annotations

import base64
import json
import os
import re
import signal
import subprocess
import sys
import urllib.request
from pathlib import Path

import numpy as np
import pytest
from matplotlib.image import imread
from pydrake.common import FindResourceOrThrow
from pydrake.geometry import Meshcat, SceneGraph
from pydrake.multibody.parsing import Parser
from pydrake.multibody.plant import MultibodyPlant

from fara_drake.config.scenario import load_scenario
from fara_drake.output.capsules import add_link_capsules, capsule_radius, link_segments
from fara_drake.output.recording import camera_view, release_meshcat_references, set_stage
from fara_drake.sim.diagram import build_diagram
from fara_drake.sim.simulation import simulate

sys.path.insert(0, str(Path(__file__).resolve().parent))
from test_recording import CHANGED, find_chromium, screenshot  # noqa: E402

# The bare arm and its recorded run are made once per worker: keep their users on one.
pytestmark = pytest.mark.xdist_group("run_visuals")

JOINTS = (
    ("j1", "base_link", "l1", "0 0 0.2", "0 0 1"),
    ("j2", "l1", "l2", "0 0 0.25", "0 1 0"),
    ("j3", "l2", "l3", "0 0 0.3", "0 1 0"),
)
LINKS = (
    ("base_link", 5.0, "0 0 0"),
    ("l1", 4.0, "0 0 0.1"),
    ("l2", 3.0, "0 0 0.15"),
    ("l3", 2.0, "0.15 0 0"),
)
# Segments by hand, in each link's frame: joint origin to the next joint's origin, the last
# link to its centre of mass.
SEGMENTS = {
    "base_link": [(0, 0, 0), (0, 0, 0.2)],
    "l1": [(0, 0, 0), (0, 0, 0.25)],
    "l2": [(0, 0, 0), (0, 0, 0.3)],
    "l3": [(0, 0, 0), (0.15, 0, 0)],
}
HEIGHTS = [0.15, 0.2, 0.25, 0.3]
RADIUS = 0.04 * sum(HEIGHTS)  # capsules.RADIUS_PER_LENGTH x the summed lengths, 0.036 m
# Measured at 800x600 on this bare arm (Chromium, SwiftShader): its capsules change 2.2 %
# of the pixels against an empty scene under the same camera (the ghost lies on the arm);
# half of that still fails a blank scene or an arm that is not drawn.
MIN_CHANGED_FRACTION = 0.011


def bare_urdf() -> str:
    """Three revolute joints with transmissions, links with inertia and no <visual>."""
    links = "".join(
        f'<link name="{n}"><inertial><origin xyz="{c}"/><mass value="{m}"/><inertia '
        f'ixx="0.03" ixy="0" ixz="0" iyy="0.03" iyz="0" izz="0.02"/></inertial></link>\n'
        for n, m, c in LINKS
    )
    joints = "".join(
        f'<joint name="{j}" type="revolute"><parent link="{p}"/><child link="{c}"/>'
        f'<origin xyz="{o}"/><axis xyz="{a}"/><limit lower="-2.5" upper="2.5" effort="500" '
        f'velocity="10"/></joint>\n<transmission name="t{j}"><type>transmission_interface/'
        f'SimpleTransmission</type><joint name="{j}"><hardwareInterface>EffortJointInterface'
        f'</hardwareInterface></joint><actuator name="m{j}"/></transmission>\n'
        for j, p, c, o, a in JOINTS
    )
    return f'<?xml version="1.0"?>\n<robot name="bare">\n{links}{joints}</robot>\n'


@pytest.fixture(scope="module")
def bare_case(tmp_path_factory) -> Path:
    folder = tmp_path_factory.mktemp("bare")
    (folder / "bare.urdf").write_text(bare_urdf())
    case = folder / "bare.toml"
    case.write_text(
        'base = "sinusoidal"\nname = "bare"\nduration = 2.0\n\n[arm]\nurdf = "bare.urdf"\n'
    )
    return case


SCENE_GRAPHS = []  # a plant's SceneGraph must outlive it


def plant_of(path: Path):
    plant = MultibodyPlant(0.0)
    SCENE_GRAPHS.append(SceneGraph())
    plant.RegisterAsSourceForSceneGraph(SCENE_GRAPHS[-1])
    (instance,) = Parser(plant).AddModels(str(path))
    return plant, instance


def segments_by_name(plant, instance) -> dict:
    return {
        plant.get_body(b).name(): [(tuple(a), tuple(e)) for a, e in pairs]
        for b, pairs in link_segments(plant, instance).items()
    }


def test_capsules_run_between_the_joint_frames(tmp_path):
    path = tmp_path / "bare.urdf"
    path.write_text(bare_urdf())
    plant, instance = plant_of(path)
    found = segments_by_name(plant, instance)
    assert set(found) == set(SEGMENTS)
    for name, (a, b) in SEGMENTS.items():
        np.testing.assert_allclose(np.ravel(found[name]), np.r_[a, b], atol=1e-15, err_msg=name)
    assert capsule_radius(link_segments(plant, instance)) == pytest.approx(RADIUS)
    assert add_link_capsules(plant, instance) == 4
    for name in SEGMENTS:  # a sphere, a cylinder, a sphere per link
        assert len(plant.GetVisualGeometriesForBody(plant.GetBodyByName(name))) == 3


def stripped(resource: str, tmp_path: Path) -> Path:
    """A Drake example's URDF with every <visual> removed (an arm without meshes)."""
    text = Path(FindResourceOrThrow(resource)).read_text()
    path = tmp_path / Path(resource).name
    path.write_text(re.sub(r"<visual>.*?</visual>", "", text, flags=re.S))
    return path


def test_drakes_acrobot_without_visuals_is_drawn_from_its_tree(tmp_path):
    """Acrobot.urdf: shoulder at (0, 0.15, 0) in base_link, elbow at (0, 0.1, -1) in
    upper_link, lower_link's centre of mass at (0, 0, -1)."""
    published, instance = plant_of(
        Path(FindResourceOrThrow("drake/examples/acrobot/Acrobot.urdf"))
    )
    assert add_link_capsules(published, instance) == 0  # its own visuals are kept
    plant, instance = plant_of(stripped("drake/examples/acrobot/Acrobot.urdf", tmp_path))
    found = segments_by_name(plant, instance)
    np.testing.assert_allclose(np.ravel(found["base_link"]), [0, 0, 0, 0, 0.15, 0])
    np.testing.assert_allclose(np.ravel(found["upper_link"]), [0, 0, 0, 0, 0.1, -1])
    np.testing.assert_allclose(np.ravel(found["lower_link"]), [0, 0, 0, 0, 0, -1])
    assert add_link_capsules(plant, instance) == 3


def test_drakes_pendulum_without_visuals_reaches_its_mass(tmp_path):
    """Pendulum.urdf: `arm`'s joint frames coincide (arm_com is welded at its origin), so
    it reaches to its centre of mass (0, 0, -0.5), as arm_com does."""
    plant, instance = plant_of(stripped("drake/examples/pendulum/Pendulum.urdf", tmp_path))
    found = segments_by_name(plant, instance)
    assert found["arm"][-1] == ((0.0, 0.0, 0.0), (0.0, 0.0, -0.5))
    assert found["arm_com"] == [((0.0, 0.0, 0.0), (0.0, 0.0, -0.5))]
    assert add_link_capsules(plant, instance) == 3  # base, arm, arm_com


def test_the_live_view_draws_the_capsules_too(bare_case):
    meshcat = Meshcat()
    try:
        parts = build_diagram(load_scenario(bare_case), "A1", meshcat=meshcat)
        plant = parts.plant
        assert all(
            len(plant.GetVisualGeometriesForBody(plant.GetBodyByName(n))) == 3 for n in SEGMENTS
        )
        del parts, plant
    finally:
        del meshcat
        release_meshcat_references()


def cli(*args, **kwargs):
    return subprocess.run(
        [sys.executable, "-m", "fara_drake.cli", *args],
        capture_output=True,
        text=True,
        timeout=300,
        **kwargs,
    )


def scene_shapes(html: str) -> list[tuple[str, str, dict]]:
    """(path, three.js geometry type, its size fields) of every set_object command the
    recording embeds (base64 msgpack, as Meshcat's StaticHtml writes them)."""
    msgpack = pytest.importorskip("msgpack")
    shapes = []
    for blob in re.findall(r"data:application/octet-binary;base64,([A-Za-z0-9+/=]+)", html):
        command = msgpack.unpackb(base64.b64decode(blob), raw=False)
        if command.get("type") != "set_object" or not isinstance(command.get("object"), dict):
            continue
        for g in command["object"].get("geometries", []):
            shapes.append((command["path"], g.get("type"), g))
    return shapes


@pytest.fixture(scope="module")
def recorded(bare_case, tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("run") / "bare-A1"
    done = cli(
        "run", "--case", str(bare_case), "--controller", "A1", "--record", "--out", str(out)
    )
    assert done.returncode == 0, done.stderr
    assert "Meshcat listening" not in done.stderr  # no live server was asked for
    return out


def test_run_record_writes_the_recording_and_the_figure(recorded):
    assert sorted(p.name for p in recorded.iterdir()) == [
        "metrics.json",
        "recording.html",
        "timeseries.csv",
        "tracking.png",
    ]
    image = imread(recorded / "tracking.png")
    assert image.shape[0] > image.shape[1] * 0.5  # three rows of two panels
    shapes = scene_shapes((recorded / "recording.html").read_text())
    arm = [(p, g) for p, kind, g in shapes if kind == "CylinderGeometry" and "/arm/" in p]
    assert sorted(round(g["height"], 12) for _, g in arm) == HEIGHTS
    assert all(g["radiusTop"] == pytest.approx(RADIUS) for _, g in arm)
    ghost = [p for p, kind, _ in shapes if kind == "CylinderGeometry" and "/reference/" in p]
    assert len(ghost) == 4


def test_the_bare_arm_shows_in_a_browser(recorded, bare_case, tmp_path):
    chromium = find_chromium()
    meshcat = Meshcat()  # an empty scene under the recording's own camera
    set_stage(meshcat, camera_view(simulate(load_scenario(bare_case), "A1")))
    empty = tmp_path / "empty.html"
    empty.write_text(meshcat.StaticHtml())
    del meshcat
    release_meshcat_references()
    arm = screenshot(chromium, recorded / "recording.html", tmp_path / "arm.png")
    blank = screenshot(chromium, empty, tmp_path / "empty.png")
    changed = np.abs(arm - blank).max(axis=2) > CHANGED
    assert changed.mean() > MIN_CHANGED_FRACTION, (
        f"only {changed.mean():.2%} of the pixels show the arm (screenshots in {tmp_path})"
    )


def test_no_figure_skips_the_png(bare_case, tmp_path):
    out = tmp_path / "run"
    done = cli(
        "run", "--case", str(bare_case), "--controller", "A1", "--no-figure", "--out", str(out)
    )
    assert done.returncode == 0, done.stderr
    assert sorted(p.name for p in out.iterdir()) == ["metrics.json", "timeseries.csv"]


def test_meshcat_serves_until_ctrl_c(bare_case, tmp_path):
    """The URL is printed before the run; after it the page is served (with the run's
    recording) until SIGINT, which ends the process with 0, the run written."""
    out = tmp_path / "run"
    proc = subprocess.Popen(
        [
            sys.executable,
            "-m",
            "fara_drake.cli",
            "run",
            "--case",
            str(bare_case),
            "--controller",
            "A1",
            "--meshcat",
            "--no-figure",
            "--out",
            str(out),
        ],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        start_new_session=True,
    )
    try:
        lines = []
        for line in proc.stdout:
            lines.append(line)
            if "press Ctrl-C" in line:
                break
        url = next(re.search(r"Meshcat: (\S+)", x)[1] for x in lines if "Meshcat: " in x)
        assert lines[0].startswith("Meshcat: ")  # before "simulating ..."
        assert (out / "metrics.json").is_file()
        with urllib.request.urlopen(url, timeout=20) as page:
            assert page.status == 200 and b"meshcat" in page.read().lower()
        assert proc.poll() is None  # still serving
        proc.send_signal(signal.SIGINT)
        assert proc.wait(timeout=60) == 0, proc.stderr.read()
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
            proc.wait()
    record = json.loads((out / "metrics.json").read_text())
    assert len(record["rmse"]) == 3
