"""Faults and hostile input of issue 18 (part of section 2): a tune resumed from another
spec, a segfaulting or hanging trial, two tunings on one storage, an unreachable
scheduler, a database that is not an Optuna storage, hanging controllers in run and
sweep, a huge sensor delay, a huge grid, a FIFO for a spec, a YAML alias bomb.

Controllers that hang or crash are tiny plugins written into tmp_path (the plugin
contract of tests/test_plugins.py); commands that could block run as real subprocesses
with a timeout of their own, so a regression fails here instead of hanging the suite."""

from __future__ import annotations

import json
import os
import signal
import sqlite3
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import optuna
import pytest

from fara_drake.cli import main
from fara_drake.errors import InputError

PLUGIN = """
from dataclasses import dataclass
import numpy as np
from pydrake.systems.framework import LeafSystem
from fara_drake.controllers.params import ControllerParams, param
{top}

@dataclass(frozen=True)
class P(ControllerParams):
    method = "HOSTILE"
    kp: float | tuple = param(400.0)


class Law(LeafSystem):
    def __init__(self, n, period):
        super().__init__()
        self._n = n
        self._state = self.DeclareVectorInputPort("state", 2 * n)
        self._reference = self.DeclareVectorInputPort("reference", 3 * n)
        self._tau = self.DeclareDiscreteState(n)
        self.DeclareStateOutputPort("torque", self._tau)
        self.DeclarePeriodicDiscreteUpdateEvent(period, 0.0, self._update)

    def _update(self, context, discrete_state):
        {law}
        n = self._n
        x = self._state.Eval(context)
        discrete_state.get_mutable_vector(self._tau).SetFromVector(-10.0 * x[n:])


def make_controller(*, num_joints, period, nominal, params):
    {factory}
    return Law(num_joints, period)


make_controller.params = P
"""

SEGFAULT = "import ctypes; ctypes.string_at(0)"
HANG = "import time; time.sleep(1000)"
SPIN = "while True: pass"


def plugin(folder: Path, top="", law="pass", factory="pass", name="ctl") -> str:
    """A plugin controller file in `folder`; returns its `file.py:make_controller` name."""
    path = folder / f"{name}.py"
    path.write_text(PLUGIN.format(top=top, law=law, factory=factory))
    return f"{path}:make_controller"


def cli(*args, timeout=120, cwd=None):
    """`fara-drake ARGS` in a subprocess: (exit status, stdout, stderr, wall seconds)."""
    start = time.perf_counter()
    done = subprocess.run(
        [sys.executable, "-m", "fara_drake.cli", *map(str, args)],
        capture_output=True,
        text=True,
        timeout=timeout,
        cwd=cwd,
    )
    return done.returncode, done.stdout, done.stderr, time.perf_counter() - start


def tune_spec(folder: Path, methods, trials=2, extra="") -> Path:
    path = folder / "tune.toml"
    listed = ", ".join(json.dumps(m) for m in methods)
    path.write_text(
        f'name = "h"\nmethods = [{listed}]\ntrials = {trials}\n'
        f"duration = 1.6\nprune_at = []\n{extra}"
    )
    return path


def one_line(err: str) -> bool:
    return err.count("\n") == 1 and len(err) < 1200


# --- wrong results: a resume may change only the budget -----------------------------------


def test_a_resume_with_another_seed_or_train_content_is_refused_naming_it(tmp_path, capsys):
    from fara_drake.optimize.tune.run import _MethodState, default_storage, load_spec

    case = tmp_path / "case.toml"
    case.write_text('base = "exponential"\nname = "mine"\n')
    spec = tmp_path / "tune.toml"
    spec.write_text('methods = ["A1"]\ntrials = 3\ntrain = ["case.toml"]\nduration = 2.0\n')
    storage = default_storage(tmp_path)
    _MethodState.open(load_spec(spec), "A1", storage)
    _MethodState.open(load_spec(spec), "A1", storage)  # the same spec resumes
    spec.write_text(spec.read_text().replace("trials = 3", "trials = 9"))
    _MethodState.open(load_spec(spec), "A1", storage)  # so does another budget
    spec.write_text(spec.read_text() + "seed = 1\n")
    with pytest.raises(InputError, match=r"different spec \(seed changed\)"):
        _MethodState.open(load_spec(spec), "A1", storage)
    spec.write_text(spec.read_text().replace("seed = 1\n", ""))
    case.write_text(case.read_text() + "[disturbance]\nscale = 2.0\n")
    with pytest.raises(InputError, match=r"different spec \(train_content changed\)"):
        _MethodState.open(load_spec(spec), "A1", storage)


