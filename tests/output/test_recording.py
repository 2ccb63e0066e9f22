"""The HTML recording: small, self-contained, the arm really shows in a browser, and the
desired tip path is the arm's own tip on any arm.

The browser check renders the file in headless Chromium (software WebGL, network off)
and compares the screenshot with one of an empty Meshcat scene under the same camera."""

from __future__ import annotations

import os
import re
import shutil
import signal
import subprocess
from pathlib import Path

import numpy as np
import pytest
from matplotlib.image import imread
from pydrake.geometry import Meshcat
from pydrake.multibody.parsing import Parser
from pydrake.multibody.plant import MultibodyPlant

from fara_drake.config.scenario import PAPER_CASES, load_scenario
from fara_drake.output.recording import (
    PREFIX,
    camera_view,
    desired_tip_path,
    release_meshcat_references,
    set_stage,
    write_recording,
)
from fara_drake.sim.simulation import simulate

# The short run and the recording are made once per worker: keep their users on one.
pytestmark = pytest.mark.xdist_group("recording")

ROOT = Path(__file__).resolve().parents[2]
SIX_JOINT_CASE = ROOT / "scenarios" / "fara_at2_6dof.toml"
SIX_JOINT_URDF = ROOT / "models" / "fara_at2_6dof.urdf"

MAX_BYTES = 10_000_000
ATTEMPTS, ATTEMPT_SECONDS = 3, 20  # a render takes 3-6 s (up to 11 s on a busy machine)
# Measured at 800x600 (Chromium 156, SwiftShader): at the end of this 1 s run the arm
# (the ghost on it) changes 6.1 % of the pixels, 8.3 % at the start with the ghost apart;
# the slender arm, framed for its whole motion, leaves much background. Half of that
# still fails a blank scene or Meshcat's default far view (where the arm is 0.6 %).
MIN_CHANGED_FRACTION = 0.03
CHANGED = 0.1  # a pixel differs clearly when a channel moves by more than this (of 1)
# Where a file would fetch something: tag attributes, CSS, and JS loading calls.
FETCHING_URL = re.compile(
    r"""(?:\bsrc\s*=|<link[^>]*\bhref\s*=|url\(|@import|fetch\(|import\(|importScripts\("""
    r"""|new\s+Worker\(|\.load\()\s*["']?https?://""",
    re.IGNORECASE,
)
ANY_URL = re.compile(r"https?://[^\s\"'<>()\\]+")


def find_chromium() -> str:
    """The Chromium binary; skipped without one, but a failure in CI (never skip there)."""
    for name in ("chromium", "chromium-browser", "google-chrome"):
        if path := shutil.which(name):
            return path
    message = "headless Chromium is needed to render the recording (apt-get install chromium)"
    if os.environ.get("CI"):
        pytest.fail(f"{message}; CI is set, so this cannot be skipped")
    pytest.skip(message)


def screenshot(chromium: str, html: Path, png: Path) -> np.ndarray:
    """Renders `html` offline and returns the RGB screenshot, floats in [0, 1].

    Headless Chromium (156) with --virtual-time-budget now and then never finishes on
    this page (about 1 run in 12 here, before writing anything; --timeout does not stop
    it), so a hung attempt is killed and retried with a fresh profile."""
    for attempt in range(ATTEMPTS):
        if _render(chromium, html, png, png.with_suffix(f".profile{attempt}")):
            return imread(png)[:, :, :3]
    pytest.fail(f"Chromium hung {ATTEMPTS} times rendering {html}")


def _render(chromium: str, html: Path, png: Path, profile: Path) -> bool:
    """One headless run; False if it hung. Network is off: the file must play offline."""
    command = [
        chromium,
        "--headless",
        "--no-sandbox",
        "--disable-gpu",
        "--use-gl=swiftshader",
        "--enable-unsafe-swiftshader",
        "--disable-background-networking",
        "--disable-component-update",
        "--disable-sync",
        "--no-first-run",
        "--host-resolver-rules=MAP * ~NOTFOUND",
        f"--user-data-dir={profile}",
        "--window-size=800,600",
        "--virtual-time-budget=3000",  # page time to load, draw, and play the 1 s clip
        f"--screenshot={png}",
        html.as_uri(),
    ]
    with subprocess.Popen(
        command,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.PIPE,
        text=True,
        start_new_session=True,
    ) as browser:
        try:
            _, log = browser.communicate(timeout=ATTEMPT_SECONDS)
        except subprocess.TimeoutExpired:
            os.killpg(browser.pid, signal.SIGKILL)  # the browser and its helpers
            browser.communicate()
            return False
    assert png.is_file(), f"Chromium wrote no screenshot:\n{log[-2000:]}"
    return True


