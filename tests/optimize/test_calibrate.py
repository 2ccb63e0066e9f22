"""`fara-drake calibrate`: a calibration on targets the project made itself with known
values recovers them within its reported spread; the objective and the spread by hand;
spec errors named; `reproduce --model` on a calibrated model."""

import json
import math
import tomllib
from pathlib import Path

import numpy as np
import pytest

from fara_drake.cli.main import main
from fara_drake.config.scenario import PAPER_CASES, apply_overrides
from fara_drake.errors import InputError
from fara_drake.optimize.calibrate.model import load_model
from fara_drake.optimize.calibrate.run import CalibrateError, near_best, spread
from fara_drake.optimize.calibrate.spec import Cell, Unknown, overrides
from fara_drake.optimize.calibrate.trial import objective, run_case
from fara_drake.output.results import read_timeseries

TRUTH = {"perturbations.torque_limit[2]": 120.0, "arm.reflected_inertia[0]": 0.8}
FIXED = {"params.A5.tde_torque": "applied"}
METHODS = ("A1", "A3", "A5")
HORIZON = 2.0


def synthetic_spec(targets: dict, trials: int) -> str:
    lines = [
        'name = "synthetic"',
        f"trials = {trials}",
        "seed = 1",
        f"duration = {HORIZON}",
        "slice_refine = 2",
        "slice_passes = 1",
        "",
        "[fit]",
        'cases = ["sinusoidal"]',
        f"methods = {list(METHODS)!r}".replace("'", '"'),
        "",
        "[unknowns]",
        '"perturbations.torque_limit[2]" = {log = [50.0, 500.0]}',
        '"arm.reflected_inertia[0]" = {log = [0.2, 2.0]}',
        "",
        "[fixed]",
        '"params.A5.tde_torque" = "applied"',
    ]
    for method, metrics in targets.items():
        lines += ["", f"[targets.sinusoidal.{method}]", f"iae = {metrics['iae']!r}"]
    return "\n".join(lines) + "\n"


@pytest.mark.slow  # 75-120 s on 2 cores: the suite stays under 5 min (docs/testing.md)
def test_a_synthetic_calibration_recovers_its_known_values_within_its_spread(tmp_path, capsys):
    # The targets: this project's own metrics, on the faithful integrator, at known values.
    case = apply_overrides(PAPER_CASES["sinusoidal"], {"duration": HORIZON})
    targets = run_case(case, {**FIXED, **TRUTH}, METHODS)
    spec = tmp_path / "synthetic.toml"
    spec.write_text(synthetic_spec(targets, 30))
    out = tmp_path / "out"
    assert main(["calibrate", str(spec), "--out", str(out), "--jobs", "2"]) == 0
    summary = json.loads((out / "summary.json").read_text())
    for path, truth in TRUTH.items():
        u = summary["unknowns"][path]
        low, high = u["spread"]
        assert low <= truth <= high, (path, truth, u)
        assert low <= u["best"] <= high
        assert u["status"] != "unresolved", u
    limit = summary["unknowns"]["perturbations.torque_limit[2]"]
    assert limit["status"] == "identified" and limit["spread"][1] / limit["spread"][0] < 1.6
    # The fit is close on every cell, and the identified model is the file's.
    after = [c["after"] for c in summary["cells"]["fit"]]
    assert all(0.97 < r < 1.03 for r in after), after
    assert summary["objective"]["fit"]["after"] < 0.1 * summary["objective"]["fit"]["before"]
    model = tomllib.loads((out / "calibrated.toml").read_text())
    assert model["overrides"]["params.A5.tde_torque"] == "applied"
    assert model["overrides"]["perturbations.torque_limit[2]"] == pytest.approx(limit["best"])
    assert model["calibration"]["targets"] == "the spec's own [targets]"
    text = (out / "SUMMARY.md").read_text()
    assert "| `perturbations.torque_limit[2]` | [50, 500] log | none |" in text
    for name in ("ratios", "unknowns", "history"):
        assert (out / "figures" / f"{name}.png").stat().st_size > 10_000
    # Resumed with the same budget: no trial runs again, the answer stays.
    capsys.readouterr()
    assert main(["calibrate", str(spec), "--out", str(out), "--jobs", "1"]) == 0
    again = json.loads((out / "summary.json").read_text())
    assert again["trials_run"] == 0 and again["best_trial"] == summary["best_trial"]
    assert again["slices"] == summary["slices"] and 2 * 6 <= len(summary["slices"]) <= 2 * 10
    # Another spec on the same study is refused, naming what changed.
    spec.write_text(synthetic_spec(targets, 30).replace("[50.0, 500.0]", "[60.0, 500.0]"))
    assert main(["calibrate", str(spec), "--out", str(out)]) == 2
    assert "different spec (unknowns changed)" in capsys.readouterr().err


