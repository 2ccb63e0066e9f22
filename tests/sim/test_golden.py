"""The metrics of the ten paper runs, pinned to stored values.

A speed-up must not change results. On the Drake version and machine the values were
recorded with (`_environment` in the file; CI installs exactly that version, see
.ci/constraints.txt) every metric must match to 1e-6 relative: the runs are deterministic
there, so this catches any change to the computed numbers.

On another Drake version, floating-point sums may be reordered. The runs that switch on
sign terms at near-zero velocity (A4, A5 in Case 1, A5 in Case 2) then part by up to 5e-7
rad and their sub-micro-radian metrics move by a few per cent, exactly as a 1e-12 rad change
of the initial state moves them; the other runs move by 1e-11 (docs/testing.md has the
measurements). There the test uses LOOSE, about three times the largest such movement, and
warns. After a change that is meant to change results, run tools/update_golden.py and
say why."""

import json
import os
import platform
import re
import warnings
from importlib.metadata import version
from pathlib import Path

import numpy as np
import pytest

from fara_drake.sim import metrics
from fara_drake.controllers import PAPER_METHODS

ROOT = Path(__file__).resolve().parents[2]
GOLDEN = json.loads((ROOT / "tests" / "golden" / "paper_metrics.json").read_text())
RECORDED = GOLDEN["_environment"]
KEYS = ("rmse", "iae", "convergence_time", "chattering", "max_abs_torque")

STRICT = {key: dict(rtol=1e-6, atol=0.0) for key in KEYS}
# Measured under a 1e-12 rad change of q0 (docs/testing.md): RMSE 3.3 %, chattering 1.0 %,
# IAE 2.2e-6, peak torque 1e-11 relative, convergence time 0; the step-halving study's
# noise floors agree (RMSE 2.9 %, chattering 1.2 %).
LOOSE = {"rmse": dict(rtol=0.1, atol=0.0), "chattering": dict(rtol=0.05, atol=0.0),
         "iae": dict(rtol=1e-4, atol=0.0), "max_abs_torque": dict(rtol=1e-4, atol=0.0),
         "convergence_time": dict(rtol=0.0, atol=2e-3)}


def same_environment() -> bool:
    return (version("drake") == RECORDED["drake"]
            and platform.machine() == RECORDED["machine"])


def tolerances():
    if same_environment():
        return STRICT
    message = (f"golden metrics were recorded with Drake {RECORDED['drake']} on "
               f"{RECORDED['machine']}; this is Drake {version('drake')} on "
               f"{platform.machine()}: comparing with the loose tolerances")
    if os.environ.get("FARA_GOLDEN_STRICT"):
        pytest.fail(message.replace("comparing with the loose tolerances",
                                    "FARA_GOLDEN_STRICT is set"))
    warnings.warn(message)
    return LOOSE


@pytest.mark.parametrize("case", ["exponential", "sinusoidal"])
@pytest.mark.parametrize("method", PAPER_METHODS)
def test_paper_run_metrics_match_the_golden_values(run_paper, case, method):
    measured = metrics.compute(run_paper(case, method)).as_dict()
    stored = GOLDEN[f"{case}-{method}"]
    tol = tolerances()
    for key in KEYS:
        np.testing.assert_allclose(measured[key], stored[key], err_msg=key, **tol[key])


def test_ci_installs_the_recorded_drake_version():
    """.ci/constraints.txt pins Drake to the version the golden values were recorded with;
    both move together (tools/update_golden.py records the version it ran)."""
    pins = dict(re.findall(r"^([A-Za-z0-9_.-]+)==(\S+)", (ROOT / ".ci" / "constraints.txt")
                           .read_text(), flags=re.M))
    assert pins.get("drake") == RECORDED["drake"]

