"""Mutation check of the equation modules: does the fast test suite notice a wrong equation?

Each mutant changes one thing in one module (an arithmetic or comparison operator, a
numeric constant, a unary minus, a boolean operator, an index or slice bound), is written
into a temporary copy of the project, and the fast unit tests run against it (the golden
file and the 15 s paper runs left out) with -x and a timeout. A mutant is *killed* when the
tests fail (or time out), *survived* when they pass. Survivors are listed with their place
and the changed source line; docs/testing.md explains each one.

    .venv/bin/python tools/mutation.py                      # all modules, about 25 min
    .venv/bin/python tools/mutation.py --module metrics     # modules whose path has "metrics"
    .venv/bin/python tools/mutation.py --list               # only count and list mutants
    .venv/bin/python tools/mutation.py --rerun results/mutation/report.json   # survivors again
    .venv/bin/python tools/mutation.py --resume results/mutation/report.json  # after a stop

One process on purpose (the machine is shared); the report goes to results/mutation/.
"""

from __future__ import annotations

import argparse
import ast
import copy
import json
import os
import shutil
import subprocess
import sys
import tempfile
import time
from dataclasses import asdict, dataclass
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent

MODULES = sorted(
    str(p.relative_to(ROOT)) for p in (ROOT / "fara_drake" / "controllers").glob("*.py")
) + [
    "fara_drake/paper/fixed_time.py",
    "fara_drake/plant/forces.py",
    "fara_drake/sim/metrics.py",
    "fara_drake/plant/nominal.py",
    "fara_drake/plant/references.py",
]

# The fast suite: unit tests only (seconds). Not test_golden.py, not the paper runs.
FAST_TESTS = [
    "tests/controllers/test_laws_by_hand.py",
    "tests/controllers/test_tde_and_observer.py",
    "tests/controllers/test_laws_at_known_points.py",
    "tests/plant/test_nominal_by_hand.py",
    "tests/controllers/test_table1.py",
    "tests/controllers/test_params.py",
    "tests/sim/test_metric_edges.py",
    "tests/sim/test_metrics.py",
    "tests/paper/test_fixed_time.py",
    "tests/plant/test_forces_and_references.py",
]

# Tests most likely to kill a module's mutants run first (all fast tests run in any case).
FIRST = {
    "metrics": ["tests/sim/test_metric_edges.py", "tests/sim/test_metrics.py"],
    "fixed_time": ["tests/paper/test_fixed_time.py"],
    "forces": ["tests/plant/test_forces_and_references.py"],
    "references": ["tests/plant/test_forces_and_references.py"],
    "nominal": ["tests/plant/test_nominal_by_hand.py"],
    "params": ["tests/controllers/test_table1.py", "tests/controllers/test_params.py"],
}

COPY = ["fara_drake", "tests", "models", "scenarios", "pyproject.toml"]

BINOPS = {
    ast.Add: ast.Sub,
    ast.Sub: ast.Add,
    ast.Mult: ast.Div,
    ast.Div: ast.Mult,
    ast.Pow: ast.Mult,
    ast.FloorDiv: ast.Div,
    ast.Mod: ast.Mult,
}
CMPOPS = {
    ast.Lt: ast.LtE,
    ast.LtE: ast.Lt,
    ast.Gt: ast.GtE,
    ast.GtE: ast.Gt,
    ast.Eq: ast.NotEq,
    ast.NotEq: ast.Eq,
    ast.Is: ast.IsNot,
    ast.IsNot: ast.Is,
    ast.In: ast.NotIn,
    ast.NotIn: ast.In,
}
SYMBOLS = {
    ast.Add: "+",
    ast.Sub: "-",
    ast.Mult: "*",
    ast.Div: "/",
    ast.Pow: "**",
    ast.FloorDiv: "//",
    ast.Mod: "%",
    ast.Lt: "<",
    ast.LtE: "<=",
    ast.Gt: ">",
    ast.GtE: ">=",
    ast.Eq: "==",
    ast.NotEq: "!=",
    ast.Is: "is",
    ast.IsNot: "is not",
    ast.In: "in",
    ast.NotIn: "not in",
    ast.And: "and",
    ast.Or: "or",
}


@dataclass
class Mutant:
    module: str
    index: int  # the site's number in the module's walk order
    line: int
    col: int
    kind: str
    change: str
    source_line: str
    status: str = "pending"
    seconds: float = 0.0
    detail: str = ""


