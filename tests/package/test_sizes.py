"""Sizes the package keeps (issue 17): no module over 400 lines and no function over 40
lines, unless the function says why in a `# Long: <reason>` comment line at its top (just
above its `def`, or between the `def` and its first statement after the docstring).

The two PENDING sets hold what other work is still splitting; each entry must still be an
offender (a stale one fails), so the sets only shrink."""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

PACKAGE = Path(__file__).resolve().parents[2] / "fara_drake"
MAX_MODULE_LINES = 400
MAX_FUNCTION_LINES = 40
REASON = "# Long:"

# Modules over the limit that are still to be split (none now; the set may only shrink).
PENDING_MODULES: set[str] = set()
# Functions over the limit still to be shortened (none now; the set may only shrink).
PENDING_FUNCTIONS: set[str] = set()


def has_reason(lines: list[str], node) -> bool:
    """A `# Long: <reason>` line just above the def (or its decorators), or from the def
    line down to the first statement after the docstring."""
    top = min([node.lineno] + [d.lineno for d in node.decorator_list])
    body = node.body
    first = body[0]
    if (
        isinstance(first, ast.Expr)
        and isinstance(first.value, ast.Constant)
        and isinstance(first.value.value, str)
        and len(body) > 1
    ):
        first = body[1]
    candidates = lines[top - 2 : top - 1] + lines[node.lineno - 1 : first.lineno - 1]
    return any(
        line.strip().startswith(REASON) and line.strip()[len(REASON) :].strip()
        for line in candidates
    )


def long_functions(source: str) -> list[tuple[str, int, int]]:
    """(name, first line, length) of every function over MAX_FUNCTION_LINES lines (the
    `def` line to its last, nested functions and methods included) without a reason."""
    lines = source.splitlines()
    found = []
    for node in ast.walk(ast.parse(source)):
        if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)):
            length = node.end_lineno - node.lineno + 1
            if length > MAX_FUNCTION_LINES and not has_reason(lines, node):
                found.append((node.name, node.lineno, length))
    return found


def offenders() -> tuple[dict, dict]:
    """({module: lines}, {"module:function": (line, length)}) over the whole package."""
    modules, functions = {}, {}
    for path in sorted(PACKAGE.rglob("*.py")):
        name = path.relative_to(PACKAGE).as_posix()
        source = path.read_text()
        count = len(source.splitlines())
        if count > MAX_MODULE_LINES:
            modules[name] = count
        for function, line, length in long_functions(source):
            functions[f"{name}:{function}"] = (line, length)
    return modules, functions


def test_the_checker_finds_a_long_function_and_accepts_a_written_reason():
    body = "".join(f"    x{i} = {i}\n" for i in range(MAX_FUNCTION_LINES))
    bare = f"def f():\n{body}"
    assert long_functions(bare) == [("f", 1, MAX_FUNCTION_LINES + 1)]
    assert long_functions(f"def f():\n{body[: body.rindex('    x')]}") == []  # 40 lines
    assert long_functions(f"# Long: a table of data\n{bare}") == []
    assert long_functions(f'def f():\n    """Doc."""\n    # Long: one recipe\n{body}') == []
    assert long_functions(f"def f():\n    # Long:\n{body}")  # a reason must say something
    assert long_functions(f"# Long: not this one\n\nx = 1\n\n\n{bare}")  # not above f
    method = "class A:\n    def g(self):\n" + "".join(f"    {line}\n" for line in body.split("\n"))
    assert [name for name, _, _ in long_functions(method)] == ["g"]


def report(title: str, rows: list[str]) -> str:
    """The offenders, printed (pytest shows them with -s or on failure) and as a message."""
    text = "\n".join([title, *(f"  {row}" for row in rows)])
    print(text)
    return text


def test_no_module_is_over_400_lines_outside_the_pending_list():
    modules, _ = offenders()
    over = sorted((m, n) for m, n in modules.items() if m not in PENDING_MODULES)
    rows = [f"fara_drake/{m}: {n} lines" for m, n in over]
    assert not over, report(f"modules over {MAX_MODULE_LINES} lines:", rows)


def test_no_function_is_over_40_lines_without_a_written_reason():
    _, functions = offenders()
    over = sorted((f, v) for f, v in functions.items() if f not in PENDING_FUNCTIONS)
    rows = [
        f"fara_drake/{f.replace(':', ' ', 1)} (line {line}): {n} lines" for f, (line, n) in over
    ]
    title = f"functions over {MAX_FUNCTION_LINES} lines without a `{REASON} <reason>` line:"
    assert not over, report(title, rows)


@pytest.mark.parametrize("kind", ["modules", "functions"])
def test_every_pending_entry_is_still_an_offender(kind):
    """A module split or a function shortened leaves its pending list."""
    modules, functions = offenders()
    pending, found = (
        (PENDING_MODULES, modules) if kind == "modules" else (PENDING_FUNCTIONS, functions)
    )
    stale = sorted(pending - set(found))
    assert not stale, f"no longer over the limit, remove from PENDING_{kind.upper()}: {stale}"