@pytest.fixture(scope="module")
def meshcat():
    yield Meshcat()
    release_meshcat_references()  # Drake aborts if a Meshcat dies on another thread


@pytest.fixture(scope="module")
def short_run():
    return simulate(PAPER_CASES["sinusoidal"].replace(duration=1.0), "A5")


@pytest.fixture(scope="module")
def recording(tmp_path_factory, short_run, meshcat):
    return write_recording(short_run, tmp_path_factory.mktemp("rec") / "run.html", meshcat=meshcat)


@pytest.fixture(scope="module")
def empty_scene(tmp_path_factory, short_run):
    """A fresh Meshcat with nothing added, staged like the recording."""
    meshcat = Meshcat()
    set_stage(meshcat, camera_view(short_run))
    path = tmp_path_factory.mktemp("empty") / "empty.html"
    path.write_text(meshcat.StaticHtml())
    del meshcat
    release_meshcat_references()
    return path


def test_recording_draws_arm_reference_and_tip_path(recording, meshcat):
    for part in ("arm", "reference", "desired_tip_path"):
        assert meshcat.HasPath(f"/drake/{PREFIX}/{part}"), part


def test_recording_is_small_and_self_contained(recording, empty_scene):
    html = recording.read_text()
    assert recording.stat().st_size < MAX_BYTES
    assert not re.search(r"<script[^>]*\bsrc\s*=", html, re.IGNORECASE)
    assert not FETCHING_URL.search(html), FETCHING_URL.search(html).group()
    # The only URLs are the inert ones inside meshcat.js (links, an XML namespace).
    assert set(ANY_URL.findall(html)) <= set(ANY_URL.findall(empty_scene.read_text()))


def test_arm_fills_the_view_in_a_browser(recording, empty_scene, tmp_path):
    chromium = find_chromium()
    arm = screenshot(chromium, recording, tmp_path / "arm.png")
    empty = screenshot(chromium, empty_scene, tmp_path / "empty.png")
    assert arm.shape == empty.shape
    changed = np.abs(arm - empty).max(axis=2) > CHANGED
    assert changed.mean() > MIN_CHANGED_FRACTION, (
        f"only {changed.mean():.1%} of the pixels show the arm (screenshots in {tmp_path})"
    )


def flange_point(urdf: Path, q, link: str, offset) -> np.ndarray:
    """World position of `offset` (m) in `link` at q, from a plant of the URDF's own."""
    plant = MultibodyPlant(0.0)
    parser = Parser(plant)
    parser.package_map().PopulateFromFolder(str(urdf.parent))
    parser.AddModels(str(urdf))
    plant.WeldFrames(plant.world_frame(), plant.GetFrameByName("base_link"))
    plant.Finalize()
    context = plant.CreateDefaultContext()
    plant.SetPositions(context, np.asarray(q, float))
    pose = plant.GetBodyByName(link).body_frame().CalcPoseInWorld(context)
    return pose.multiply(np.asarray(offset, float))


@pytest.fixture(scope="module")
def six_joint_run():
    return simulate(load_scenario(SIX_JOINT_CASE).replace(duration=0.5), "A5")


def test_six_joint_recording_draws_the_tips_desired_path(six_joint_run, meshcat, tmp_path):
    """The scenario's tip is 2 cm along link6 (the flange); the line starts at it, and
    every frame of it is that point at q_d(t), not a point 0.38 m along the last link."""
    scenario = six_joint_run.scenario
    assert scenario.num_joints == 6
    assert (scenario.arm.tip_link, tuple(scenario.arm.tip_offset)) == ("link6", (0.02, 0.0, 0.0))
    write_recording(six_joint_run, tmp_path / "six.html", meshcat=meshcat)
    assert meshcat.HasPath(f"/drake/{PREFIX}/desired_tip_path")
    path = desired_tip_path(six_joint_run)
    fps = 30.0
    assert path.shape == (len(np.arange(0.0, 0.5 + 1e-9, 1 / fps)), 3)
    q_d0 = scenario.reference.evaluate(0.0)[0]
    start = flange_point(SIX_JOINT_URDF, q_d0, "link6", (0.02, 0.0, 0.0))
    assert np.linalg.norm(path[0] - start) < 0.01
    wrong = flange_point(SIX_JOINT_URDF, q_d0, "link6", (0.38, 0.0, 0.0))
    assert np.linalg.norm(path[0] - wrong) > 0.3  # the tolerance tells the two apart
    for k in (5, len(path) - 1):
        q_d = scenario.reference.evaluate(k / fps)[0]
        expected = flange_point(SIX_JOINT_URDF, q_d, "link6", (0.02, 0.0, 0.0))
        assert np.linalg.norm(path[k] - expected) < 1e-3, k