def test_the_objective_and_the_spread_by_hand():
    cells = (
        Cell("iae", "c", "A1", 0, 2.0, 1.0),
        Cell("iae", "c", "A1", 1, 1.0, 1.0),
        Cell("rmse", "c", "A1", 0, 1e-4, 0.1),
    )
    measured = {"c": {"A1": {"iae": [2.2, 0.8], "rmse": [3e-4, 0.0]}}}
    expected = (math.log(1.1) ** 2 + math.log(0.8) ** 2 + 0.1 * math.log(3.0) ** 2) / 2.1
    assert objective(cells, measured) == pytest.approx(expected, rel=1e-12)
    done = [(0, 0.04, {}), (1, 0.0441, {}), (2, 0.0484, {}), (3, 0.0485, {})]
    bound, near = near_best(done, 0.02)  # sqrt: 0.2, 0.21, 0.22, 0.2202
    assert bound == pytest.approx(0.22**2) and near == [0, 1, 2]
    u = Unknown("arm.mass_scale[2]", 0.5, 2.0, True)
    assert spread(u, 1.0, [0.9, 1.0, 1.2], 1.0).status == "identified"
    assert spread(u, 0.51, [0.505, 0.6], 1.0).status == "bounded above"
    assert spread(u, 1.9, [1.5, 1.99], 1.0).status == "bounded below"
    assert spread(u, 1.0, [0.55, 1.8], 1.0).status == "not identified"
    assert u.width(0.5, 1.0) == pytest.approx(0.5)


def test_element_limits_fill_the_other_joints_with_the_arms_effort_limits():
    case = PAPER_CASES["sinusoidal"]
    assert overrides(case, {"perturbations.torque_limit[2]": 90.0, "x": 1}) == {
        "x": 1,
        "perturbations.torque_limit": [1500.0, 1500.0, 90.0],
    }
    limited = apply_overrides(case, {"perturbations.torque_limit": [300.0]})
    assert overrides(limited, {"perturbations.torque_limit[0]": 90.0}) == {
        "perturbations.torque_limit": [90.0, 300.0, 300.0]
    }
    assert overrides(case, {"actuators.lag": 0.01, "arm.mass_scale[1]": 2.0}) == {
        "actuators.lag": [0.01] * 3,
        "arm.mass_scale[1]": 2.0,
    }
    assert overrides(case, {f"actuators.lag[{i}]": 0.01 * i + 0.01 for i in range(3)}) == {
        "actuators.lag": [0.01, 0.02, 0.03]
    }
    with pytest.raises(InputError, match=r"actuators.lag\[1\]: actuators.lag is empty"):
        overrides(case, {"actuators.lag[0]": 0.01})


BASE = '[fit]\ncases = ["sinusoidal"]\nmethods = ["A5"]\n'
UNKNOWN = '[unknowns]\n"arm.mass_scale[2]" = {log = [0.5, 2.0]}\n'


