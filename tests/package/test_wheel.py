"""The package installs anywhere: a wheel, installed (not editable) into a fresh venv,
runs `fara-drake run` from an unrelated folder on the three- and the six-joint arm, with
its models and scenarios read from inside the installed package.

The new venv gets the wheel itself through pip; its dependencies (Drake, numpy,
matplotlib) are borrowed from this interpreter's site-packages through a path entry, so
the test needs no download. A path entry is not a site folder, so the source checkout's
editable hook there is never run: only the wheel provides `fara_drake`."""

import json
import os
import subprocess
import sys
import sysconfig
import venv
from pathlib import Path

import pytest

# One wheel per worker, built from one source tree: keep these tests on one worker.
pytestmark = pytest.mark.xdist_group("wheel")

ROOT = Path(__file__).resolve().parents[2]


@pytest.fixture(scope="module")
def installed(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("wheel")
    subprocess.run(
        [sys.executable, "-m", "pip", "wheel", "--no-deps", "-q", "-w", str(tmp), str(ROOT)],
        check=True,
        cwd=tmp,
    )
    (wheel,) = tmp.glob("fara_drake-*.whl")
    env_dir = tmp / "venv"
    venv.create(env_dir, with_pip=True)
    python = env_dir / "bin" / "python"
    site = Path(
        subprocess.run(
            [str(python), "-c", "import sysconfig; print(sysconfig.get_paths()['purelib'])"],
            check=True,
            capture_output=True,
            text=True,
        ).stdout.strip()
    )
    (site / "borrowed_dependencies.pth").write_text(sysconfig.get_paths()["purelib"] + "\n")
    subprocess.run(
        [str(python), "-m", "pip", "install", "--no-deps", "-q", str(wheel)], check=True
    )
    elsewhere = tmp / "elsewhere"
    elsewhere.mkdir()
    return env_dir, elsewhere


def run(installed, *args):
    env_dir, elsewhere = installed
    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "VIRTUAL_ENV")}
    return subprocess.run(
        [str(env_dir / "bin" / "fara-drake"), *args],
        cwd=elsewhere,
        env=env,
        capture_output=True,
        text=True,
        timeout=300,
    )


def test_the_wheel_carries_models_and_scenarios(installed):
    env_dir, elsewhere = installed
    code = (
        "import fara_drake, importlib.resources as r; print(fara_drake.__file__); "
        "print(sorted(p.name for p in r.files('fara_drake.models').iterdir())); "
        "print(sorted(p.name for p in (r.files('fara_drake.scenarios') / 'studies').iterdir()))"
    )
    out = subprocess.run(
        [str(env_dir / "bin" / "python"), "-c", code],
        cwd=elsewhere,
        capture_output=True,
        text=True,
        check=True,
    ).stdout.splitlines()
    assert out[0].startswith(str(env_dir)), out[0]  # the installed copy, not the checkout
    assert {"fara_at2.urdf", "fara_at2_6dof.urdf", "package.xml"} <= set(eval(out[1]))
    assert "noise.toml" in eval(out[2])


@pytest.mark.parametrize("case, joints", [("sinusoidal", 3), ("fara_at2_6dof", 6)])
def test_fara_drake_run_from_an_unrelated_folder(installed, case, joints):
    result = run(
        installed, "run", "--case", case, "--controller", "A5", "--duration", "2", "--out", "out"
    )
    assert result.returncode == 0, result.stderr
    record = json.loads((installed[1] / "out" / "metrics.json").read_text())
    assert len(record["rmse"]) == joints and max(record["rmse"]) < 1e-3