# ---------------------------------------------------------------- finding and applying


def _skipped(tree: ast.AST) -> set[int]:
    """ids of nodes not to mutate: f-strings, raise statements (their messages), annotations
    and decorators. Strings are never mutated; lines marked `# pragma: no mutate` are
    dropped by the caller."""
    skip = set()
    for node in ast.walk(tree):
        if isinstance(node, (ast.JoinedStr, ast.Raise)):
            skip.update(id(n) for n in ast.walk(node))
        elif isinstance(node, (ast.AnnAssign, ast.arg)) and node.annotation is not None:
            skip.update(id(n) for n in ast.walk(node.annotation))
        if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef, ast.ClassDef)):
            for part in node.decorator_list + (
                [node.returns] if getattr(node, "returns", None) else []
            ):
                skip.update(id(n) for n in ast.walk(part))
    return skip


def _sites(node: ast.AST):
    """(kind, description, apply) for each mutation of this node; apply mutates in place."""
    if isinstance(node, ast.BinOp) and type(node.op) in BINOPS:
        new = BINOPS[type(node.op)]
        yield (
            "operator",
            f"{SYMBOLS[type(node.op)]} -> {SYMBOLS[new]}",
            lambda n, new=new: setattr(n, "op", new()),
        )
    elif isinstance(node, ast.AugAssign) and type(node.op) in BINOPS:
        new = BINOPS[type(node.op)]
        yield (
            "operator",
            f"{SYMBOLS[type(node.op)]}= -> {SYMBOLS[new]}=",
            lambda n, new=new: setattr(n, "op", new()),
        )
    elif isinstance(node, ast.Compare):
        for i, op in enumerate(node.ops):
            new = CMPOPS[type(op)]
            yield (
                "comparison",
                f"{SYMBOLS[type(op)]} -> {SYMBOLS[new]}",
                lambda n, i=i, new=new: n.ops.__setitem__(i, new()),
            )
    elif isinstance(node, ast.BoolOp):
        new = ast.Or if isinstance(node.op, ast.And) else ast.And
        yield (
            "boolean",
            f"{SYMBOLS[type(node.op)]} -> {SYMBOLS[new]}",
            lambda n, new=new: setattr(n, "op", new()),
        )
    elif isinstance(node, ast.Constant) and type(node.value) in (int, float):
        value = node.value
        yield (
            "constant",
            f"{value!r} -> {value + 1!r}",
            lambda n, v=value: setattr(n, "value", v + 1),
        )
    elif isinstance(node, ast.Constant) and isinstance(node.value, bool):
        yield (
            "constant",
            f"{node.value} -> {not node.value}",
            lambda n: setattr(n, "value", not n.value),
        )
    elif isinstance(node, ast.Slice):
        for part in ("lower", "upper"):
            if getattr(node, part) is not None:
                yield (
                    "slice",
                    f"slice {part} + 1",
                    lambda n, part=part: setattr(
                        n, part, ast.BinOp(getattr(n, part), ast.Add(), ast.Constant(1))
                    ),
                )
    elif isinstance(node, ast.Subscript) and _int_like(node.slice):
        yield (
            "index",
            "index + 1",
            lambda n: setattr(n, "slice", ast.BinOp(n.slice, ast.Add(), ast.Constant(1))),
        )


def _int_like(index: ast.AST) -> bool:
    """An index that is surely a position (a number, or arithmetic such as k - 1): keys and
    plain names are left alone, shifting them would only raise a TypeError or KeyError."""
    if isinstance(index, ast.Constant):
        return type(index.value) is int
    return isinstance(index, (ast.BinOp, ast.UnaryOp))


def _unary_sites(parent: ast.AST):
    """Dropping a unary minus or a `not`: the child replaces the UnaryOp in its parent."""
    for field, value in ast.iter_fields(parent):
        is_list = isinstance(value, list)
        items = value if is_list else [value]
        for i, child in enumerate(items):
            if isinstance(child, ast.UnaryOp) and isinstance(child.op, (ast.USub, ast.Not)):
                what = "-x -> x" if isinstance(child.op, ast.USub) else "not x -> x"

                def apply(p, field=field, i=i, is_list=is_list):
                    if is_list:
                        getattr(p, field)[i] = getattr(p, field)[i].operand
                    else:
                        setattr(p, field, getattr(p, field).operand)

                yield child, ("unary", what, apply)


