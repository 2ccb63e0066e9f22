"""The metrics of the ten paper runs, pinned to stored values, on any machine.

The pin is tolerant only where the physics is: each run's metric may move by three times
its measured noise floor (tests/golden/noise_floor.json), and never by less than 1e-6
relative. The floor is how far that metric moves when the initial state moves by 1e-12 rad,
as much as any floating-point reordering does: another CPU's math-library kernel, another
Drake version (tools/golden_noise.py measures it; docs/testing.md has the table). The runs
that switch sign terms at near-zero velocity (A4 and A5 in Case 1, A5 in Case 2) have
floors of a few per cent on their sub-micro-radian RMSE; every other metric's floor is
about 1e-11, so there the pin stays at 1e-6. After a change that is meant to change
results, run tools/update_golden.py (and tools/golden_noise.py) and say why."""

import dataclasses
import json
import re
from pathlib import Path

import numpy as np
import pytest

from fara_drake.config.scenario import PAPER_CASES
from fara_drake.controllers import PAPER_METHODS
from fara_drake.sim import metrics
from fara_drake.sim.simulation import resolve_params, simulate

# The paper runs are simulated once per worker: keep their users on one (make test).
pytestmark = pytest.mark.xdist_group("paper_runs")

ROOT = Path(__file__).resolve().parents[2]
GOLDEN = json.loads((ROOT / "tests" / "golden" / "paper_metrics.json").read_text())
FLOORS = json.loads((ROOT / "tests" / "golden" / "noise_floor.json").read_text())
KEYS = ("rmse", "iae", "convergence_time", "chattering", "max_abs_torque")
MARGIN = 3.0  # times the measured floor
MIN_RTOL = 1e-6  # a real change moves a metric far more; reordering moves it ~1e-11


def tolerance(run: str, key: str) -> dict:
    """assert_allclose's tolerance for one metric of one run (convergence time: absolute,
    in s; the others relative)."""
    floor = FLOORS[run][key]
    if key == "convergence_time":
        return dict(rtol=0.0, atol=MARGIN * floor + 1e-9)
    return dict(rtol=max(MARGIN * floor, MIN_RTOL), atol=0.0)


def violations(run: str, measured: dict) -> list[str]:
    """Each metric of `measured` outside the pin of `run`, as 'key: measured vs stored'."""
    found = []
    for key in KEYS:
        try:
            np.testing.assert_allclose(measured[key], GOLDEN[run][key], **tolerance(run, key))
        except AssertionError:
            found.append(
                f"{key}: {measured[key]} vs {GOLDEN[run][key]} (tolerance {tolerance(run, key)})"
            )
    return found


@pytest.mark.parametrize("case", ["exponential", "sinusoidal"])
@pytest.mark.parametrize("method", PAPER_METHODS)
def test_paper_run_metrics_match_the_golden_values(run_paper, case, method):
    run = f"{case}-{method}"
    assert violations(run, metrics.compute(run_paper(case, method)).as_dict()) == []


def test_every_run_has_a_measured_floor_and_the_floors_are_small():
    """The floors file covers every pinned run and metric, and only the runs that stick
    at near-zero velocity are allowed more than 1e-6 on anything but their sub-micro-radian
    RMSE and chattering."""
    runs = [k for k in GOLDEN if not k.startswith("_")]
    assert sorted(k for k in FLOORS if not k.startswith("_")) == sorted(runs)
    for run in runs:
        assert set(KEYS) <= set(FLOORS[run]), run
        for key in ("iae", "max_abs_torque"):
            assert tolerance(run, key)["rtol"] < 1e-4, (run, key)
        for key in ("rmse", "chattering"):
            assert tolerance(run, key)["rtol"] <= 0.15, (run, key)
        assert tolerance(run, "convergence_time")["atol"] < 1e-3, run


def perturbed(case, method, **changes):
    scenario = PAPER_CASES[case]
    params = resolve_params(scenario, method)
    if "q0_shift" in changes:
        scenario = scenario.replace(q0=tuple(np.asarray(scenario.q0) + changes["q0_shift"]))
    if "gain" in changes:
        name, factor = changes["gain"]
        value = getattr(params, name)
        value = tuple(np.multiply(value, factor)) if isinstance(value, tuple) else value * factor
        params = dataclasses.replace(params, **{name: value})
    return metrics.compute(simulate(scenario, method, params)).as_dict()


@pytest.mark.parametrize(
    "case, method, gain",
    [
        ("exponential", "A5", "b"),  # a chaotic run: its RMSE floor is 3 %
        ("sinusoidal", "A1", "M0"),  # a smooth one: pinned at 1e-6
    ],
)
def test_a_one_percent_gain_change_fails_the_pin(case, method, gain):
    found = violations(f"{case}-{method}", perturbed(case, method, gain=(gain, 1.01)))
    assert found, "a 1 % gain change went through the golden pin"


def test_a_last_bit_change_of_the_initial_state_passes_the_pin():
    """What another CPU does to the chaotic runs (reorders sums: a change in the last bits)
    is within the pin: q0 moved by 1e-15 rad, about one ulp of the initial angles."""
    assert violations("exponential-A5", perturbed("exponential", "A5", q0_shift=1e-15)) == []


def test_ci_installs_the_recorded_drake_version():
    """.ci/constraints.txt pins Drake to the version the golden values were recorded with;
    both move together (tools/update_golden.py records the version it ran)."""
    pins = dict(
        re.findall(
            r"^([A-Za-z0-9_.-]+)==(\S+)",
            (ROOT / ".ci" / "constraints.txt").read_text(),
            flags=re.M,
        )
    )
    assert pins.get("drake") == GOLDEN["_environment"]["drake"]
