"""Issue 17, item 4: a ValueError raised by a bug inside the library exits 4 (fara-drake's
own bug), not 2 (bad input). Before, the library itself turned such a ValueError into a
ScenarioError in three places: while a scenario's specs were built or replaced
(config/scenario.py) and while the closed loop was composed (sim/preflight.py,
sim/simulation.py), so the user was told their input was bad.

Each test runs the real command line in a subprocess, with one library function replaced
by one that raises ValueError: the bug being reported. The input itself is good (the same
command without the fault exits 0 elsewhere in the suite)."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

BUG = "injected: a bug inside fara-drake"


def run_with_fault(target: str, argv: list[str], cwd: Path) -> subprocess.CompletedProcess:
    """`fara-drake ARGV` with `target` ("module:attribute" or "module:Class.attribute")
    replaced by a function that raises ValueError(BUG). The replacement is made by a
    sitecustomize module, so it holds in every process of the run: `run` composes its
    closed loop in a process of its own (sim/isolation.py). The command line is imported
    first: the bug is in what a command calls, not in a default made at import."""
    module, _, path = target.partition(":")
    owner, _, attribute = path.rpartition(".")
    inject = cwd / "inject"
    inject.mkdir()
    (inject / "sitecustomize.py").write_text(
        "\n".join(
            [
                "import importlib",
                "importlib.import_module('fara_drake.cli.main')  # defaults made at import",
                "def bug(*args, **kwargs):",
                f"    raise ValueError({BUG!r})",
                f"owner = importlib.import_module({module!r})",
                f"owner = getattr(owner, {owner!r}) if {owner!r} else owner",
                f"setattr(owner, {attribute!r}, bug)",
            ]
        )
    )
    env = {**os.environ, "PYTHONPATH": str(inject)}
    return subprocess.run(
        [sys.executable, "-m", "fara_drake.cli", *argv],
        cwd=cwd,
        env=env,
        capture_output=True,
        text=True,
        timeout=600,
    )


@pytest.mark.parametrize(
    "target, case",
    [
        # composing the closed loop (the run's preflight, then the run itself)
        ("fara_drake.sim.diagram:add_sensors", "exponential"),
        # a spec's __post_init__, while a scenario file's fields replace the base case's
        ("fara_drake.plant.forces:FrictionSpec.__post_init__", "case.toml"),
    ],
    ids=["composing the diagram", "building a spec"],
)
def test_a_value_error_inside_the_library_exits_4_not_2(tmp_path, target, case):
    if case.endswith(".toml"):
        (tmp_path / case).write_text('base = "exponential"\n[friction]\nviscous = 0.2\n')
    argv = ["run", "--case", case, "--controller", "A1", "--duration", "2"]
    done = run_with_fault(target, argv, tmp_path)
    assert done.returncode == 4, done.stderr
    assert done.stderr.count("\n") == 1 and "Traceback" not in done.stderr, done.stderr
    assert f"internal error, a bug in fara-drake (ValueError: {BUG})" in done.stderr
    made = {p.name for p in tmp_path.iterdir()} - {"inject", case}
    assert not made, made  # no results folder
