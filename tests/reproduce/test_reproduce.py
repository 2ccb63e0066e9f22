"""`fara-drake reproduce --quick` end to end: the tree, and numbers that agree everywhere."""

import csv
import json
import re
from pathlib import Path

import numpy as np
import pytest

from fara_drake.cli.main import main
from fara_drake.config.scenario import load_scenario
from fara_drake.output.plotting import save
from fara_drake.reproduce import figures, reproduce
from fara_drake.reproduce.report import markdown, write_tables
from fara_drake.reproduce.runs import RunResult, RunSpec
from fara_drake.sim import metrics as metrics_lib
from fara_drake.sim.simulation import simulate

# The reproduce fixture runs once per worker: keep its users on one (make test).
pytestmark = pytest.mark.xdist_group("reproduce")

TABLES = {
    2: ("rmse", "exponential"),
    3: ("iae", "exponential"),
    4: ("rmse", "sinusoidal"),
    5: ("iae", "sinusoidal"),
}


@pytest.fixture(scope="module")
def quick(tmp_path_factory):
    out = tmp_path_factory.mktemp("reproduce") / "results"
    (out / "studies").mkdir(parents=True)
    (out / "studies" / "keep.txt").write_text("a study's results")
    assert main(["reproduce", "--quick", "--out", str(out), "--jobs", "2"]) == 0
    return out


def metrics_of(out, name):
    return json.loads((out / "runs" / name / "metrics.json").read_text())


def test_the_whole_tree_is_there(quick):
    report = (quick / "REPORT.md").read_text()
    assert "Quick run" in report
    runs = sorted(p.name for p in (quick / "runs").iterdir())
    assert len(runs) == 12 and "sinusoidal-A4-as-printed" in runs
    for run in runs:
        assert (quick / "runs" / run / "timeseries.csv").stat().st_size > 0
    figures = sorted(p.name for p in (quick / "figures").glob("*.png"))
    numbers = sorted(int(re.match(r"fig(\d+)_", f).group(1)) for f in figures)
    assert numbers == [1] + list(range(4, 16))
    for name in figures:  # every figure is embedded in the report
        assert f"](figures/{name})" in report
    for case in ("exponential", "sinusoidal"):
        html = quick / "recordings" / f"{case}-A5.html"
        assert 0 < html.stat().st_size < 10e6
    assert not list(quick.parent.glob(".results.*"))  # no staging left behind
    assert not list(quick.glob(".*old*"))
    assert (quick / "studies" / "keep.txt").read_text() == "a study's results"  # not ours


def report_rows(report, table):
    """{method: [joint1, joint2, joint3]} of 'Table N' in REPORT.md."""
    section = re.split(r"\n##", report.split(f"### Table {table}:")[1])[0]
    rows = {}
    for line in section.splitlines():
        cells = [c.strip() for c in line.strip("|").split("|")]
        if len(cells) == 10 and cells[0] not in ("method", "---"):
            rows[cells[0]] = [float(cells[i]) for i in (1, 4, 7)]
    return rows


@pytest.mark.parametrize("table", TABLES)
def test_report_and_csv_numbers_are_the_runs_numbers(quick, table):
    key, case = TABLES[table]
    report = (quick / "REPORT.md").read_text()
    md = report_rows(report, table)
    with open(quick / "tables" / f"table{table}_{key}_{case}.csv") as f:
        csv_rows = {row["method"]: row for row in csv.DictReader(f)}
    assert set(md) == set(csv_rows) == {"A1", "A2", "A3", "A4", "A5", "A4-as-printed"}
    for method in md:
        measured = metrics_of(quick, f"{case}-{method}")[key]
        np.testing.assert_allclose(md[method], measured, rtol=6e-5)
        np.testing.assert_allclose(
            [float(csv_rows[method][f"measured{i}"]) for i in (1, 2, 3)], measured, rtol=1e-15
        )


def test_convergence_and_effort_tables_match_the_runs(quick):
    for case in ("exponential", "sinusoidal"):
        with open(quick / "tables" / f"chattering_peak_{case}.csv") as f:
            for row in csv.DictReader(f):
                m = metrics_of(quick, f"{case}-{row['method']}")
                np.testing.assert_allclose(
                    [float(row[f"peak{i}"]) for i in (1, 2, 3)], m["max_abs_torque"], rtol=1e-15
                )
                np.testing.assert_allclose(
                    [float(row[f"chattering{i}"]) for i in (1, 2, 3)], m["chattering"], rtol=1e-15
                )


