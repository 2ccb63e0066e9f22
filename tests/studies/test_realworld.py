"""Real actuators and sensors, the realistic preset and A5R (issue 10).

Block tests drive each new Drake system with a known input and compare it with values
computed by hand; the closed-loop tests are 15 s Case 2 runs."""

import functools
import json
import math
import re
from pathlib import Path

import numpy as np
import pytest
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import ConstantVectorSource, TrajectorySource, ZeroOrderHold
from pydrake.trajectories import PiecewisePolynomial

from fara_drake.cli.main import main
from fara_drake.config.presets import arm_loads, load_preset, preset_overrides
from fara_drake.config.scenario import (
    PAPER_CASES,
    ScenarioError,
    apply_overrides,
    from_dict,
    to_dict,
)
from fara_drake.controllers import make_controller
from fara_drake.controllers.a5r_robust import A5RParams
from fara_drake.errors import InputError, SimulationDiverged
from fara_drake.plant.actuators import ActuatorSpec, SlewRateLimiter, add_actuators, sampled_lag
from fara_drake.plant.sensors import Sensors, SensorSpec, quantize
from fara_drake.sim import metrics
from fara_drake.sim.simulation import simulate

T = 1e-3
README = Path(__file__).resolve().parents[2] / "models" / "README.md"
SINUSOIDAL = PAPER_CASES["sinusoidal"]
A5R_ALL_OFF = dict(
    anti_windup=0, tde_filter=0.0, velocity_filter=0.0, bumpless_start=0, delay_compensation=0
)


def case2(**tables):
    data = to_dict(SINUSOIDAL)
    for name, values in tables.items():
        data[name] = {**data[name], **values}
    return from_dict(data)


# ---- sensors ---------------------------------------------------------------------------


def test_quantization_of_a_known_angle():
    # 360 counts per revolution: 0.3 rad = 17.19 deg -> 17 counts -> 17 pi / 180 rad
    assert quantize(0.3, 2 * math.pi / 360) == pytest.approx(17 * math.pi / 180, abs=1e-15)
    assert quantize(-0.3, 2 * math.pi / 360) == pytest.approx(-17 * math.pi / 180, abs=1e-15)
    assert quantize(0.5 * math.pi / 180, 2 * math.pi / 360) == pytest.approx(math.pi / 180)


def sensor_samples(spec, q_of_t, v_of_t, samples=12):
    """What the controllers read at t_k = k T, for a 1-joint state given on the samples."""
    times = np.arange(samples + 2) * T
    values = np.array([[q_of_t(t) for t in times], [v_of_t(t) for t in times]])
    builder = DiagramBuilder()
    source = builder.AddSystem(TrajectorySource(PiecewisePolynomial.FirstOrderHold(times, values)))
    sensors = builder.AddSystem(Sensors(spec, 1, T))
    builder.Connect(source.get_output_port(), sensors.get_input_port())
    diagram = builder.Build()
    simulator = Simulator(diagram)
    context = simulator.get_mutable_context()
    out = []
    for k in range(samples):
        simulator.AdvanceTo(k * T)  # the events at t_k have run; the output is t_k's reading
        out.append(sensors.get_output_port().Eval(sensors.GetMyContextFromRoot(context)).copy())
    return np.array(out)


def test_encoder_quantizes_q_and_difference_velocity_is_the_count_change_over_T():
    counts = 1000  # one count = 2 pi / 1000 = 6.283e-3 rad; the ramp moves 2.5e-3 rad/sample
    step = 2 * math.pi / counts
    got = sensor_samples(
        SensorSpec(encoder_counts=(counts,), velocity="difference"),
        lambda t: 0.01 + 2.5 * t,
        lambda t: 2.5,
    )
    q_counts = [round((0.01 + 2.5 * k * T) / step) for k in range(len(got))]
    assert q_counts[:6] == [2, 2, 2, 3, 3, 4]  # 1.59, 1.99, 2.39, 2.79, 3.18, 3.58 counts
    np.testing.assert_allclose(got[:, 0], np.array(q_counts) * step, rtol=0, atol=1e-15)
    expected_v = [0.0] + [(b - a) * step / T for a, b in zip(q_counts, q_counts[1:])]
    np.testing.assert_allclose(got[:, 1], expected_v, rtol=0, atol=1e-9)
    assert got[3, 1] == pytest.approx(step / T)  # one count in one period: 6.283 rad/s