@pytest.mark.parametrize(
    "text, message",
    [
        (BASE + '[unknowns]\n"arm.mass_scal[2]" = [0.5, 2.0]\n', "unknown field 'arm.mass_scal'"),
        (
            BASE + '[unknowns]\n"params.A5.a" = [1.0, 10.0]\n',
            "'params.A5.a' is a controller gain of A5 (Table 1); calibrate never changes a gain",
        ),
        (BASE + '[unknowns]\n"params.A5.Hbar[2]" = [0.1, 0.3]\n', "is a controller gain of A5"),
        (
            BASE + UNKNOWN + '[fixed]\n"params.A5.j" = 0.002\n',
            "'params.A5.j' is a controller gain",
        ),
        (
            BASE + '[unknowns]\n"perturbations.tde_delay" = [0.001, 0.003]\n',
            "it sets A5's TDE delay j, a Table 1 parameter; "
            "calibrate never changes a controller gain",
        ),
        (
            BASE + '[unknowns]\n"params.A5.tde_torque" = [0.0, 1.0]\n',
            "a setting, not a number to fit",
        ),
        (
            BASE + '[unknowns]\n"arm.mass_scale[2]" = {log = [2.0, 0.5]}\n',
            "numbers with low < high",
        ),
        (
            BASE + '[unknowns]\n"arm.mass_scale[2]" = {log = [0.0, 2.0]}\n',
            "a log range needs low > 0",
        ),
        (
            BASE + '[unknowns]\n"arm.mass_scale[2]" = [-1.0, 2.0]\n',
            "arm.mass_scale[2] = -1.0: must be a positive number",
        ),
        (
            BASE + '[unknowns]\n"arm.mass_scale[2]" = {cubic = [1, 2]}\n',
            "expected {log = [low, high]}",
        ),
        (
            BASE + '[unknowns]\n"perturbations.torque_limit[5]" = [10.0, 20.0]\n',
            "perturbations.torque_limit[5]: the scenario 'sinusoidal' has 3 joints",
        ),
        (BASE + UNKNOWN + '[fixed]\n"arm.mass_scale[2]" = 1.0\n', "also in [fixed]"),
        (
            BASE + UNKNOWN + '[fixed]\n"params.A5.tde_torque" = "delivered"\n',
            "tde_torque = 'delivered' must be one of",
        ),
        (BASE, "unknowns: expected a table"),
        (UNKNOWN, "fit: missing"),
        ("trials = 0\n" + BASE + UNKNOWN, "trials = 0: expected a whole number >= 1"),
        ("duration = 3.0\n" + BASE + UNKNOWN, "the paper's tables are 15 s runs"),
        ("colour = 1\n" + BASE + UNKNOWN, "unknown field 'colour'"),
        (BASE.replace('"A5"', '"CTC"') + UNKNOWN, "no target iae of CTC on sinusoidal"),
        (
            BASE + UNKNOWN + '[validate]\ncases = ["sinusoidal"]\nmethods = ["A5"]\n',
            "every cell it names is fitted",
        ),
        (BASE + UNKNOWN + "[fit.extra]\n", "unknown field 'extra'"),
        (BASE + UNKNOWN + '[start]\n"arm.mass_scale[1]" = 1.0\n', "not one of the unknowns"),
        (BASE + UNKNOWN + '[start]\n"arm.mass_scale[2]" = 3.0\n', "must be a number in its range"),
        ("slice_points = 1\n" + BASE + UNKNOWN, "slice_points = 1: 0 (no slices) or at least 2"),
    ],
)
def test_bad_specs_are_named(tmp_path, capsys, text, message):
    spec = tmp_path / "spec.toml"
    spec.write_text(text)
    assert main(["calibrate", str(spec), "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err
    assert message in err and err.count("\n") == 1, err
    assert not (tmp_path / "o").exists()


MODEL = """[calibration]
spec = "by hand"
targets = "a test"

[overrides]
"perturbations.torque_limit[2]" = 100.0
"params.A5.tde_torque" = "applied"

[spread]
"perturbations.torque_limit[2]" = [90.0, 110.0]

[status]
"perturbations.torque_limit[2]" = "identified"
"""


def test_a_calibrated_models_values_reach_reproduces_runs_folder_and_report(tmp_path):
    """The pieces of `reproduce --model` on one run (the whole report: the slow test below,
    21 s): the run is simulated on the model's values, the folder is named after the
    model, and the report's model section names each value with its spread and status."""
    from fara_drake.cli.main import build_parser
    from fara_drake.cli.reproduce import reproduce_out
    from fara_drake.reproduce import load_reproduce_model
    from fara_drake.reproduce.report import model_section
    from fara_drake.reproduce.runs import RunSpec, execute

    (tmp_path / "mine.toml").write_text(MODEL)
    model = load_reproduce_model(str(tmp_path / "mine.toml"))
    run = execute(RunSpec("sinusoidal", "A5", "A5", duration=2.0, model=model), tmp_path)
    applied = read_timeseries(tmp_path / "runs" / "sinusoidal-A5" / "timeseries.csv")
    assert np.abs(applied["tau_applied3"]).max() == pytest.approx(100.0)  # the model ran
    assert run.record["params"]["tde_torque"] == "applied"
    args = build_parser().parse_args(["reproduce", "--model", str(tmp_path / "mine.toml")])
    assert reproduce_out(args) == str(Path("results") / "paper-mine")
    section = "\n".join(model_section(model))
    assert "| `perturbations.torque_limit[2]` | 100 | [90, 110] | identified |" in section
    assert "| `params.A5.tde_torque` | applied | fixed setting |" in section


@pytest.mark.slow  # 21 s on 2 cores; the test above checks its pieces on one run
def test_reproduce_on_a_calibrated_model_writes_its_own_report_naming_the_values(
    tmp_path, monkeypatch
):
    monkeypatch.chdir(tmp_path)
    (tmp_path / "mine.toml").write_text(MODEL)
    assert (
        main(["reproduce", "--quick", "--model", "mine.toml", "--no-recordings", "--jobs", "2"])
        == 0
    )
    out = tmp_path / "results" / "paper-mine"
    assert not (tmp_path / "results" / "paper").exists()  # the plain reproduction's folder
    report = (out / "REPORT.md").read_text()
    assert "on the calibrated model 'mine.toml'" in report
    assert "| `perturbations.torque_limit[2]` | 100 | [90, 110] | identified |" in report
    assert "| `params.A5.tde_torque` | applied | fixed setting |" in report
    assert "tde_torque = applied" in report and "Actuator limits 1500, 1500, 100 N m" in report
    a5 = json.loads((out / "runs" / "sinusoidal-A5" / "metrics.json").read_text())
    applied = read_timeseries(out / "runs" / "sinusoidal-A5" / "timeseries.csv")["tau_applied3"]
    assert np.abs(applied).max() == pytest.approx(100.0)  # the model was run
    assert a5["params"]["tde_torque"] == "applied"


@pytest.mark.parametrize(
    "text, message",
    [
        ('[overrides]\n"params.A1.C0" = 3.0\n', "is a controller gain of A1"),
        ('[overrides]\n"arm.mass_scale[7]" = 3.0\n', "arm.mass_scale has 3 elements"),
        ("colour = 1\n", "unknown field 'colour' (known: calibration, overrides, spread, status)"),
        ("[calibration]\n", "overrides: missing"),
        (
            '[overrides]\n"arm.mass_scale[2]" = 1.0\n[spread]\nx = 3\n',
            "spread.x = 3: expected a list of numbers",
        ),
    ],
)
def test_a_bad_model_file_is_named(tmp_path, capsys, text, message):
    (tmp_path / "bad.toml").write_text(text)
    assert (
        main(
            [
                "reproduce",
                "--quick",
                "--model",
                str(tmp_path / "bad.toml"),
                "--out",
                str(tmp_path / "o"),
            ]
        )
        == 2
    )
    err = capsys.readouterr().err
    assert message in err and err.count("\n") == 1, err
    assert main(["reproduce", "--model", "nonesuch", "--out", str(tmp_path / "o")]) == 2
    assert (
        "--model 'nonesuch': not representative, calibrated and no such file"
        in capsys.readouterr().err
    )


SHIPPED = Path(__file__).resolve().parents[2] / "scenarios" / "calibrate" / "calibrated.toml"


def test_the_shipped_calibrated_model_loads_on_both_cases():
    from fara_drake.optimize.calibrate.model import model_path

    assert model_path("calibrated").name == "calibrated.toml"
    model = load_model(str(SHIPPED), tuple(PAPER_CASES.values()))
    assert model.values and model.info["targets"] == "the paper's Tables 2-5"
    for path in model.values:
        assert not path.startswith("params.") or path == "params.A5.tde_torque"
    for path, (low, high) in model.spread.items():
        assert low <= model.values[path] <= high


@pytest.mark.slow
def test_the_shipped_model_puts_every_iae_cell_of_tables_3_and_5_in_band():
    """docs/calibrate.md's claim: 30 of 30 IAE cells within 0.9-1.1x (15 s runs)."""
    from fara_drake.paper.values import PAPER_IAE
    from fara_drake.sim import metrics
    from fara_drake.sim.simulation import simulate

    model = load_model(str(SHIPPED), tuple(PAPER_CASES.values()))
    ratios = []
    for case, scenario in PAPER_CASES.items():
        for method, paper in PAPER_IAE[case].items():
            iae = metrics.compute(simulate(model.apply(scenario), method)).iae
            ratios += [a / b for a, b in zip(iae, paper)]
    assert len(ratios) == 30 and all(0.9 <= r <= 1.1 for r in ratios), ratios


def test_a_slice_bisects_where_it_leaves_the_bound_on_each_side():
    from fara_drake.optimize.calibrate.run import crossings

    u = Unknown("x", 1.0, 16.0, True)
    points = [
        ("x", 1.0, 9.0),
        ("x", 2.0, 0.5),
        ("x", 8.0, 0.05),
        ("x", 16.0, 0.05),
        ("y", 3.0, 0.0),
    ]
    # best at 4 (0.01); within the bound 0.1: 8 and 16 (joined), not 2: one bracket, [2, 4].
    assert crossings(u, 4.0, 0.01, points, 0.1) == [pytest.approx(math.sqrt(8.0))]
    lin = Unknown("x", 0.0, 10.0, False)
    assert crossings(lin, 4.0, 0.01, [("x", 0.0, 1.0), ("x", 10.0, None)], 0.1) == [2.0, 7.0]


def test_fit_and_validate_as_arrays_of_tables_unite_their_cells(tmp_path):
    """[[fit]] tables: every method on Case 1 and A5 on Case 2 (blind.toml's split)."""
    from fara_drake.optimize.calibrate.spec import load_spec

    spec = tmp_path / "spec.toml"
    spec.write_text(
        '[[fit]]\ncases = ["exponential"]\n'
        '[[fit]]\ncases = ["sinusoidal"]\nmethods = ["A5", "A1"]\n'
        '[[fit]]\ncases = ["sinusoidal"]\nmethods = ["A5"]\n'
        '[validate]\ncases = ["sinusoidal"]\n' + UNKNOWN
    )
    s = load_spec(spec)
    assert len(s.fit) == 15 + 6  # A5 on Case 2 named twice, counted once
    assert s.methods(s.fit, "sinusoidal") == ["A5", "A1"]
    assert {c.method for c in s.validate} == {"A2", "A3", "A4"} and len(s.validate) == 9
    assert not {c.key for c in s.fit} & {c.key for c in s.validate}
    spec.write_text('[[fit]]\ncases = ["exponential"]\n[[fit]]\nmethods = ["A5"]\n' + UNKNOWN)
    with pytest.raises(CalibrateError, match=r"fit\[1\]\.cases: missing"):
        load_spec(spec)


def test_the_blind_spec_fits_case_1_and_a5s_case_2_and_holds_out_the_rest():
    """docs/calibrate.md 2b: the split written before the run."""
    from fara_drake.optimize.calibrate.spec import load_spec

    spec = load_spec(SHIPPED.parent / "blind.toml")
    assert sorted({(c.case, c.method) for c in spec.validate}) == [
        ("sinusoidal", m) for m in ("A1", "A2", "A3", "A4")
    ]
    assert len(spec.fit) == 18 and spec.methods(spec.fit, "sinusoidal") == ["A5"]
    shipped = load_spec(SHIPPED.parent / "paper-no-mass.toml")
    assert [u.path for u in spec.unknowns] == [u.path for u in shipped.unknowns]


@pytest.mark.slow
def test_the_blind_calibration_puts_its_held_out_cells_in_band():
    """docs/calibrate.md 2b: A1-A4's Case 2 IAE within 0.9-1.1x on docs/calibrate/blind/."""
    from fara_drake.paper.values import PAPER_IAE
    from fara_drake.sim import metrics
    from fara_drake.sim.simulation import simulate

    blind = SHIPPED.parent.parent.parent / "docs" / "calibrate" / "blind" / "calibrated.toml"
    model = load_model(str(blind), tuple(PAPER_CASES.values()))
    case = PAPER_CASES["sinusoidal"]
    ratios = [
        a / b
        for m in ("A1", "A2", "A3", "A4")
        for a, b in zip(
            metrics.compute(simulate(model.apply(case), m)).iae, PAPER_IAE["sinusoidal"][m]
        )
    ]
    assert len(ratios) == 12 and all(0.9 <= r <= 1.1 for r in ratios), ratios


def test_the_trials_integration_moves_iae_by_well_under_one_percent():
    """docs/integration.md, "The trials' setting": calibration trials rank on IAE at RK5,
    1 ms; on its worst paper run (A1, Case 1) IAE moves 0.17 % from the faithful run."""
    from fara_drake.optimize.tune.trial import fast
    from fara_drake.sim import metrics
    from fara_drake.sim.simulation import simulate

    case = PAPER_CASES["exponential"]
    faithful = np.asarray(metrics.compute(simulate(case, "A1")).iae)
    trial = np.asarray(metrics.compute(simulate(fast(case), "A1")).iae)
    assert fast(case).simulator.integration_scheme == "runge_kutta5"
    assert 1e-4 < np.max(np.abs(trial / faithful - 1)) < 5e-3  # different, and close