def test_a_resume_after_the_controller_file_was_edited_is_refused_naming_it(tmp_path):
    """Issue 18: a tune resumed after its plugin's file was edited mixed two laws in one
    study; the file's digest is in the study's fingerprint (spec_checks.code_fingerprint)."""
    from fara_drake.optimize.tune.run import _MethodState, default_storage, load_spec

    ctl = plugin(tmp_path)
    spec = tune_spec(tmp_path, [ctl], extra='train = ["exponential"]\n')
    storage = default_storage(tmp_path / "out")
    (tmp_path / "out").mkdir()
    _MethodState.open(load_spec(spec), ctl, storage)  # the study, with the file's digest
    path = Path(ctl.rpartition(":")[0])
    path.write_text(path.read_text().replace("-10.0 * x[n:]", "-20.0 * x[n:]"))
    status, _, err, _ = cli("tune", spec, "--out", tmp_path / "out", "--jobs", "1", timeout=60)
    assert status == 2 and one_line(err), (status, err)
    assert f"(the file of {ctl} changed)" in err, err


# --- faults --------------------------------------------------------------------------------


def test_a_segfaulting_trial_is_a_failed_penalised_trial(tmp_path):
    ctl = plugin(tmp_path, law=SEGFAULT)
    out = tmp_path / "out"
    status, _, err, _ = cli(
        "tune", tune_spec(tmp_path, [ctl]), "--out", out, "--jobs", "1", timeout=120
    )
    assert status == 0, err
    study = optuna.load_study(study_name=f"h-{ctl}", storage=f"sqlite:///{out / 'study.db'}")
    trials = study.get_trials()
    assert len(trials) == 2 and all(t.state.name == "COMPLETE" for t in trials)
    assert all(
        t.values == [float("inf")] and "SIGSEGV" in t.user_attrs["failure"] for t in trials
    ), [t.user_attrs for t in trials]


