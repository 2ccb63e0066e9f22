"""Loading, issue 19's last two items: a `package://` URL as the arm's own file resolves
through the same PackageMap as its meshes (`[arm] packages`, --package-path,
ROS_PACKAGE_PATH), tested with a package folder written here; and a URDF's joint
`friction`, which Drake ignores with one warning per joint per parse, is said in one line
(fara_drake/plant/loading.py)."""

from __future__ import annotations

from pathlib import Path

import pytest
from command_line import run_command as fara  # in this process
from command_line import run_process
from published_arms import SKIP_REASON, published_arms

from fara_drake.config.scenario import load_scenario
from fara_drake.errors import ScenarioError
from fara_drake.plant import loading
from fara_drake.plant.model import ArmSpec, make_plant

ARMS = published_arms()


def _arm_text(dynamics: str = "") -> str:
    return f"""<?xml version="1.0"?>
<robot name="mine">
  <link name="base"/>
  <link name="l1"><inertial><mass value="1"/><origin xyz="0 0 -0.5"/>
    <inertia ixx="0.01" iyy="0.01" izz="0.01" ixy="0" ixz="0" iyz="0"/></inertial></link>
  <joint name="j1" type="revolute"><parent link="base"/><child link="l1"/>
    <axis xyz="0 1 0"/><limit lower="-2" upper="2" effort="50" velocity="3"/>{dynamics}</joint>
  <transmission name="t1" type="SimpleTransmission"><actuator name="m1"/><joint name="j1"/>
    <mechanicalReduction>1</mechanicalReduction></transmission>
</robot>"""


def _package(root: Path, name: str = "mypkg") -> Path:
    """root/name/package.xml and root/name/urdf/arm.urdf: a ROS package of one arm."""
    folder = root / name
    (folder / "urdf").mkdir(parents=True)
    (folder / "package.xml").write_text(
        f'<?xml version="1.0"?><package format="2"><name>{name}</name></package>'
    )
    (folder / "urdf" / "arm.urdf").write_text(_arm_text())
    return folder


URL = "package://mypkg/urdf/arm.urdf"


def test_a_package_url_resolves_through_the_scenario_packages(tmp_path):
    folder = _package(tmp_path / "pkgs")
    arm = ArmSpec(urdf=URL, packages=(f"mypkg={folder}",))
    assert Path(arm.path) == folder / "urdf" / "arm.urdf"
    assert make_plant(arm).num_positions() == 1
    as_folder = ArmSpec(urdf=URL, packages=(str(tmp_path / "pkgs"),))  # searched for package.xml
    assert Path(as_folder.path) == folder / "urdf" / "arm.urdf"
    scenario = tmp_path / "case.toml"
    scenario.write_text(
        f'name = "mine"\nq0 = [0.0]\n[arm]\nurdf = "{URL}"\npackages = ["mypkg={folder}"]\n'
        '[reference]\nkind = "sinusoidal"\noffset = [0.0]\namplitude = [0.1]\n'
    )
    assert Path(load_scenario(scenario).arm.path) == folder / "urdf" / "arm.urdf"


def test_a_package_url_resolves_through_ros_package_path(tmp_path, monkeypatch):
    folder = _package(tmp_path / "ros")
    with pytest.raises(ScenarioError, match=r"arm.urdf = 'package://mypkg/urdf/arm.urdf': cannot"):
        ArmSpec(urdf=URL)
    monkeypatch.setenv("ROS_PACKAGE_PATH", str(folder.parent))
    assert Path(ArmSpec(urdf=URL).path) == folder / "urdf" / "arm.urdf"


def test_the_arm_command_and_run_take_a_package_url(tmp_path):
    folder = _package(tmp_path / "pkgs")
    bare = fara("arm", URL, cwd=tmp_path)
    assert bare.returncode == 2, bare.stderr
    assert (
        bare.stderr.strip()
        .splitlines()[-1]
        .startswith(f"fara-drake: error: arm.urdf = '{URL}': cannot be resolved")
    )
    done = fara(
        "arm", URL, "--package-path", f"mypkg={folder}", "--write-scenario", "arm.toml",
        cwd=tmp_path,
    )  # fmt: skip
    assert done.returncode == 0, done.stderr
    assert "1 moving joints" in done.stdout
    written = load_scenario(tmp_path / "arm.toml").arm  # the URL and its package, kept
    assert written.urdf == URL and written.packages == (f"mypkg={folder}",)
    run = fara(
        "run", "--case", "arm.toml", "--controller", "A4", "--duration", "2", "--no-figure",
        cwd=tmp_path,
    )  # fmt: skip
    assert run.returncode == 0, run.stderr


def test_joint_friction_is_said_in_one_line_and_the_damping_kept(tmp_path):
    path = tmp_path / "rubbing.urdf"
    path.write_text(_arm_text('<dynamics friction="0.3" damping="0.5"/>'))
    done = fara("arm", str(path), cwd=tmp_path)
    assert done.returncode == 0, done.stderr
    assert "WARNING:drake" not in done.stderr, done.stderr
    lines = [x for x in done.stderr.splitlines() if "joint friction" in x]
    assert len(lines) == 1 and "(j1)" in lines[0], done.stderr
    row = next(x for x in done.stdout.splitlines() if x.startswith("j1 "))
    assert row.split()[-2] == "0.5"  # the damping column: the URDF's damping is kept
    plant = make_plant(ArmSpec(urdf=str(path)))
    assert plant.GetJointByName("j1").default_damping() == pytest.approx(0.5)
    text, joints = loading.strip_joint_friction(_arm_text('<dynamics friction="0" damping="1"/>'))
    assert joints == [] and 'damping="1"' in text and "friction" not in text


@pytest.mark.skipif(ARMS["z1"] is None, reason=SKIP_REASON)
def test_the_z1s_joint_friction_is_one_line(tmp_path):
    # Said once per process: a process of its own.
    done = run_process("arm", ARMS["z1"], "--write-scenario", "arm.toml", cwd=tmp_path)
    assert done.returncode == 0, done.stderr
    assert "'friction' attribute" not in done.stderr, done.stderr  # Drake's own, 6 per parse
    lines = [x for x in done.stderr.splitlines() if "joint friction" in x]
    assert len(lines) == 1 and "6 joint(s) (joint1, joint2" in lines[0], done.stderr
