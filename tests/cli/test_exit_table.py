"""Issue 17, item 4: what counts as bad input is `InputError`, never `ValueError`.

A `ValueError` is a bug: in a controller someone brought (exit 3) or inside fara-drake
(exit 4, test_library_bugs_exit_4.py); only an `InputError` exits 2. The cases here run a
real `fara-drake` subprocess on a real path, no function replaced."""

from __future__ import annotations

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


def test_a_metrics_window_without_two_samples_is_refused_before_the_run(tmp_path):
    """A 1.6 s run sampled every 0.2 s leaves one sample (t = 1.6 s) in the metrics'
    window t >= 1.5 s, and the chattering index is a mean of differences: sim.metrics
    refused it after the whole run (exit 2, without naming a field); `run` now refuses it
    before, naming duration and control_period and the shortest run that has two samples
    (t = 1.6 and 1.8 s). That run is accepted."""
    (tmp_path / "pd_gravity.py").write_text(EXAMPLE)
    argv = [
        "run",
        "--case",
        "exponential",
        "--controller",
        "pd_gravity.py:make_controller",
        *("--param", "kp=5", "--param", "kd=1", "--set", "control_period=0.2", "--no-figure"),
    ]
    refused = fara_drake(*argv, "--duration", "1.6", "--out", "short", cwd=tmp_path)
    assert refused.returncode == 2, refused.stderr
    assert one_line(refused.stderr) == (
        "fara-drake: error: duration = 1.6 with control_period = 0.2: the metrics' window "
        "t >= 1.5 s holds 1 control sample(s) and the chattering index needs 2; run at least "
        "1.8 s\n"
    )
    assert "simulating" not in refused.stdout and not (tmp_path / "short").exists()
    done = fara_drake(*argv, "--duration", "1.8", "--out", "long", cwd=tmp_path)
    assert done.returncode == 0, done.stderr
    assert (tmp_path / "long" / "metrics.json").is_file()
