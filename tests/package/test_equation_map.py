"""docs/testing.md's map from each equation to its tests names only tests that exist: a
renamed or deleted test cannot leave an equation claimed but unchecked."""

from __future__ import annotations

import ast
import re
from pathlib import Path

TESTS = Path(__file__).resolve().parents[1]
DOC = TESTS.parent / "docs" / "testing.md"


def map_rows(text: str) -> list[tuple[str, str]]:
    """(equations, tests cell) of each row of the table headed '| equations | test |'."""
    lines = text.splitlines()
    start = next(i for i, line in enumerate(lines) if line.startswith("| equations | test |"))
    rows = []
    for line in lines[start + 2 :]:
        if not line.startswith("|"):
            break
        cells = [c.strip() for c in re.split(r"(?<!\\)\|", line)[1:-1]]
        rows.append((cells[0], cells[1]))
    return rows


def named_tests(cell: str) -> list[str]:
    """The test functions and files a cell names in backticks; 'test_x_...' is a prefix."""
    return re.findall(r"`(test_[A-Za-z0-9_.]+?)`", cell)


def defined_tests() -> tuple[set[str], set[str]]:
    """(test function names, test file names) of the suite."""
    functions, files = set(), set()
    for path in TESTS.rglob("test_*.py"):
        files.add(path.name)
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.FunctionDef) and node.name.startswith("test_"):
                functions.add(node.name)
    return functions, files


def missing(names: list[str], functions: set[str], files: set[str]) -> list[str]:
    out = []
    for name in names:
        if name.endswith(".py"):
            ok = name in files
        elif name.endswith("..."):
            ok = any(f.startswith(name.rstrip(".")) for f in functions)
        else:
            ok = name in functions
        if not ok:
            out.append(name)
    return out


def test_the_map_parser_reads_names_and_prefixes():
    cell = "`test_a`, same, `test_b_...`, `test_file.py` and sub-step tests"
    assert named_tests(cell) == ["test_a", "test_b_...", "test_file.py"]
    assert missing(
        ["test_a", "test_b_...", "test_file.py", "test_gone"],
        {"test_a", "test_b_long_name"},
        {"test_file.py"},
    ) == ["test_gone"]


def test_every_equation_in_the_map_names_tests_that_exist():
    functions, files = defined_tests()
    rows = map_rows(DOC.read_text())
    assert len(rows) >= 10, "the equation map lost rows"
    gaps = {}
    for equations, cell in rows:
        names = named_tests(cell)
        assert names, f"{equations}: names no test"
        gone = missing(names, functions, files)
        if gone:
            gaps[equations] = gone
    assert not gaps, f"docs/testing.md names tests that do not exist: {gaps}"
