"""Sweeps end to end: local and Dask give the same table, failures are recorded and the
sweep goes on, and an interrupted sweep resumes without redoing finished points."""

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from fara_drake.cli.main import main
from fara_drake.studies.sweep import apply_point, load_spec, points, read_table

SPEC = """
name = "test"
base = "sinusoidal"
methods = ["A1", "A5"]
duration = 1.6

[[axis]]
name = "perturbations.noise_q"
values = [0.0, 1e-4]

[[axis]]
name = "disturbance.scale"
values = [1.0, 2.0]
"""


# One axis on the sinusoidal case (3 joints), in 1.6 s runs.
AXIS = (
    'base = "sinusoidal"\nmethods = {methods}\nduration = 1.6\n'
    '[[axis]]\nname = "{name}"\nvalues = {values}\n'
)


def write_spec(folder: Path, text=SPEC) -> Path:
    path = folder / "spec.toml"
    path.write_text(text)
    return path


def comparable(rows):
    return [{k: v for k, v in r.items() if k != "wall"} for r in rows]


def test_a_dask_cluster_gives_the_same_table_as_local_cores(tmp_path):
    distributed = pytest.importorskip("dask.distributed")
    spec = write_spec(tmp_path)
    assert len(points(load_spec(spec))) == 8
    assert main(["sweep", str(spec), "--out", str(tmp_path / "local"), "--jobs", "2"]) == 0
    with distributed.LocalCluster(
        n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None
    ) as cluster:
        assert (
            main(
                [
                    "sweep",
                    str(spec),
                    "--out",
                    str(tmp_path / "dask"),
                    "--scheduler",
                    cluster.scheduler_address,
                ]
            )
            == 0
        )
    local = read_table(tmp_path / "local" / "results.csv")
    dask = read_table(tmp_path / "dask" / "results.csv")
    assert len(local) == 8 and all(r["status"] == "ok" for r in local)
    assert comparable(dask) == comparable(local)
    assert (tmp_path / "local" / "plots" / "perturbations_noise_q.png").is_file()


def test_an_impossible_point_is_recorded_and_the_others_complete(tmp_path, capsys):
    spec = write_spec(
        tmp_path,
        SPEC.replace(
            'name = "disturbance.scale"\nvalues = [1.0, 2.0]',
            'name = "params.lambda"\nvalues = [1.25, 0.5]',
        ).replace('["A1", "A5"]', '["A5"]'),
    )
    assert main(["sweep", str(spec), "--out", str(tmp_path / "out"), "--jobs", "2"]) == 0
    rows = read_table(tmp_path / "out" / "results.csv")
    bad = [r for r in rows if r["params.lambda"] == 0.5]
    good = [r for r in rows if r["params.lambda"] == 1.25]
    assert len(bad) == 2 and all(r["status"] == "error" for r in bad)
    assert all("A5: parameter lambda = 0.5 is out of range" in r["error"] for r in bad)
    assert len(good) == 2 and all(r["status"] == "ok" and r["rmse1"] > 0 for r in good)
    assert "4 points (2 failed or diverged)" in capsys.readouterr().out


def test_an_interrupted_sweep_resumes_without_redoing_finished_points(tmp_path):
    spec = write_spec(tmp_path)
    out = tmp_path / "out"
    command = [
        sys.executable,
        "-m",
        "fara_drake.cli",
        "sweep",
        str(spec),
        "--out",
        str(out),
        "--jobs",
        "1",
    ]
    first = subprocess.Popen(
        command, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, start_new_session=True
    )
    deadline = time.time() + 120
    while len(list((out / "points").glob("*.json"))) < 3 and time.time() < deadline:
        time.sleep(0.1)
    os.killpg(first.pid, signal.SIGKILL)
    first.wait()
    finished = {p.name: p.stat().st_mtime_ns for p in (out / "points").glob("*.json")}
    assert 3 <= len(finished) < 8 and not (out / "results.csv").exists()
    second = subprocess.run(command, capture_output=True, text=True, timeout=300)
    assert second.returncode == 0, second.stderr
    assert f"8 points, {len(finished)} already done, {8 - len(finished)} to run" in second.stdout
    for name, mtime in finished.items():
        assert (out / "points" / name).stat().st_mtime_ns == mtime  # not recomputed
    rows = read_table(out / "results.csv")
    assert len(rows) == 8 and all(r["status"] == "ok" for r in rows)