def test_two_tunings_on_one_storage_the_second_is_refused_in_one_line(tmp_path, capsys):
    ctl = plugin(tmp_path, factory="import time; time.sleep(1.5)")  # per build: trial, validation
    spec, out = tune_spec(tmp_path, [ctl], trials=1), tmp_path / "out"
    first = subprocess.Popen(
        [
            sys.executable,
            "-m",
            "fara_drake.cli",
            "tune",
            str(spec),
            "--out",
            str(out),
            "--jobs",
            "1",
        ],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    try:
        db, deadline = out / "study.db", time.time() + 150  # a loaded machine starts slowly
        while time.time() < deadline and first.poll() is None:  # until its trial runs
            if db.is_file() and _running(db, f"h-{ctl}"):
                break
            time.sleep(0.3)
        else:
            pytest.fail(f"the first tuning never started its trial: {first.communicate()}")
        assert main(["tune", str(spec), "--out", str(out), "--jobs", "1"]) == 2
        err = capsys.readouterr().err
        assert "is in use by another fara-drake process" in err and one_line(err), err
        assert f"pid {first.pid}" in err
        _, first_err = first.communicate(timeout=90)
        assert first.returncode == 0, first_err
    finally:
        first.kill()
        first.wait()
    trials = optuna.load_study(
        study_name=f"h-{ctl}", storage=f"sqlite:///{out / 'study.db'}"
    ).get_trials()
    assert [t.state.name for t in trials] == ["COMPLETE"]


def _running(db: Path, name: str) -> bool:
    try:
        study = optuna.load_study(study_name=name, storage=f"sqlite:///{db}")
    except Exception:  # not created yet
        return False
    return any(t.state.name == "RUNNING" for t in study.get_trials())


def test_a_claim_left_by_a_killed_process_is_taken_over(tmp_path):
    from fara_drake.optimize.storage import LOCK_SUFFIX, claimed

    storage = f"sqlite:///{tmp_path / 'study.db'}"
    holder = subprocess.Popen(
        [
            sys.executable,
            "-c",
            textwrap.dedent(f"""
        import time
        from fara_drake.optimize.storage import claimed
        with claimed({storage!r}, ["s"]):
            print("held", flush=True)
            time.sleep(60)
    """),
        ],
        stdout=subprocess.PIPE,
        text=True,
    )
    try:
        assert holder.stdout.readline().strip() == "held"
        with pytest.raises(InputError, match=f"pid {holder.pid} on"):
            with claimed(storage, ["s"]):
                pass
    finally:
        holder.send_signal(signal.SIGKILL)
        holder.wait()
    assert f"s{LOCK_SUFFIX}" in optuna.get_all_study_names(storage)  # left behind
    with claimed(storage, ["s"]):
        pass
    assert optuna.get_all_study_names(storage) == []


def test_an_unreachable_scheduler_is_refused_in_seconds_and_writes_nothing(tmp_path):
    pytest.importorskip("dask.distributed")
    spec, out = tune_spec(tmp_path, ["A1"]), tmp_path / "out"
    status, _, err, wall = cli("tune", spec, "--out", out, "--scheduler", "tcp://127.0.0.1:1")
    assert status == 2 and one_line(err), err
    assert (
        "--scheduler 'tcp://127.0.0.1:1': no Dask scheduler reached there "
        "(connection refused: nothing listens on 127.0.0.1:1)"
    ) in err
    assert wall < 60 and not (out / "study.db").exists()  # before: exit 4 after 32 s


@pytest.mark.parametrize("tables", [["trials"], ["users", "orders"]])
def test_a_database_that_is_not_an_optuna_storage_is_refused(tmp_path, tables, capsys):
    db = tmp_path / "mine.db"
    with sqlite3.connect(db) as con:
        for t in tables:
            con.execute(f"CREATE TABLE {t} (id INTEGER PRIMARY KEY, note TEXT)")
    before = db.read_bytes()
    spec = tune_spec(tmp_path, ["A1"])
    assert (
        main(["tune", str(spec), "--out", str(tmp_path / "o"), "--storage", f"sqlite:///{db}"])
        == 2
    )
    err = capsys.readouterr().err
    assert "is not an Optuna storage" in err and one_line(err), err
    assert db.read_bytes() == before  # not one Optuna table added
    text = tmp_path / "notes.db"
    text.write_text("my notes\n")
    assert (
        main(["tune", str(spec), "--out", str(tmp_path / "o"), "--storage", f"sqlite:///{text}"])
        == 2
    )
    err = capsys.readouterr().err
    assert "is not an SQLite database" in err and one_line(err), err
    assert text.read_text() == "my notes\n"


def test_an_optuna_storage_made_elsewhere_is_accepted(tmp_path):
    from fara_drake.optimize.storage import check_storage

    storage = f"sqlite:///{tmp_path / 'optuna.db'}"
    optuna.create_study(storage=storage, study_name="someone-else")
    check_storage(storage)
    check_storage(f"sqlite:///{tmp_path / 'new.db'}")
    assert not (tmp_path / "new.db").exists()  # the check never creates a file


# --- hangs and resources -------------------------------------------------------------------


def test_the_default_limit_follows_the_cost_estimate():
    from fara_drake.config.scenario import PAPER_CASES
    from fara_drake.runtime.deadline import MIN_SECONDS, default_timeout
    from fara_drake.sim.preflight import run_cost

    # 15 s at max_step_size = 2.5e-4 s: 60 000 steps x 6e-5 s = 3.6 s; 120 + 50 x 3.6 = 300
    cost = run_cost(PAPER_CASES["sinusoidal"])
    assert cost.seconds == pytest.approx(3.6)
    assert default_timeout(cost) == pytest.approx(300.0) and MIN_SECONDS == 120
    assert default_timeout(1000.0) == pytest.approx(MIN_SECONDS + 50_000)


@pytest.mark.parametrize("where", ["import", "factory", "law"])
def test_a_hanging_controller_stops_run_with_a_clear_message(tmp_path, where):
    kinds = {"import": {"top": HANG}, "factory": {"factory": HANG}, "law": {"law": SPIN}}
    ctl = plugin(tmp_path, **kinds[where])
    status, _, err, wall = cli(
        "run",
        "--case",
        "sinusoidal",
        "--controller",
        ctl,
        "--duration",
        "1.6",
        "--out",
        tmp_path / "o",
        "--timeout",
        "2",
    )
    assert status == 1 and "timed out after 2 s of wall-clock time" in err, err
    assert one_line(err) and wall < 60
    assert not (tmp_path / "o").exists()


def test_a_hang_outside_python_is_stopped(tmp_path):
    # The timer's Python handler replaced, as a hang in compiled code never runs it.
    block = (
        "import signal; signal.signal(signal.SIGALRM, signal.SIG_IGN)\n        while True: pass"
    )
    ctl = plugin(tmp_path, law=block)
    status, _, err, wall = cli(
        "run",
        "--case",
        "sinusoidal",
        "--controller",
        ctl,
        "--duration",
        "1.6",
        "--out",
        tmp_path / "o",
        "--timeout",
        "1",
    )
    # `run` simulates in a child process (sim.isolation): the parent's own timer ends it.
    assert status == 1 and "timed out after 1 s" in err and one_line(err), err
    assert wall < 60


def test_a_hanging_point_is_a_failed_point_and_the_sweep_goes_on(tmp_path):
    ctl = plugin(tmp_path, law=HANG)  # asleep, so that its wait costs no CPU
    spec = tmp_path / "s.toml"
    spec.write_text(
        f'base = "exponential"\nmethods = ["A1", {json.dumps(ctl)}]\n'
        f'duration = 1.6\n[[axis]]\nname = "disturbance.scale"\nvalues = [1.0]\n'
    )
    out = tmp_path / "out"
    # Two jobs: A1's point takes about 1 s beside the hanging one, and 2 s when the suite
    # runs on both cores, well inside the limit; the hanging point waits out the limit.
    status, _, err, wall = cli(
        "sweep", spec, "--out", out, "--jobs", "2", "--timeout", "6", timeout=180
    )
    assert status == 0, err
    rows = {
        r["method"]: r
        for r in (json.loads(p.read_text()) for p in (out / "points").glob("*.json"))
    }
    assert rows["A1"]["status"] == "ok", rows["A1"]["error"]
    assert rows[ctl]["status"] == "error" and "timed out after 6 s" in rows[ctl]["error"]


def test_a_hanging_trial_is_a_failed_trial(tmp_path):
    ctl = plugin(tmp_path, law=SPIN)
    out = tmp_path / "out"
    status, _, err, _ = cli(
        "tune",
        tune_spec(tmp_path, [ctl], trials=1),
        "--out",
        out,
        "--jobs",
        "1",
        "--timeout",
        "2",
        timeout=90,
    )
    assert status == 0, err
    (trial,) = optuna.load_study(
        study_name=f"h-{ctl}", storage=f"sqlite:///{out / 'study.db'}"
    ).get_trials()
    assert "timed out after 2 s" in trial.user_attrs["failure"]


@pytest.mark.parametrize("value", ["0", "-1", "nan", "inf", "1e300", "x"])
def test_a_bad_timeout_is_bad_input(tmp_path, value, capsys):
    assert (
        main(
            [
                "run",
                "--case",
                "sinusoidal",
                "--controller",
                "A1",
                "--timeout",
                value,
                "--out",
                str(tmp_path / "o"),
            ]
        )
        == 2
    )
    err = capsys.readouterr().err
    assert "--timeout" in err and one_line(err), err
    assert "must be a number of seconds > 0" in err or "is not a number" in err, err


def test_a_sensor_delay_as_long_as_the_run_is_refused(tmp_path):
    status, _, err, wall = cli(
        "run",
        "--case",
        "sinusoidal",
        "--controller",
        "A1",
        "--duration",
        "1.6",
        "--sensor-delay",
        "1000000",
        "--out",
        tmp_path / "o",
        timeout=60,
    )
    assert status == 2 and one_line(err), err
    assert "sensors.delay = 1000000 control periods: must be fewer than" in err
    assert wall < 60 and not (tmp_path / "o").exists()
    status, _, err, _ = cli(
        "run",
        "--case",
        "sinusoidal",
        "--controller",
        "A1",
        "--duration",
        "1.6",
        "--sensor-delay",
        "1600",
        "--out",
        tmp_path / "o",
    )
    assert status == 2 and "must be fewer than duration / control_period = 1600" in err, err
    assert (
        main(
            [
                "run",
                "--case",
                "sinusoidal",
                "--controller",
                "A1",
                "--duration",
                "1.6",
                "--sensor-delay",
                "5",
                "--out",
                str(tmp_path / "ok"),
            ]
        )
        == 0
    )


def test_a_million_value_axis_is_refused_before_its_values_are_checked(tmp_path):
    spec = tmp_path / "big.toml"
    values = ", ".join(map(str, range(1, 10**6 + 1)))
    spec.write_text(
        f'base = "exponential"\nmethods = ["A1"]\nduration = 1.6\n[[axis]]\n'
        f'name = "disturbance.scale"\nvalues = [{values}]\n'
    )
    status, _, err, wall = cli("sweep", spec, "--out", tmp_path / "o", timeout=200)
    assert status == 2 and one_line(err), err
    assert "1000000 points at the base run's cost" in err and "pass --yes" in err
    assert wall < 120  # before: still checking values after 150 s; now 8 s unloaded


def test_a_spec_that_is_a_fifo_is_refused_without_blocking(tmp_path):
    fifo = tmp_path / "spec.toml"
    os.mkfifo(fifo)
    status, _, err, _ = cli("sweep", fifo, "--out", tmp_path / "o", timeout=30)
    assert status == 2 and "not a regular file" in err and one_line(err), err


def _bomb(levels: int) -> str:
    items = ['&a ["lol", "lol", "lol", "lol", "lol", "lol", "lol", "lol", "lol"]']
    for prev, name in zip("abcdefghij", "bcdefghijk"[: levels - 1]):
        items.append(f"&{name} [" + ", ".join([f"*{prev}"] * 9) + "]")
    return "base: sinusoidal\nname: bomb\nq0: [[" + ", ".join(items) + "]]\n"


@pytest.mark.parametrize("levels", [6, 9])
def test_a_yaml_alias_bomb_is_refused_in_one_short_line(tmp_path, levels):
    case = tmp_path / "bomb.yaml"
    case.write_text(_bomb(levels))
    assert len(case.read_bytes()) < 1024
    status, _, err, wall = cli(
        "run", "--case", case, "--controller", "A5", "--out", tmp_path / "o", timeout=60
    )
    assert status == 2 and "alias bomb" in err and one_line(err), err[:300]
    assert wall < 60


def test_every_message_is_bounded(tmp_path, capsys):
    case = tmp_path / "long.toml"
    case.write_text(
        'base = "sinusoidal"\nname = "long"\nq0 = [['
        + ", ".join(["1.0"] * 5000)
        + "], 0.0, 0.0]\n"
    )
    assert (
        main(["run", "--case", str(case), "--controller", "A1", "--out", str(tmp_path / "o")]) == 2
    )
    err = capsys.readouterr().err
    assert one_line(err) and "more characters)" in err, err[:300]