def _node_sites(node: ast.AST, skip: set[int]):
    """[(kind, change, apply, reported node)]; apply(node) mutates `node` in place."""
    sites = [(kind, change, apply, node) for kind, change, apply in _sites(node)]
    sites += [
        (kind, change, apply, child)
        for child, (kind, change, apply) in _unary_sites(node)
        if id(child) not in skip
    ]
    return sites


def mutants_of(module: str) -> list[tuple[Mutant, str]]:
    """Every mutant of a module with its source; mutants that do not compile, or unparse
    to the original code, are dropped."""
    path = ROOT / module
    text = path.read_text()
    lines = text.splitlines()
    tree = ast.parse(text)
    skip = _skipped(tree)
    no_mutate = {i + 1 for i, line in enumerate(lines) if "pragma: no mutate" in line}
    original = ast.unparse(tree)
    out, number = [], 0
    for k, node in enumerate(ast.walk(tree)):
        if id(node) in skip:
            continue
        for j, (kind, change, _, reported) in enumerate(_node_sites(node, skip)):
            line = getattr(reported, "lineno", 0)
            if line in no_mutate:
                continue
            mutated = copy.deepcopy(tree)
            twin = list(ast.walk(mutated))[k]  # deepcopy keeps the walk order
            _node_sites(twin, set())[j][2](twin)
            ast.fix_missing_locations(mutated)
            source = ast.unparse(mutated)
            if source == original:
                continue
            try:
                compile(source, module, "exec")
            except SyntaxError:
                continue
            out.append(
                (
                    Mutant(
                        module,
                        number,
                        line,
                        getattr(reported, "col_offset", 0),
                        kind,
                        change,
                        lines[line - 1].strip() if line else "",
                    ),
                    source,
                )
            )
            number += 1
    return out


# ---------------------------------------------------------------- running


def _tests_for(module: str) -> list[str]:
    stem = Path(module).stem
    first = next((tests for key, tests in FIRST.items() if key in stem), [])
    return first + [t for t in FAST_TESTS if t not in first]


def run_tests(workdir: Path, tests: list[str], timeout: float) -> tuple[str, float, str]:
    shutil.rmtree(workdir / ".hypothesis", ignore_errors=True)
    env = dict(os.environ, PYTHONDONTWRITEBYTECODE="1", PYTHONPATH=str(workdir))
    command = [
        sys.executable,
        "-m",
        "pytest",
        "-x",
        "-q",
        "-p",
        "no:cacheprovider",
        "--hypothesis-seed=0",
        "--no-header",
        *tests,
    ]
    start = time.perf_counter()
    try:
        proc = subprocess.run(
            command, cwd=workdir, env=env, capture_output=True, text=True, timeout=timeout
        )
    except subprocess.TimeoutExpired:
        return "timeout", time.perf_counter() - start, ""
    seconds = time.perf_counter() - start
    if proc.returncode == 0:
        return "survived", seconds, ""
    if proc.returncode == 5:
        return "error", seconds, "no tests collected"
    lines = proc.stdout.splitlines() + proc.stderr.splitlines()
    failed = [line for line in lines if line.startswith(("FAILED", "ERROR"))]
    return "killed", seconds, (failed or lines or [f"exit status {proc.returncode}"])[-1][:200]


def make_workdir() -> Path:
    workdir = Path(tempfile.mkdtemp(prefix="fara-mutation-"))
    for name in COPY:
        src = ROOT / name
        if src.is_dir():
            shutil.copytree(
                src,
                workdir / name,
                ignore=shutil.ignore_patterns(
                    "__pycache__", "*.pyc", ".hypothesis", ".pytest_cache"
                ),
            )
        elif src.exists():
            shutil.copy2(src, workdir / name)
    return workdir


def summarise(mutants: list[Mutant]) -> dict:
    by_module = {}
    for m in mutants:
        row = by_module.setdefault(
            m.module, {"killed": 0, "timeout": 0, "survived": 0, "error": 0}
        )
        row[m.status] = row.get(m.status, 0) + 1
    total = sum(1 for m in mutants if m.status != "error")
    detected = sum(1 for m in mutants if m.status in ("killed", "timeout"))
    return {
        "mutants": total,
        "detected": detected,
        "score": detected / total if total else float("nan"),
        "by_module": by_module,
    }