def test_figure1_settling_times_are_below_the_bounds_and_t1_is_first(quick):
    with open(quick / "tables" / "figure1_settling.csv") as f:
        rows = list(csv.DictReader(f))
    assert len(rows) >= 5
    for row in rows:
        times = {k: float(row[f"{k}_s"]) for k in ("L1", "L2", "T1")}
        for k, t in times.items():
            assert t < float(row[f"{k}_bound_s"]), (row["r0"], k)
        assert min(times, key=times.get) == "T1", row


def test_a_failed_reproduce_leaves_nothing_behind(tmp_path, monkeypatch):
    import fara_drake.reproduce as rep

    def broken(*args, **kwargs):
        raise RuntimeError("figure failed")

    monkeypatch.setattr(rep, "record", broken)
    monkeypatch.setattr(
        rep,
        "paper_specs",
        lambda quick, model=None: [RunSpec("exponential", "A5", "A5", duration=2.0)],
    )
    out = tmp_path / "results"
    with pytest.raises(RuntimeError, match="figure failed"):
        reproduce(out, quick=True, jobs=1, progress=lambda m: None, recordings=True)
    assert list(tmp_path.iterdir()) == []


@pytest.fixture(scope="module")
def six_joint_results():
    """A1 and A5 on the six-joint arm (2 s), as reproduce's runs."""
    scenario = load_scenario(
        Path(__file__).resolve().parents[2] / "scenarios" / "fara_at2_6dof.toml"
    ).replace(duration=2.0)
    results = {}
    for method in ("A1", "A5"):
        trajectory = simulate(scenario, method)
        spec = RunSpec(scenario.name, method, method)
        results[spec.name] = RunResult(spec, trajectory, metrics_lib.compute(trajectory), {}, 0.0)
    return results


def test_tables_and_report_have_a_column_per_joint_of_the_arm(six_joint_results):
    files = {}
    fig1 = figures.figure1_data(r0s=(1.0,))
    write_tables(six_joint_results, fig1, files.__setitem__)
    rows = list(csv.reader(files["tables/convergence_fara_at2_6dof.csv"].splitlines()))
    assert rows[0] == ["method"] + [f"joint{i}_s" for i in range(1, 7)]
    a5 = six_joint_results["fara_at2_6dof-A5"].metrics
    np.testing.assert_allclose([float(x) for x in rows[2][1:]], a5.convergence_time, rtol=1e-15)
    effort = list(csv.reader(files["tables/chattering_peak_fara_at2_6dof.csv"].splitlines()))
    assert len(effort[0]) == 1 + 3 * 6 and effort[0][-1] == "peak_time6"
    bounds = list(csv.reader(files["tables/a5_bounds.csv"].splitlines()))
    assert [r[0] for r in bounds[1:]] == ["1", "2", "3", "4", "5", "6", "T_max_eq44"]
    rmse = list(csv.reader(files["tables/rmse_fara_at2_6dof.csv"].splitlines()))
    assert rmse[0][1:7] == [f"measured{i}" for i in range(1, 7)] and rmse[1][7:] == [""] * 12
    context = {
        "quick": True,
        "jobs": 1,
        "cpus": 1,
        "versions": "",
        "figures": [],
        "recordings": [],
        "wall": 0.0,
    }
    report = markdown(six_joint_results, fig1, context)
    assert "| method | joint 1 | joint 2 | joint 3 | joint 4 | joint 5 | joint 6 | below" in report
    assert "the paper has no values for 6 joints" in report


def test_figures_draw_every_joint_of_the_arm(six_joint_results, tmp_path):
    runs = {r.spec.label: r for r in six_joint_results.values()}  # as draw_figure passes them
    tracking = figures.tracking(runs, "fara_at2_6dof", 4)
    torques = figures.torques(runs, "fara_at2_6dof", 9)
    for fig in (tracking, torques):
        panels = [ax for ax in fig.axes if ax.get_ylabel()]
        assert len(panels) == 6
    bars = figures.rmse_iae_bars(runs, "fara_at2_6dof", {}, {}, 8)
    assert [t.get_text() for t in bars.axes[0].get_xticklabels()] == [
        f"joint {i}" for i in range(1, 7)
    ]
    error = figures.tracking_error(runs, "fara_at2_6dof", 5, 7)
    assert error.axes[0].get_ylabel() == "e6 (rad)"
    path = save(torques, tmp_path / "torques.png")
    assert path.read_bytes()[:4] == b"\x89PNG"
