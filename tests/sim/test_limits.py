"""Joint limits are part of the result (issue 19, item 4): every run reports its largest
excursion beyond the arm's position and velocity limits, a run that leaves a joint's
range by more than the margin stops with exit 1, and the divergence guard uses the arm's
own limits. The FARA AT2's URDF: ranges +-2.97, +-2.0, +-2.6 rad, 5 rad/s on each joint."""

from __future__ import annotations

import json
import re
import subprocess
import sys
import warnings

import numpy as np
import pytest

from fara_drake.config.scenario import PAPER_CASES, apply_overrides
from fara_drake.controllers import PAPER_METHODS
from fara_drake.errors import JointLeftRange, ScenarioError, SimulationDiverged
from fara_drake.output.results import read_timeseries
from fara_drake.plant.limits import JointLimits, LimitSpec, excursions, guard_bounds
from fara_drake.plant.model import make_plant
from fara_drake.sim.preflight import check_buildable
from fara_drake.sim.simulation import simulate

UPPER_1 = 2.97  # joint 1's upper limit in models/fara_at2.urdf
# The sinusoidal case with joint 1's reference moved to 2.9 + 0.2 sin(t): it crosses the
# upper limit 2.97 at t = asin(0.35) = 0.358 s and the margin (3.07) at asin(0.85) = 1.016 s.
# q0[0] = 2.9 starts joint 1 on its reference.
BEYOND = {"reference.offset[0]": 2.9, "q0[0]": 2.9, "duration": 2.0}


def cli(*args, cwd=None):
    return subprocess.run(
        [sys.executable, "-m", "fara_drake.cli", *args],
        capture_output=True,
        text=True,
        timeout=300,
        cwd=cwd,
    )


def test_the_arms_own_limits_are_read_from_the_urdf():
    limits = JointLimits.of_plant(make_plant())
    np.testing.assert_array_equal(limits.lower, [-2.97, -2.0, -2.6])
    np.testing.assert_array_equal(limits.upper, [2.97, 2.0, 2.6])
    np.testing.assert_array_equal(limits.velocity, [5.0, 5.0, 5.0])


def test_excursions_by_hand():
    limits = JointLimits(
        np.array([-1.0, -2.0, -np.inf]), np.array([1.0, 2.0, np.inf]), np.array([3.0, np.inf, 1.0])
    )
    q = np.array([[0.0, 0.0, 50.0], [1.25, -2.5, -80.0], [-1.5, 1.0, 0.0]])
    v = np.array([[-3.5, 100.0, 0.5], [2.0, 0.0, -1.75], [0.0, 0.0, 0.0]])
    over = excursions(q, v, limits)
    np.testing.assert_allclose(over["position"], [0.5, 0.5, 0.0])  # 1.25 above, -1.5 below
    np.testing.assert_allclose(over["velocity"], [0.5, 0.0, 0.75])
    inside = excursions(np.zeros((2, 3)), np.zeros((2, 3)), limits)
    assert not np.any(inside["position"]) and not np.any(inside["velocity"])


def test_guard_bounds_widen_the_range_by_the_margin_and_keep_the_fixed_ones():
    limits = JointLimits(
        np.array([-1.0, -np.inf]), np.array([2.0, np.inf]), np.array([5.0, np.inf])
    )
    lower, upper, speed = guard_bounds(limits, LimitSpec(0.25, 4.0), 100.0, 1000.0)
    np.testing.assert_array_equal(lower, [-1.25, -100.0])
    np.testing.assert_array_equal(upper, [2.25, 100.0])
    np.testing.assert_array_equal(speed, [20.0, 1000.0])
    lower, upper, speed = guard_bounds(limits, LimitSpec(stop=False), 100.0, 1000.0)
    np.testing.assert_array_equal(np.r_[lower, upper, speed], [-100, -100, 100, 100, 1000, 1000])


@pytest.mark.parametrize(
    "field, value, rule",
    [
        ("position_margin", -0.1, "must be a number >= 0"),
        ("position_margin", float("nan"), "must be finite"),
        ("velocity_factor", 0.5, "must be a number >= 1"),
        ("stop", 1, "expected true or false"),
    ],
)
def test_bad_limit_settings_name_the_field(field, value, rule):
    with pytest.raises(ScenarioError, match=re.escape(f"limits.{field} = {value!r}: {rule}")):
        apply_overrides(PAPER_CASES["sinusoidal"], {f"limits.{field}": value})


def test_a_run_that_leaves_its_range_exits_1_saying_when_and_where(tmp_path):
    out = tmp_path / "run"
    done = cli(
        "run",
        "--case",
        "sinusoidal",
        "--controller",
        "A1",
        "--set",
        "reference.offset[0]=2.9",
        "--set",
        "q0[0]=2.9",
        "--duration",
        "2",
        "--out",
        str(out),
    )
    assert done.returncode == 1, done.stderr
    message = done.stderr.strip().splitlines()[-1]
    found = re.fullmatch(
        r"fara-drake: joint 1 left its range \[-2\.97, 2\.97\] at "
        r"t = (\S+) s \(q = (\S+)\)",
        message,
    )
    assert found, message
    t, q = float(found[1]), float(found[2])
    assert 1.0 < t < 1.1 and 3.065 < q < 3.08  # q_d crosses 3.07 at 1.016 s (3 digits)
    assert not out.exists()  # a stopped run leaves no files