@pytest.mark.parametrize(
    "text, message",
    [
        ('base = "sinusoidal"\nmethods = ["A9"]\n', "methods: controller = 'A9'"),
        ('base = "sinusoidal"\nspeed = 1\n', "unknown field 'speed'"),
        ('base = "sinusoidal"\n[[axis]]\nname = "x"\n', "give either values or range"),
        (
            'base = "sinusoidal"\n[[axis]]\nname = "x"\nrange = [0, 1]\n',
            "random axes need samples",
        ),
        (
            'base = "sinusoidal"\n[[axis]]\nname = "perturbation.noise_q"\nvalues = [0.0]\n',
            "axis 'perturbation.noise_q'",
        ),
        (
            'base = "sinusoidal"\nmethods = ["A1"]\n[[axis]]\nname = "params.a"\nvalues = [1.0]\n',
            "'a' is a parameter of none of the methods A1",
        ),
        (
            'base = "sinusoidal"\n[[axis]]\nname = "initial_error[3]"\nvalues = [0.1]\n',
            "the scenario has 3 joints",
        ),
        (
            'base = "sinusoidal"\n[[axis]]\nname = "disturbance.scale"\nvalues = 5\n',
            "must be a non-empty list",
        ),
        ('base = "sinusoidal"\nmethods = ["A1", "A1"]\n', "some points repeat"),
        ('base = "sinusoidal"\nseed = "x"\n', "seed = 'x'"),
        # Values no point can run with: refused at load, naming the axis, value and rule.
        (
            AXIS.format(methods='["A5"]', name="params.Hbar", values="[[0.4, 0.8]]"),
            "axis 'params.Hbar', value [0.4, 0.8]: A5: parameter Hbar = (0.4, 0.8) has 2 "
            "values; the arm has 3 joints",
        ),
        (
            AXIS.format(methods='["A5"]', name="duration", values="[2.0, 1.0]"),
            "axis 'duration', value 1.0: duration = 1: the RMSE window starts at 1.5 s",
        ),
        (
            AXIS.format(methods='["A1", "A5"]', name="control_period", values="[0.05]"),
            "axis 'control_period', value 0.05: A5: parameter j = 0.001 must be a whole "
            "number of control periods (0.05 s)",
        ),
        # The per-method form names a method of the sweep and one of its parameters.
        (
            AXIS.format(methods='["A4"]', name="params.A5.a", values="[1.5]"),
            "axis 'params.A5.a': 'A5' is not one of the sweep's methods (A4)",
        ),
        (
            AXIS.format(methods='["A5"]', name="params.A5.speed", values="[1.5]"),
            "axis 'params.A5.speed': 'speed' is not a parameter of A5",
        ),
        (
            AXIS.format(methods='["A5"]', name="params.A5.lambda", values="[0.5, 1.25]"),
            "axis 'params.A5.lambda': A5: parameter lambda = 0.5 is out of range",
        ),
    ],
)
def test_bad_specs_are_named(tmp_path, text, message, capsys):
    spec = write_spec(tmp_path, text)
    assert main(["sweep", str(spec), "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err
    assert message in err and err.count("\n") == 1, err


def test_a_per_method_parameter_axis_applies_to_that_method_only(tmp_path):
    """`params.A5.a` is the path a scenario file and `--set` use (README): it loads, and
    changes A5's points, not A5R's (which would otherwise inherit A5's table)."""
    text = AXIS.format(methods='["A5", "A5R"]', name="params.A5.a", values="[1.25, 1.5]")
    spec = load_spec(write_spec(tmp_path, text))
    scenarios = {(p.method, p.values[0][1]): apply_point(spec.base, p) for p in points(spec)}
    assert len(scenarios) == 4
    assert scenarios["A5", 1.25].params_for("A5").a == 1.25
    assert scenarios["A5", 1.5].params_for("A5").a == 1.5
    table1 = spec.base.params_for("A5R").a
    assert {scenarios["A5R", v].params_for("A5R").a for v in (1.25, 1.5)} == {table1}
    indexed = AXIS.format(methods='["A5"]', name="params.A5.Hbar[0]", values="[0.3]")
    (point,) = points(load_spec(write_spec(tmp_path, indexed)))
    assert apply_point(spec.base, point).params_for("A5").Hbar[0] == 0.3


def test_sweep_and_study_cases_resolve_names_as_run_does(tmp_path, monkeypatch):
    """`--case fara_at2_6dof` (a shipped scenario's name), a sweep spec's `base` and a tuning
    spec's `train` of that name, the spec in another folder than the working one: the
    shipped six-joint scenario, as `run --case` reads it; a file of that name in the working
    folder wins."""
    from fara_drake.optimize.tune.spec import load_spec as load_tune_spec
    from fara_drake.studies.on_case import study_specs

    specs, work = tmp_path / "specs", tmp_path / "work"
    specs.mkdir(), work.mkdir()
    spec = write_spec(specs, AXIS.format(methods='["A4"]', name="q0[0]", values="[0.1]"))
    monkeypatch.chdir(work)
    assert load_spec(spec, base="fara_at2_6dof").base.num_joints == 6
    assert study_specs("noise", "fara_at2_6dof")[0].base.num_joints == 6
    spec.write_text(spec.read_text().replace("sinusoidal", "fara_at2_6dof"))
    assert load_spec(spec).base.num_joints == 6
    tune = specs / "tune.toml"
    tune.write_text(
        'methods = ["A4"]\ntrials = 2\ntrain = ["fara_at2_6dof"]\n'
        'validate = ["sinusoidal"]\nduration = 2.0\n'
    )
    assert [s.num_joints for s in load_tune_spec(tune).train] == [6]
    (work / "fara_at2_6dof").write_text('base = "exponential"\nname = "mine"\n')
    assert load_spec(spec, base="fara_at2_6dof").base.name == "mine"


def test_a_changed_base_scenario_is_not_resumed_from_old_points(tmp_path, capsys):
    one_point = (
        SPEC.replace("values = [0.0, 1e-4]", "values = [0.0]")
        .replace("values = [1.0, 2.0]", "values = [1.0]")
        .replace('["A1", "A5"]', '["A5"]')
    )
    out = str(tmp_path / "out")
    assert main(["sweep", str(write_spec(tmp_path, one_point)), "--out", out]) == 0
    longer = one_point.replace("duration = 1.6", "duration = 1.8")
    assert main(["sweep", str(write_spec(tmp_path, longer)), "--out", out]) == 0
    said = capsys.readouterr()
    said = said.out + said.err
    assert "1 points, 0 already done, 1 to run" in said
    # the counter counts this spec's points, not the old spec's left in points/
    assert "[1/1] A5" in said and "[2/1]" not in said and "ETA -" not in said, said


PD_GAIN = """
import sys
sys.path.insert(0, {repo!r})
from examples.pd_gravity import PDGravity, PDGravityParams
KP = {kp}
def make(*, num_joints, period, nominal):
    return PDGravity(PDGravityParams(kp=KP, kd=40.0), nominal, period)
"""


def test_an_edited_controller_file_is_not_resumed_from_old_points(tmp_path):
    """Issue 18: a sweep resumed after its plugin's file was edited kept the old code's
    `ok` row; the file's digest is part of each point's id, so the point runs again (kp
    400 is stable, kp 4000 diverges at t = 0.0110 s) and results.csv holds only the new.
    The first sweep runs here, the second in a new process (this one keeps the module it
    loaded, as any process does)."""
    repo, ctl, out = str(Path(__file__).resolve().parents[2]), tmp_path / "pd.py", tmp_path / "o"
    spec = write_spec(
        tmp_path,
        f'methods = ["{ctl}:make"]\nduration = 1.6\n'
        '[[axis]]\nname = "perturbations.noise_q"\nvalues = [0.0]\n',
    )
    ctl.write_text(PD_GAIN.format(repo=repo, kp=400.0))
    assert main(["sweep", str(spec), "--out", str(out), "--jobs", "1"]) == 0
    assert [r["status"] for r in read_table(out / "results.csv")] == ["ok"]
    ctl.write_text(PD_GAIN.format(repo=repo, kp=4000.0))
    done = subprocess.run(
        [sys.executable, "-m", "fara_drake.cli", "sweep", str(spec), "--out", str(out)]
        + ["--jobs", "1"],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert done.returncode == 0, done.stderr
    assert "1 points, 0 already done, 1 to run" in done.stdout + done.stderr
    rows = read_table(out / "results.csv")
    assert [r["status"] for r in rows] == ["diverged"], rows
    assert "t = 0.0110 s" in rows[0]["error"], rows[0]["error"]
