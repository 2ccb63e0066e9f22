"""Issue 17, item 4: what counts as bad input is `InputError`, never `ValueError`.

A `ValueError` is a bug: in a controller someone brought (exit 3) or inside fara-drake
(exit 4); only an `InputError` exits 2. Each case runs a real `fara-drake` subprocess on
a real path, no function replaced."""

from __future__ import annotations

import os
import subprocess
import sys

from test_hostile_exit_codes import EXAMPLE, fara_drake, one_line, plugin

from fara_drake.cli.exits import EXITS
from fara_drake.errors import InputError, ParameterError, ScenarioError, SweepError, UsageError


def test_input_error_is_not_a_value_error():
    for kind in (InputError, ScenarioError, ParameterError, SweepError, UsageError):
        assert not issubclass(kind, ValueError), kind


def test_every_row_of_the_exit_table_can_be_reached():
    """A row below one of its own base classes would never be chosen (the first match
    wins), and a ValueError must match no row at all (so it is an internal error)."""
    kinds = [kind for kind, _, _ in EXITS]
    for i, kind in enumerate(kinds):
        assert not any(issubclass(kind, earlier) for earlier in kinds[:i]), kind
    assert not any(issubclass(ValueError, kind) for kind in kinds)
    assert {status for _, status, _ in EXITS} == {1, 2, 3, 130}


def test_a_value_error_in_a_plugin_factory_is_the_controllers_bug(tmp_path):
    name = plugin(tmp_path, "factory", "raise ValueError('no gain table')")
    done = fara_drake(
        "run", "--case", "exponential", "--controller", name, "--duration", "2", "--out", "o",
        cwd=tmp_path,
    )  # fmt: skip
    assert done.returncode == 3, done.stderr
    assert "with ValueError: no gain table (a bug in the control law" in one_line(done.stderr)
    assert not (tmp_path / "o").exists()


def test_a_value_error_inside_the_library_exits_4_not_2(tmp_path):
    """A real path to a ValueError raised by fara-drake itself: a 1.6 s run sampled every
    0.2 s leaves a single sample in the chattering window t >= 1.5 s, and
    sim.metrics.chattering raises ValueError on it. `run` checks the window's start but not
    its sample count before the run (a gap in its input checks, and so a bug of
    fara-drake's: exit 4). If that check is added, this test needs another real path."""
    (tmp_path / "pd_gravity.py").write_text(EXAMPLE)
    argv = [
        "run",
        "--case",
        "exponential",
        "--controller",
        "pd_gravity.py:make_controller",
        *("--param", "kp=5", "--param", "kd=1"),
        *("--duration", "1.6", "--set", "control_period=0.2", "--no-figure", "--out", "o"),
    ]
    done = fara_drake(*argv, cwd=tmp_path)
    assert done.returncode == 4, done.stderr
    assert one_line(done.stderr).startswith(
        "fara-drake: internal error, a bug in fara-drake (ValueError: chattering window"
    )
    assert not (tmp_path / "o").exists()  # nothing half-written
    shown = subprocess.run(
        [sys.executable, "-m", "fara_drake.cli", *argv],
        cwd=tmp_path,
        capture_output=True,
        text=True,
        env={**os.environ, "FARA_DRAKE_DEBUG": "1"},
    )
    assert shown.returncode != 0 and "Traceback" in shown.stderr
    frames = [line for line in shown.stderr.splitlines() if line.startswith('  File "')]
    raised_in = frames[-1]  # the frame that raised it
    assert f"fara_drake{os.sep}sim{os.sep}metrics.py" in raised_in, shown.stderr
