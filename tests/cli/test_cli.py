"""The command line end to end: files, schema, exit codes, one-line errors."""

import json
import re
import subprocess
import sys

import numpy as np
import pytest

from fara_drake.cli.main import main
from fara_drake.output.results import read_timeseries

SCHEMA = {
    "case": str,
    "controller": str,
    "duration": float,
    "control_period": float,
    "rmse": list,
    "iae": list,
    "convergence_time": list,
    "chattering": list,
    "max_abs_torque": list,
}
HEADER = "t,q1,q2,q3,v1,v2,v3,qd1,qd2,qd3,tau1,tau2,tau3"


@pytest.mark.parametrize("controller", ["A1", "A2", "A3", "A4", "A5", "CTC"])
def test_run_writes_metrics_and_timeseries(tmp_path, controller, capsys):
    out = tmp_path / controller
    duration = 4.0 if controller == "CTC" else 2.5
    assert (
        main(
            [
                "run",
                "--case",
                "sinusoidal",
                "--controller",
                controller,
                "--duration",
                str(duration),
                "--out",
                str(out),
            ]
        )
        == 0
    )
    record = json.loads((out / "metrics.json").read_text())
    for key, kind in SCHEMA.items():
        assert isinstance(record[key], kind), key
        if kind is list:
            assert len(record[key]) == 3, key
    assert (record["case"], record["controller"], record["duration"]) == (
        "sinusoidal",
        controller,
        duration,
    )
    lines = (out / "timeseries.csv").read_text().splitlines()
    assert lines[0] == HEADER and len(lines) == 1 + int(round(duration * 1000)) + 1
    data = read_timeseries(out / "timeseries.csv")
    e = np.column_stack([data[f"qd{i}"] - data[f"q{i}"] for i in (1, 2, 3)])
    # The metrics on file are the ones of the samples on file.
    window = data["t"] >= 1.5
    np.testing.assert_allclose(record["rmse"], np.sqrt(np.mean(e[window] ** 2, axis=0)), rtol=1e-6)
    settle, bound = (3.0, 1e-2) if controller == "CTC" else (2.0, 5e-3)
    assert np.abs(e[data["t"] >= settle]).max() < bound
    printed = capsys.readouterr().out
    assert "RMSE" in printed and str(out) in printed
    if controller == "A5":
        assert "T_max (eq 44) = 1.167 s" in printed


@pytest.mark.parametrize(
    "args, message",
    [
        (["run", "--case", "exponential", "--controller", "A9"], "controller = 'A9'"),
        (["run", "--case", "nowhere.toml", "--controller", "A5"], "case = 'nowhere.toml'"),
        (
            ["run", "--case", "exponential", "--controller", "A5", "--param", "a=-1"],
            "A5: parameter a = -1 is out of range (the paper requires a > 0)",
        ),
        (
            ["run", "--case", "exponential", "--controller", "A3", "--param", "zeta=2"],
            "A3: parameter zeta = 2 is out of range (the paper requires 0 < zeta < 1)",
        ),
        (
            ["run", "--case", "exponential", "--controller", "A5", "--duration", "-3"],
            "duration = -3.0: must be a positive number",
        ),
        (["run", "--case", "exponential"], "required: --controller"),
        (["fly"], "invalid choice: 'fly'"),
    ],
)
def test_bad_arguments_get_one_line_and_exit_2(tmp_path, args, message, capsys):
    assert main(args + ["--out", str(tmp_path)] if args[0] == "run" else args) == 2
    err = capsys.readouterr().err
    assert message in err and err.count("\n") == 1, err
    assert not any(tmp_path.iterdir())  # nothing written


def test_a_bad_parameter_in_a_scenario_file_is_named(tmp_path, capsys):
    case = tmp_path / "mine.toml"
    case.write_text('base = "exponential"\nname = "mine"\n[params.A2]\ntheta2 = 2.5\n')
    assert (
        main(["run", "--case", str(case), "--controller", "A2", "--out", str(tmp_path / "o")]) == 2
    )
    assert (
        "A2: parameter theta2 = 2.5 is out of range (the paper requires 1 < theta2 < 2)"
        in capsys.readouterr().err
    )


@pytest.mark.parametrize("case", ["exponential", "sinusoidal"])
def test_ctc_converges_on_both_paper_cases(case):
    from fara_drake.config.scenario import PAPER_CASES
    from fara_drake.sim.simulation import simulate

    run = simulate(PAPER_CASES[case].replace(duration=4.0), "CTC")
    assert np.abs(run.e[run.t >= 3.0]).max() < 1e-2


def test_a_diverging_run_says_when_and_which_joint_and_writes_nothing(tmp_path, capsys):
    case = tmp_path / "fast.toml"
    # A start beyond the guard is refused up front (exit 2); a disturbance 10^4 times the
    # paper's drives joint 1 past it within 0.1 s.
    case.write_text('base = "sinusoidal"\nname = "fast"\n[disturbance]\nscale = 1e4\n')
    out = tmp_path / "out"
    argv = ["run", "--case", str(case), "--controller", "A5", "--duration", "2"]
    assert main([*argv, "--out", str(out)]) == 1
    err = capsys.readouterr().err
    assert re.search(r"diverged at t = 0\.0\d{3} s on joint 1: velocity [\d.]+ beyond", err), err
    assert err.count("\n") == 1, err
    assert not out.exists()


def test_console_script_is_installed(tmp_path):
    done = subprocess.run(
        [
            sys.executable,
            "-m",
            "fara_drake.cli",
            "run",
            "--case",
            "exponential",
            "--controller",
            "A5",
            "--duration",
            "0.5",
        ],
        capture_output=True,
        text=True,
        cwd=tmp_path,
    )
    assert done.returncode == 2 and "the RMSE window starts at 1.5 s" in done.stderr


PRELOAD_PROBE = """
import sys, threading, time
from fara_drake.cli.main import main
from fara_drake.runtime.pool import process_pool
from fara_drake.runtime.workers import stop_pool
if __name__ == "__main__":
    if sys.argv[1:]:  # a command refused once parsed: what it set up before stays
        assert main(sys.argv[1:]) == 2
    threading.Thread(target=time.sleep, args=(30,), daemon=True).start()  # the fork server
    pool = process_pool(1)
    print(pool.submit(eval, "'fara_drake.optimize.trials' in __import__('sys').modules").result())
    stop_pool(pool)
"""


@pytest.mark.parametrize(
    "command, loaded",
    [
        (["sweep", "missing.toml"], "True"),
        (["tune", "missing.toml"], "True"),
        (["run", "--case", "missing.toml", "--controller", "A5"], "False"),  # one call
        ([], "False"),
    ],
    ids=["sweep", "tune", "run", "no-command"],
)
def test_the_pool_commands_workers_start_with_fara_drake_loaded(tmp_path, command, loaded):
    """A worker that ran nothing of fara-drake's optimizer has it loaded only when its fork
    server preloaded it, which main does for the commands that start pools
    (cli/main.preload_workers, POOL_COMMANDS)."""
    probe = tmp_path / "probe.py"
    probe.write_text(PRELOAD_PROBE)
    done = subprocess.run(
        [sys.executable, str(probe), *command],
        capture_output=True,
        text=True,
        timeout=120,
        cwd=tmp_path,
    )
    assert done.returncode == 0, done.stderr
    assert done.stdout.split() == [loaded]