def test_sensor_delay_by_k_periods():
    got = sensor_samples(SensorSpec(delay=3), lambda t: 2.0 * t, lambda t: 2.0)
    q_sent = [2.0 * max(k - 3, 0) * T for k in range(len(got))]  # the first before t = 3T
    np.testing.assert_allclose(got[:, 0], q_sent, rtol=0, atol=1e-15)


def test_velocity_filter_is_a_sampled_first_order_lag():
    tau = 2e-3
    got = sensor_samples(
        SensorSpec(velocity_filter=tau), lambda t: 0.0, lambda t: 0.0 if t < 4.5 * T else 1.0
    )
    k = np.arange(5, len(got))  # the step reaches the samples from t = 5 T on
    np.testing.assert_allclose(got[5:, 1], 1.0 - np.exp(-(k - 4) * T / tau), rtol=1e-12)
    assert got[5, 1] == pytest.approx(1.0 - math.exp(-0.5))  # 0.3935 after one sample


# ---- actuators -------------------------------------------------------------------------


def actuator_torques(command, build, periods=8):
    """The torque the plant receives over [kT, (k+1)T) for a command stepped at t = 0,
    held by a zero-order hold as the controllers hold theirs."""
    builder = DiagramBuilder()
    source = builder.AddSystem(ConstantVectorSource(np.atleast_1d(command)))
    hold = builder.AddSystem(ZeroOrderHold(T, len(np.atleast_1d(command))))
    builder.Connect(source.get_output_port(), hold.get_input_port())
    port = build(builder, hold.get_output_port())
    diagram = builder.Build()
    simulator = Simulator(diagram)
    context = simulator.get_mutable_context()
    out = []
    for k in range(periods):
        simulator.AdvanceTo((k + 0.5) * T)
        out.append(port.Eval(port.get_system().GetMyContextFromRoot(context)).copy())
    return np.array(out)


def _connect(system):
    def build(builder, port):
        added = builder.AddSystem(system)
        builder.Connect(port, added.get_input_port())
        return added.get_output_port()

    return build


def test_slew_limit_moves_the_torque_by_rate_T_per_period():
    got = actuator_torques([100.0], _connect(SlewRateLimiter(np.array([1e4]), T)))
    np.testing.assert_allclose(got[:, 0], [10, 20, 30, 40, 50, 60, 70, 80], atol=1e-12)


def test_limit_then_slew_never_exceeds_the_limit():
    got = actuator_torques(
        [100.0], _connect(SlewRateLimiter(np.array([1e4]), T, np.array([25.0])))
    )
    np.testing.assert_allclose(got[:, 0], [10, 20, 25, 25, 25, 25, 25, 25], atol=1e-12)


def test_lag_step_response_is_the_period_average_of_1_minus_exp():
    tau = 2e-3
    got = actuator_torques([1.0], _connect(sampled_lag(np.array([tau]), T)))
    k = np.arange(len(got))
    exact = 1.0 - tau / T * (np.exp(-k * T / tau) - np.exp(-(k + 1) * T / tau))
    np.testing.assert_allclose(got[:, 0], exact, rtol=1e-12)
    assert got[0, 0] == pytest.approx(0.21306, abs=1e-5) and got[1, 0] == pytest.approx(
        0.52270, abs=1e-5
    )


def test_actuator_chain_is_limit_slew_lag():
    spec = ActuatorSpec(slew_rate=(1e4,), lag=(1e-12,))  # a lag too fast to matter
    got = actuator_torques([100.0], lambda b, p: add_actuators(b, p, spec, (25.0,), 1, T))
    np.testing.assert_allclose(got[:, 0], [10, 20, 25, 25, 25, 25, 25, 25], atol=1e-7)


