"""Bad input is an InputError, never a ValueError (issue 17, item 4).

The command line exits 2 for an InputError and 4 for any other exception. A ValueError
raised on purpose in the library would be bad input reported as fara-drake's own bug; a
handler that took every ValueError for bad input would report a real bug as bad input.
So `ValueError` may appear in the package's source only as the type of an `except` clause
(a parse failure of the standard library's, numpy's or Drake's, converted where it is
caught), or inside one of the functions of ALLOWED, each with its reason. Raising it, a
class derived from it and a default `error=ValueError` are all refused.
"""

from __future__ import annotations

import ast
import textwrap
from pathlib import Path

import pytest

PACKAGE = Path(__file__).resolve().parents[2] / "fara_drake"

# (module path inside fara_drake/, function) -> why a ValueError is right there.
ALLOWED = {
    ("controllers/estimators.py", "filter_noise_integral"): (
        "the Beta function's domain: A5RParams refuses tde_filter_order < 3 for the adaptive "
        "estimator (estimators.check) before any caller gets here, so reaching it is a bug"
    ),
}


def value_error_uses(source: str) -> list[tuple[int, str]]:
    """(line, enclosing function or "<module>") of each use of the name ValueError in
    `source` that is not the type of an except clause."""
    tree = ast.parse(source)
    caught = {
        id(node)
        for handler in ast.walk(tree)
        if isinstance(handler, ast.ExceptHandler) and handler.type is not None
        for node in ast.walk(handler.type)
    }
    found = []

    def visit(node, function: str) -> None:
        if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)):
            function = node.name
        if isinstance(node, ast.Name) and node.id == "ValueError" and id(node) not in caught:
            found.append((node.lineno, function))
        if isinstance(node, ast.Attribute) and node.attr == "ValueError":
            found.append((node.lineno, function))  # builtins.ValueError
        for child in ast.iter_child_nodes(node):
            visit(child, function)

    visit(tree, "<module>")
    return found


def test_the_checker_finds_each_way_of_raising_a_value_error():
    source = textwrap.dedent("""
        import builtins

        class SpecError(ValueError):
            pass

        def check(x, error=ValueError):
            try:
                float(x)
            except (TypeError, ValueError):
                raise ValueError(f"x = {x!r}: not a number") from None
            except ValueError as err:
                raise builtins.ValueError(str(err))

        def parse(text):
            try:
                return float(text)
            except ValueError:
                return text
    """)
    assert value_error_uses(source) == [
        (4, "<module>"),
        (7, "check"),
        (11, "check"),
        (13, "check"),
    ]


def test_no_value_error_is_raised_in_the_package_outside_the_allow_list():
    uses = {
        (path.relative_to(PACKAGE).as_posix(), function, line)
        for path in sorted(PACKAGE.rglob("*.py"))
        for line, function in value_error_uses(path.read_text(encoding="utf-8"))
    }
    refused = sorted(u for u in uses if u[:2] not in ALLOWED)
    assert not refused, (
        "raise InputError (or a kind of it, fara_drake/errors.py) for bad input, and "
        "RuntimeError or an assert for a broken invariant; a ValueError needs an entry in "
        f"ALLOWED with its reason: {refused}"
    )
    unused = sorted(set(ALLOWED) - {u[:2] for u in uses})
    assert not unused, f"entries of ALLOWED no longer needed: {unused}"


@pytest.mark.parametrize("name", ["InputError", "ScenarioError", "ParameterError", "SweepError"])
def test_bad_input_errors_are_not_value_errors(name):
    import fara_drake.errors as errors

    assert not issubclass(getattr(errors, name), ValueError)
