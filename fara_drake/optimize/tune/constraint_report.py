"""SUMMARY.md's sections and summary.json's records for a tuning with the torque constraint
(`torque_constraint = true`, fara_drake/optimize/tune/constraint.py): every number from the tuning
just run."""

from __future__ import annotations

import math

import numpy as np

from ...output.markdown import table
from .constraint import describe, is_feasible

PAPER_ORDER = ("A5", "A4", "A3", "A2", "A1")  # best to worst by IAE, Tables 3 and 5


def constraint_of(r, kind: str, label: str):
    """The faithful constraint of `label` (table1, tuned) on train or validate, or None."""
    return (r.train_constraint if kind == "train" else r.validate_constraint).get(label)


def fails(r, kind: str, label: str) -> bool:
    """The gains ran there and broke the constraint."""
    return not is_feasible(constraint_of(r, kind, label))


def failing_cell(r, kind: str, label: str):
    """The first cell of gains that fail the constraint there, or None."""
    c = constraint_of(r, kind, label)
    if is_feasible(c):
        return None
    return f"fails: {max(c['values']) + 1:.3g} x limit (joint {c['joint']})"


def trial_records(r) -> list[dict]:
    """Every trial of a method with its kind, values and constraint (summary.json)."""
    return [
        {
            "number": n,
            "kind": kind,
            "values": values,
            "table1": table1,
            "constraint": r.constraints.get(n),
            "feasible": r.feasible(n),
        }
        for n, kind, values, table1 in r.trials
    ]


def constraint_section(result) -> list[str]:
    """The table of Table 1's and the tuned gains, train and held out, with the constraint;
    the trials' feasibility; the winner and the paper's ranking."""
    spec = result.spec
    lines = [
        "## The torque constraint",
        "",
        "Constraint per joint: c_j = max |u_j| / L_j - 1 over every control sample of the "
        "run (u: the controller's command, L: the actuator limit), feasible when c_j <= 0 "
        "on every joint. Infeasible trials keep their measured objectives; only feasible "
        "gains are chosen; gains infeasible on a scenario fail it. Cells: "
        + ", ".join(spec.objectives)
        + " (sums over the joints), faithful re-runs.",
        "",
    ]
    lines += _gains_table(result) + _trials_table(result) + _verdict(result)
    return lines


def _gains_table(result) -> list[str]:
    spec = result.spec
    kinds = [("train", ", ".join(s.name for s in spec.train))]
    if spec.validate:
        kinds.append(("validate", ", ".join(s.name for s in spec.validate) + " (held out)"))
    head = (
        "| method | gains | "
        + " | ".join(f"{where}: objectives | command / limit" for _, where in kinds)
        + " |"
    )
    lines = [head, "|---|---|" + "---|---|" * len(kinds)]
    for m, r in result.methods.items():
        for label in ("table1", "tuned"):
            if label == "tuned" and not r.improved:
                name = "tuned: none feasible" if r.chosen_trial is None else "tuned = Table 1"
                lines.append(f"| {m} | {name} |" + " |" * (2 * len(kinds)))
                continue
            cells = []
            for kind, _ in kinds:
                values = (r.train_objective if kind == "train" else r.validate_objective).get(
                    label
                )
                cells += [
                    " / ".join(_fmt(v) for v in values) if values else _why(r, kind, label),
                    describe(constraint_of(r, kind, label)),
                ]
            gains = "Table 1" if label == "table1" else f"tuned (trial {r.chosen_trial})"
            lines.append(f"| {m} | {gains} | " + " | ".join(cells) + " |")
    return lines + [""]


def _why(r, kind, label) -> str:
    runs = (r.train if kind == "train" else r.validate).get(label, {})
    why = runs.get("failed") if isinstance(runs, dict) else None
    return f"failed: {why.split(';')[0]}" if why else "not run"


def _trials_table(result) -> list[str]:
    rows = []
    for m, r in result.methods.items():
        done = [(n, v) for n, kind, v, _ in r.trials if kind == "complete"]
        ok = [v[0] for n, v in done if r.feasible(n)]
        ratios = [max(r.constraints[n]["values"]) + 1 for n, _ in done if n in r.constraints]
        median = f"{np.median(ratios):.3g}" if ratios else "n/a"
        best = _fmt(min(ok)) if ok else "none"
        counts = [r.counts["counted"], len(ok), len(done) - len(ok), r.counts["failed"]]
        rows.append([m, *map(str, counts), median, best])
    head = ["method", "counted", "feasible", "infeasible", "failed runs"]
    head += ["median command / limit", "best feasible " + result.spec.objectives[0]]
    return (
        ["Trials (at the trials' integration setting): how many met the constraint.", ""]
        + table(head, rows)
        + [""]
    )


def _verdict(result) -> list[str]:
    spec = result.spec
    kind = "validate" if spec.validate else "train"
    where = "held-out" if spec.validate else "train"
    lines = []
    for label, name in (("tuned", "tuned"), ("table1", "Table 1's")):
        order = _order(result, kind, label)
        failing = [m for m in result.methods if m not in order]
        lines.append(
            f"- With {name} gains, {where} order by {spec.objectives[0]}: "
            + (", ".join(order) or "none feasible")
            + (f"; failing: {', '.join(failing)}" if failing else "")
            + "."
        )
        if len(order) >= 2:
            a, b = (_objective(result.methods[m], kind, label) for m in order[:2])
            lines.append(
                f"  {order[0]} wins: {spec.objectives[0]} {_fmt(a[0])} against "
                f"{order[1]}'s {_fmt(b[0])} ({b[0] / a[0]:.3g} x)"
                + "".join(
                    f", {o} {_fmt(x)} against {_fmt(y)}"
                    for o, x, y in zip(spec.objectives[1:], a[1:], b[1:])
                )
                + "."
            )
        paper = [m for m in PAPER_ORDER if m in result.methods]
        if len(paper) >= 2:
            stands = [m for m in order if m in paper] == paper
            lines.append(
                f"  The paper's ranking ({', '.join(paper)}) "
                + ("stands." if stands else "does not stand.")
            )
    return ["### Winner and the paper's ranking", ""] + lines + [""]


def _order(result, kind, label) -> list[str]:
    """Methods whose gains ran there and met the constraint, best first objective first."""
    ok = {}
    for m, r in result.methods.items():
        values = _objective(r, kind, label)
        if values is not None and not fails(r, kind, label):
            ok[m] = values[0]
    return sorted(ok, key=ok.get)


def _objective(r, kind, label):
    return (r.train_objective if kind == "train" else r.validate_objective).get(label)


def _fmt(x) -> str:
    return "n/a" if x is None or not math.isfinite(x) else f"{x:.4g}"