@pytest.mark.parametrize(
    "tables, message",
    [
        (
            {"actuators": {"slew_rate": [-1.0]}},
            r"actuators.slew_rate\[0\] = -1.0: must be a positive",
        ),
        ({"actuators": {"lag": [0.0]}}, r"actuators.lag\[0\] = 0.0: must be a positive"),
        (
            {"sensors": {"encoder_counts": [0]}},
            r"sensors.encoder_counts\[0\] = 0: must be a whole number >= 1",
        ),
        (
            {"sensors": {"velocity": "tacho"}},
            "sensors.velocity = 'tacho': must be one of true, difference",
        ),
        (
            {"sensors": {"velocity_filter": -0.1}},
            "sensors.velocity_filter = -0.1: must be a number >= 0",
        ),
        ({"sensors": {"delay": 1.5}}, r"sensors.delay = 1.5: expected a whole number"),
        (
            {"sensors": {"delay": -2}},
            "sensors.delay = -2: must be a whole number of control periods >= 0",
        ),
    ],
)
def test_bad_actuator_and_sensor_fields_are_named(tables, message):
    with pytest.raises(ScenarioError, match=message):
        case2(**tables)


def test_per_joint_lengths_and_contradictions_are_named_at_build():
    with pytest.raises(InputError, match=r"actuators.slew_rate has 2 values; give 1 or 3"):
        simulate(case2(actuators={"slew_rate": [1.0, 2.0]}).replace(duration=0.01), "A1")
    with pytest.raises(InputError, match="noise_v = 0.001 has no effect with sensors.velocity"):
        simulate(
            case2(perturbations={"noise_v": 1e-3}, sensors={"velocity": "difference"}).replace(
                duration=0.01
            ),
            "A1",
        )


# ---- A5R -------------------------------------------------------------------------------


@functools.cache
def _a5_over(duration: float):
    return simulate(SINUSOIDAL.replace(duration=duration), "A5")


@pytest.mark.xdist_group("paper_runs")  # shares the cached paper runs (make test)
@pytest.mark.parametrize(
    "estimator",
    [
        {},
        # the settings of estimators that are not chosen change nothing
        {
            "tde_estimator": "lowpass",
            "tde_noise": 0.5,
            "noise_window": 0.3,
            "levant_L": 7.0,
            "kalman_jerk": 9.0,
        },
        # with tde_filter = 0 the adaptive estimator has no filter to adapt
        {"tde_estimator": "adaptive", "tde_noise": 0.5, "noise_window": 0.3},
    ],
    ids=["default", "lowpass-with-other-settings", "adaptive-without-filter"],
)
def test_a5r_with_every_addition_off_is_a5_exactly(run_paper, estimator):
    # The default settings over the paper's 15 s; the others over 5 s, against a 5 s A5 run
    # (bit for bit either way: the same updates in the same order).
    if estimator:
        a5, scenario = _a5_over(5.0), SINUSOIDAL.replace(duration=5.0)
    else:
        a5, scenario = run_paper("sinusoidal", "A5"), SINUSOIDAL
    a5r = simulate(scenario, "A5R", A5RParams().with_overrides({**A5R_ALL_OFF, **estimator}))
    for name in ("q", "v", "tau", "s"):
        np.testing.assert_array_equal(getattr(a5r, name), getattr(a5, name), err_msg=name)


@pytest.mark.parametrize(
    "overrides, message",
    [
        ({"anti_windup": 2}, "anti_windup = 2 must be 0 .off. or 1 .on."),
        ({"tde_filter_order": 5}, "tde_filter_order = 5 must be a whole number from 1 to 4"),
        ({"torque_limit": (60.0, 0.0, 60.0)}, r"torque_limit = \(60, 0, 60\) is out of range"),
        (
            {"tde_filter": -1e-3},
            r"tde_filter = -0.001 is out of range .the paper requires tde_filter >= 0",
        ),
    ],
)
def test_a5r_parameters_are_checked(overrides, message):
    with pytest.raises(InputError, match=message):
        A5RParams().with_overrides(overrides)


def run_cli(tmp_path, *flags):
    out = tmp_path / "run"
    code = main(["run", "--case", "sinusoidal", "--out", str(out), *flags])
    return code, (json.loads((out / "metrics.json").read_text()) if code == 0 else None)


def test_saturated_a5r_tracks_at_60_nm(tmp_path):
    code, m = run_cli(tmp_path, "--controller", "A5R", "--torque-limit", "60")
    assert code == 0
    assert max(m["rmse"]) < 1e-4, m["rmse"]
    assert max(m["max_abs_torque"]) <= 60.0  # its own command, start-up included


