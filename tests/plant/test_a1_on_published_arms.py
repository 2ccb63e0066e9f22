"""A1 on the published Jaco (7 joints) and Z1 (6 joints), as `fara-drake arm --write-scenario`
sizes it: it tracks (RMSE < 1e-3 rad on every joint, inside the joint limits, the delivered
torque within the effort limits), through the real command line. And the cause of the
earlier miss: with the written M0 but Table 1's C0 = 6, the sampled sign term leaves e
free within c M0 T / (2 C0), up to 1.5e-2 rad on the Jaco's joint 6, and A1 misses
(docs/paper-notes.md, "A1 sampled"; docs/arm-matrix.md has the numbers)."""

from __future__ import annotations

import json
import subprocess
import tomllib

import numpy as np
import pytest
from command_line import run_command as fara  # in this process
from published_arms import SKIP_REASON, published_arms

ARMS = published_arms()
needs_shared = pytest.mark.skipif(ARMS["z1"] is None, reason=SKIP_REASON)


def _a1(tmp_path, out: str, *extra) -> subprocess.CompletedProcess:
    return fara(
        "run", "--case", "arm.toml", "--controller", "A1", "--out", out, "--no-figure", *extra,
        cwd=tmp_path,
    )  # fmt: skip


def _judged(tmp_path, out: str, data: dict) -> np.ndarray:
    """The run's RMSE per joint, after checking the limits and the effort limits."""
    from fara_drake.output.results import read_timeseries
    from fara_drake.plant.arm_inspect import build_plant, joint_infos
    from fara_drake.plant.model import ArmSpec

    joints = joint_infos(build_plant(ArmSpec(urdf=data["arm"]["urdf"])))
    series = read_timeseries(tmp_path / out / "timeseries.csv")
    for i, j in enumerate(joints):
        q = series[f"q{i + 1}"]
        assert j.lower <= q.min() and q.max() <= j.upper, (j.name, q.min(), q.max())
        assert np.abs(series[f"tau_applied{i + 1}"]).max() <= j.effort, j.name
    return np.asarray(json.loads((tmp_path / out / "metrics.json").read_text())["rmse"])


@needs_shared
@pytest.mark.parametrize("arm, joints", [("jaco", 7), ("z1", 6)])
def test_a1_tracks_on_the_written_scenario_and_misses_with_table_1s_c0(tmp_path, arm, joints):
    made = fara("arm", ARMS[arm], "--write-scenario", "arm.toml", cwd=tmp_path)
    assert made.returncode == 0, made.stderr
    text = (tmp_path / "arm.toml").read_text()
    data = tomllib.loads(text)
    a1 = data["params"]["A1"]
    assert len(a1["M0"]) == len(a1["C0"]) == joints
    assert "sign term leaves" in text and "not expected to track" not in text
    # The band c M0 T / (2 C0) is the designed 2.5e-4 rad on every joint (C0 T <= 0.5).
    band = 0.9 * np.asarray(a1["M0"]) * 1e-3 / (2 * np.asarray(a1["C0"]))
    assert band == pytest.approx(np.full(joints, 2.5e-4), rel=1e-4)
    done = _a1(tmp_path, "sized")
    assert done.returncode == 0, done.stderr
    rmse = _judged(tmp_path, "sized", data)
    assert np.all(rmse < 1e-3), rmse
    # The same M0 with Table 1's C0 = 6: the band is 1.8 M0 / 12 x 1e-3 rad, above 1e-3.
    missed = _a1(tmp_path, "table1-c0", "--param", "C0=6")
    assert missed.returncode == 0, missed.stderr
    rmse_6 = _judged(tmp_path, "table1-c0", data)
    assert rmse_6.max() > 1e-3, rmse_6