def write_report(out: Path, mutants: list[Mutant], seconds: float) -> dict:
    out.mkdir(parents=True, exist_ok=True)
    summary = summarise(mutants)
    summary["wall_seconds"] = round(seconds, 1)
    (out / "report.json").write_text(
        json.dumps({"summary": summary, "mutants": [asdict(m) for m in mutants]}, indent=1) + "\n"
    )
    lines = [
        f"# Mutation check: {summary['detected']} of {summary['mutants']} mutants killed "
        f"({100 * summary['score']:.1f} %), {seconds / 60:.1f} min",
        "",
        "| module | killed | timeout | survived |",
        "|---|---|---|---|",
    ]
    for module, row in summary["by_module"].items():
        lines.append(f"| {module} | {row['killed']} | {row['timeout']} | {row['survived']} |")
    lines += ["", "## Survivors", ""]
    lines += [
        f"- `{m.module}:{m.line}:{m.col}` {m.kind} `{m.change}` in `{m.source_line}`"
        for m in mutants
        if m.status == "survived"
    ]
    (out / "report.md").write_text("\n".join(lines) + "\n")
    return summary


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument(
        "--module",
        action="append",
        default=[],
        help="only modules whose path contains this text (repeatable)",
    )
    parser.add_argument("--list", action="store_true", help="list the mutants and stop")
    parser.add_argument(
        "--rerun", type=Path, help="a report.json: run its survivors again, keep its other results"
    )
    parser.add_argument(
        "--resume",
        type=Path,
        help="a report.json of an interrupted run: keep its results, run the rest",
    )
    parser.add_argument("--out", type=Path, default=ROOT / "results" / "mutation")
    parser.add_argument(
        "--timeout-factor",
        type=float,
        default=4.0,
        help="a mutant's time limit in multiples of the clean run (plus 5 s)",
    )
    args = parser.parse_args(argv)

    modules = [m for m in MODULES if not args.module or any(k in m for k in args.module)]
    plan = [pair for module in modules for pair in mutants_of(module)]
    done, earlier_seconds = [], 0.0
    previous = args.rerun or args.resume
    if previous and previous.exists():
        earlier_seconds = json.loads(previous.read_text())["summary"].get("wall_seconds", 0.0)
        # --resume keeps every result; --rerun keeps all but the survivors, which run again
        keep = [
            m
            for m in json.loads(previous.read_text())["mutants"]
            if not (args.rerun and m["status"] == "survived")
        ]
        done = [Mutant(**m) for m in keep]
        seen = {(m.module, m.index, m.change) for m in done}
        plan = [(m, s) for m, s in plan if (m.module, m.index, m.change) not in seen]
    if args.list:
        for m, _ in plan:
            print(f"{m.module}:{m.line}:{m.col} {m.kind} {m.change}  | {m.source_line}")
        print(f"{len(plan)} mutants in {len(modules)} modules")
        return 0

    workdir = make_workdir()
    start = time.perf_counter() - earlier_seconds  # a rerun's report counts all the time
    try:
        limits = {}
        for module in sorted({m.module for m, _ in plan}):
            status, seconds, detail = run_tests(workdir, _tests_for(module), timeout=600)
            if status != "survived":
                print(f"the clean copy fails its tests ({module}): {detail}", file=sys.stderr)
                return 1
            limits[module] = args.timeout_factor * seconds + 5.0
            print(f"clean run for {module}: {seconds:.1f} s", flush=True)
        mutants = list(done)
        for i, (mutant, source) in enumerate(plan, 1):
            target = workdir / mutant.module
            original = target.read_text()
            target.write_text(source)
            try:
                mutant.status, mutant.seconds, mutant.detail = run_tests(
                    workdir, _tests_for(mutant.module), limits[mutant.module]
                )
            finally:
                target.write_text(original)
            mutants.append(mutant)
            print(
                f"[{i}/{len(plan)}] {mutant.status:8s} {mutant.seconds:5.1f} s "
                f"{mutant.module}:{mutant.line} {mutant.change}",
                flush=True,
            )
            if i % 10 == 0:  # an interrupted run resumes from here (--resume)
                write_report(args.out, mutants, time.perf_counter() - start)
        summary = write_report(args.out, mutants, time.perf_counter() - start)
    finally:
        shutil.rmtree(workdir, ignore_errors=True)
    print(
        f"{summary['detected']} of {summary['mutants']} killed "
        f"({100 * summary['score']:.1f} %); report in {args.out}"
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())