def test_saturated_a5_still_winds_up():
    scenario = case2(perturbations={"torque_limit": [60.0]})
    try:
        m = metrics.compute(simulate(scenario, "A5"))
    except SimulationDiverged:
        return
    assert max(m.rmse) > 1.0, m.rmse  # the arm spins away (RMSE of radians)


def test_a5r_under_encoder_class_noise_chatters_less_than_a4_and_tracks_better():
    # 6 s: the ratios A5R / A4 are those of the 15 s run (chattering 0.49-0.67 at 15 s,
    # 0.50-0.67 at 6 s; RMSE 0.47-0.63 and 0.55-0.60); the full run is the realworld study's.
    scenario = case2(perturbations={"noise_q": 6e-6, "noise_v": 1e-3, "seed": 1}).replace(
        duration=6.0
    )
    a4, a5r = (metrics.compute(simulate(scenario, m)) for m in ("A4", "A5R"))
    assert np.all(np.array(a5r.chattering) <= np.array(a4.chattering)), (
        a5r.chattering,
        a4.chattering,
    )
    assert np.all(np.array(a5r.rmse) <= np.array(a4.rmse)), (a5r.rmse, a4.rmse)


def test_a5r_knows_the_scenarios_limit_unless_given_its_own():
    limited = apply_overrides(SINUSOIDAL, {"perturbations.torque_limit": [60.0]})
    assert make_controller("A5R", A5RParams(), scenario=limited).limit == [60.0] * 3
    own = A5RParams().with_overrides({"torque_limit": (50.0, 40.0, 30.0)})
    assert make_controller("A5R", own, scenario=limited).limit == [50.0, 40.0, 30.0]
    assert make_controller("A5R", A5RParams(), scenario=SINUSOIDAL).limit is None


# ---- the realistic preset --------------------------------------------------------------


def readme_section():
    text = README.read_text()
    start = text.index("## Realistic actuators and sensors")
    end = text.find("\n## ", start + 1)
    return text[start : end if end > 0 else None]


def test_every_preset_number_is_documented_in_models_readme():
    """Each `table.field` of scenarios/realistic.toml has a row in models/README.md's
    table with the same value(s) and a reason."""
    rows = {}
    for line in readme_section().splitlines():
        cells = [c.strip() for c in line.strip().strip("|").split("|")]
        match = re.fullmatch(r"`(\w+)\.(\w+)`", cells[0]) if len(cells) >= 3 else None
        if match:
            rows[match.groups()] = (cells[1], cells[2])
    preset = load_preset("realistic")
    for table, values in preset.items():
        for key, value in values.items():
            assert (table, key) in rows, f"{table}.{key} is not documented"
            shown, reason = rows[(table, key)]
            assert len(reason) > 20, f"{table}.{key}: no reason given"
            if isinstance(value, str):
                assert shown.strip('`"') == value
            else:
                numbers = [float(x) for x in re.findall(r"[-+]?\d*\.?\d+(?:e[-+]?\d+)?", shown)]
                assert numbers == [float(v) for v in np.atleast_1d(value)], (table, key, shown)


def test_preset_numbers_follow_from_their_stated_reasons():
    """The torque limits are 3 x (worst gravity + the paper cases' dynamic peak), rounded
    up, joint 1 configured as joint 2 (same drive train); the lag is a 1 kHz current loop,
    the slew rate one limit per its 0.35 / f rise time, the encoder 20-bit."""
    preset = load_preset("realistic")
    loads = arm_loads(list(PAPER_CASES.values()))
    limit = np.array(preset["perturbations"]["torque_limit"])
    assert limit[1:].tolist() == np.ceil(3.0 * loads.total[1:]).tolist()
    assert limit[0] == limit[1]
    lag = preset["actuators"]["lag"]
    assert lag == [pytest.approx(1 / (2 * math.pi * 1000), rel=5e-3)]
    np.testing.assert_allclose(preset["actuators"]["slew_rate"], limit / 0.35e-3, rtol=5e-3)
    assert preset["sensors"]["encoder_counts"] == [2**20]