def test_the_run_stops_at_the_first_sample_beyond_the_margin():
    """The stop time is the first 1 ms sample at which the unstopped run is beyond the
    range plus the margin, and q is that sample's."""
    scenario = apply_overrides(PAPER_CASES["sinusoidal"], BEYOND)
    free = simulate(apply_overrides(scenario, {"limits.stop": False}), "A1")
    k = int(np.flatnonzero(free.q[:, 0] > UPPER_1 + 0.1)[0])
    with pytest.raises(JointLeftRange) as stopped:
        simulate(scenario, "A1")
    assert isinstance(stopped.value, SimulationDiverged)  # exit 1, a sweep's "diverged"
    assert stopped.value.joint == 1
    assert stopped.value.time == pytest.approx(free.t[k], abs=1e-9)
    assert stopped.value.q == pytest.approx(free.q[k, 0], abs=1e-12)
    # A smaller margin stops it earlier, at its own first sample beyond.
    k0 = int(np.flatnonzero(free.q[:, 0] > UPPER_1)[0])
    with pytest.raises(JointLeftRange) as early:
        simulate(apply_overrides(scenario, {"limits.position_margin": 0.0}), "A1")
    assert early.value.time == pytest.approx(free.t[k0], abs=1e-9) and k0 < k


def test_the_excursion_in_metrics_json_is_the_runs_own(tmp_path):
    """With stop = false the run goes on; metrics.json and the table report how far."""
    out = tmp_path / "run"
    done = cli(
        "run",
        "--case",
        "sinusoidal",
        "--controller",
        "A1",
        "--set",
        "reference.offset[0]=2.9",
        "--set",
        "q0[0]=2.9",
        "--set",
        "limits.stop=false",
        "--duration",
        "2",
        "--out",
        str(out),
        "--no-figure",
    )
    assert done.returncode == 0, done.stderr
    record = json.loads((out / "metrics.json").read_text())["joint_limits"]
    series = read_timeseries(out / "timeseries.csv")
    expected = series["q1"].max() - UPPER_1
    assert expected > 0.1
    assert record["position_excursion"][0] == pytest.approx(expected, rel=1e-12)
    assert record["upper"] == [2.97, 2.0, 2.6] and record["velocity"] == [5.0] * 3
    assert "warning: joint(s) 1 went beyond the arm's position range" in done.stdout
    row = next(line for line in done.stdout.splitlines() if line.split()[:1] == ["1"])
    assert f"{expected:.3g}" in row.split()


def test_a_speed_beyond_the_factor_of_the_velocity_limit_stops_the_run():
    """A5 in Case 2 moves joint 3 at up to 13.3 rad/s (2.7 x its 5 rad/s limit) in its
    first 0.3 s: factor 1 stops it there as diverged; the default 10 does not."""
    scenario = PAPER_CASES["sinusoidal"].replace(duration=0.5)
    with pytest.raises(
        SimulationDiverged,
        match=r"on joint 3: velocity \S+ beyond the limit "
        r"5 rad/s, 1 x the joint's velocity limit 5",
    ) as stopped:
        simulate(apply_overrides(scenario, {"limits.velocity_factor": 1.0}), "A5")
    assert not isinstance(stopped.value, JointLeftRange) and stopped.value.time < 0.3
    run = simulate(scenario, "A5")
    assert 13.0 < np.abs(run.v[:, 2]).max() < 50.0


def test_an_initial_state_outside_the_range_is_refused_before_the_run():
    scenario = apply_overrides(PAPER_CASES["sinusoidal"], {"q0[2]": -2.8})
    with pytest.raises(
        ScenarioError,
        match=re.escape(
            "q0[2] = -2.8: outside joint 3's range [-2.60, 2.60] by more than "
            "limits.position_margin = 0.1 rad"
        ),
    ):
        check_buildable(scenario, "A1")
    check_buildable(apply_overrides(scenario, {"q0[2]": -2.65}), "A1")  # within the margin


@pytest.mark.xdist_group("paper_runs")  # shares the cached paper runs (make test)
@pytest.mark.parametrize("case", ["exponential", "sinusoidal"])
def test_the_paper_runs_stay_inside_their_ranges(run_paper, case):
    """The ten paper runs (golden) are never stopped: 1.4 rad or more inside every range,
    and below the factor-10 speed; Case 2's fast start is reported, not stopped at."""
    limits = JointLimits.of_plant(make_plant())
    for method in PAPER_METHODS:
        run = run_paper(case, method)
        assert np.all(run.q >= limits.lower + 1.39) and np.all(run.q <= limits.upper - 1.39)
        assert np.abs(run.v).max() < 0.3 * LimitSpec().velocity_factor * 5.0
        assert not np.any(excursions(run.q, run.v, limits)["position"])


def test_a_urdf_velocity_limit_near_the_float_maximum_leaves_the_fixed_guard_silently():
    """1e308 rad/s times velocity_factor overflows to inf; the guard then keeps its fixed
    bound, and no numpy RuntimeWarning reaches the user's terminal."""
    from fara_drake.plant.limits import JointLimits, LimitSpec, guard_bounds

    limits = JointLimits(np.array([-1.0]), np.array([1.0]), np.array([1e308]))
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        _, _, speed = guard_bounds(limits, LimitSpec(), 100.0, 1000.0)
    assert speed.tolist() == [1000.0]
