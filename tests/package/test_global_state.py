"""Library code never changes process-wide state: Optuna's verbosity, a logger's level,
warning filters, numpy's error handling and matplotlib's backend are the command line's
(fara_drake/cli/) or the caller's to set (issue 17, item 4)."""

from __future__ import annotations

import ast
from pathlib import Path

PACKAGE = Path(__file__).resolve().parents[2] / "fara_drake"
GLOBAL_SETTERS = {  # a call's attribute name: what it sets for the whole process
    "set_verbosity": "Optuna's (or another library's) verbosity",
    "setLevel": "a logger's level",
    "basicConfig": "the root logger",
    "disable_default_handler": "Optuna's log handler",
    "simplefilter": "the warning filters",
    "filterwarnings": "the warning filters",
    "seterr": "numpy's error handling",
    "set_forkserver_preload": "what every process pool's fork server imports",
}


def global_state_calls(source: str) -> list[str]:
    """`name (line N)` of each call in `source` to a GLOBAL_SETTERS attribute, or to
    matplotlib.use."""
    found = []
    for node in ast.walk(ast.parse(source)):
        if not (isinstance(node, ast.Call) and isinstance(node.func, ast.Attribute)):
            continue
        name = node.func.attr
        owner = node.func.value
        if name in GLOBAL_SETTERS or (
            name == "use" and isinstance(owner, ast.Name) and owner.id == "matplotlib"
        ):
            found.append(f"{name} (line {node.lineno})")
    return found


def test_the_checker_finds_each_kind_of_call():
    source = (
        "import optuna, logging, warnings, numpy as np, matplotlib\n"
        "optuna.logging.set_verbosity(optuna.logging.WARNING)\n"
        "logging.getLogger('drake').setLevel(logging.WARNING)\n"
        "warnings.simplefilter('ignore')\n"
        "np.seterr(all='ignore')\n"
        "matplotlib.use('Agg')\n"
        "figure.use(1)\n"  # not matplotlib's
    )
    assert global_state_calls(source) == [
        "set_verbosity (line 2)",
        "setLevel (line 3)",
        "simplefilter (line 4)",
        "seterr (line 5)",
        "use (line 6)",
    ]


def test_library_modules_leave_global_state_to_the_command_line():
    offenders = {}
    for path in sorted(PACKAGE.rglob("*.py")):
        if "cli" in path.relative_to(PACKAGE).parts:
            continue
        calls = global_state_calls(path.read_text())
        if calls:
            offenders[str(path.relative_to(PACKAGE))] = calls
    assert offenders == {}, "library code sets process-wide state: " + ", ".join(
        f"{where}: {', '.join(calls)}" for where, calls in offenders.items()
    )