def test_preset_applies_on_top_of_a_case_and_flags_override_it(tmp_path):
    scenario = apply_overrides(SINUSOIDAL, preset_overrides("realistic"))
    assert scenario.sensors.velocity == "difference" and scenario.sensors.delay == 1
    assert scenario.reference == SINUSOIDAL.reference
    code, m = run_cli(
        tmp_path,
        "--controller",
        "A5R",
        "--preset",
        "realistic",
        "--torque-limit",
        "50",
        "--duration",
        "2",
    )
    assert code == 0 and max(m["max_abs_torque"]) <= 50.0


# ---- the realworld study ---------------------------------------------------------------


@pytest.mark.slow  # 38 s; each of its parts stays in the suite (docs/testing.md)
def test_realworld_study_ci_sized(tmp_path):
    """Two torque limits and the preset on Case 2, 2 s: the summary is computed from the
    runs (the winner line names the run with the lowest worst-joint RMSE)."""
    from fara_drake.studies.plots import worst
    from fara_drake.studies.realworld import run_realworld_study
    from fara_drake.studies.sweep import read_table

    summary = run_realworld_study(
        tmp_path,
        jobs=1,
        duration=2.0,
        values_per_axis=2,
        cases=("sinusoidal",),
        parts=("torque-limit", "preset"),
    )
    text = summary.read_text()
    limits = read_table(tmp_path / "torque-limit" / "sinusoidal" / "results.csv")
    at_20 = {
        r["method"]: max(r[f"rmse{j}"] for j in (1, 2, 3))
        for r in limits
        if r["perturbations.torque_limit"] == "[20.0]" and r["status"] == "ok"
    }
    assert at_20["A5R"] < 1e-4 and at_20.get("A5", np.inf) > 1e-3
    assert re.search(r"\| A5R \| 20 \|", text) and re.search(r"\| A5 \| 300 \|", text)
    preset = read_table(tmp_path / "preset" / "sinusoidal" / "results.csv")
    rmse = worst(preset, "rmse")
    best = preset[int(np.nanargmin(rmse))]["method"]
    assert f"Lowest worst-joint RMSE: **{best}** ({np.nanmin(rmse):.2e})" in text
    assert (tmp_path / "plots" / "torque_limit.png").is_file()


def check_full_study(out: Path) -> None:
    """The claims of docs/realworld.md that the full study's tables must bear out."""
    from fara_drake.studies.plots import worst
    from fara_drake.studies.sweep import read_table

    for case in ("exponential", "sinusoidal"):
        rows = read_table(out / "torque-limit" / case / "results.csv")
        a5r = [r for r in rows if r["method"] == "A5R"]
        assert len(a5r) == 10 and np.all(worst(a5r, "rmse") < 1e-4), case
        noise = read_table(out / "noise" / case / "results.csv")
        point = {
            r["method"]: r
            for r in noise
            if r["perturbations.noise_q"] == 6e-6 and r["perturbations.noise_v"] == 1e-3
        }
        for key in ("rmse", "chattering"):
            assert all(point["A5R"][f"{key}{j}"] <= point["A4"][f"{key}{j}"] for j in (1, 2, 3)), (
                case,
                key,
            )
        preset = read_table(out / "preset" / case / "results.csv")
        assert preset[int(np.nanargmin(worst(preset, "rmse")))]["method"] == "A5R", case
        assert preset[int(np.nanargmin(worst(preset, "chattering")))]["method"] == "A5R", case
    rows = read_table(out / "torque-limit" / "sinusoidal" / "results.csv")
    a5 = {
        r["perturbations.torque_limit"]: worst([r], "rmse")[0] for r in rows if r["method"] == "A5"
    }
    assert not a5["[60.0]"] < 1e-3 and not a5["[100.0]"] < 1e-3 and a5["[150.0]"] < 1e-3
    assert (out / "SUMMARY.md").is_file() and (out / "plots" / "encoder.png").is_file()


@pytest.mark.slow
def test_realworld_study_full(tmp_path):
    """The whole study (384 runs of 15 s; about 25 min on one core; run with -m slow):
    A5R tracks at every limit from 20 N m on both cases, where A5 fails at 60 and 100 N m in
    Case 2; under the encoder-class noise A5R chatters less than A4 and tracks better; on
    the realistic preset A5R has the lowest worst-joint RMSE and chattering of the six."""
    out = tmp_path / "realworld"
    assert main(["study", "realworld", "--jobs", "2", "--out", str(out)]) == 0
    check_full_study(out)
