"""The cells as `fara-drake calibrate`'s reports show them: measured / target, the cells
grouped by metric and case, and the other cells of the cases run (neither fitted nor held
out)."""

from __future__ import annotations

import math

from .run import CalibrateResult
from .spec import PAPER_TARGETS, Cell
from .trial import cell_value

BAND = (0.9, 1.1)
TARGETS = {"paper": "the paper's Tables 2-5", "spec": "the spec's own [targets]"}


def ratio(cell: Cell, measured) -> float | None:
    if measured is None:
        return None
    return cell_value(cell, measured) / cell.target


def describe_cells(cells) -> str:
    """'iae on sinusoidal: A1, A2 (6 cells)' per metric and case."""
    groups = {}
    for c in cells:
        groups.setdefault((c.metric, c.case), []).append(c.method)
    parts = [
        f"{m.upper()} of {', '.join(dict.fromkeys(ms))} on {case}"
        for (m, case), ms in groups.items()
    ]
    return "; ".join(parts) + f" ({len(cells)} cells)" if cells else "none"


def other_cells(result: CalibrateResult) -> list[Cell]:
    """The cells of the cases run that are neither fitted nor held out, where a target
    exists (the paper's tables, or the spec's own)."""
    spec = result.spec
    used = {c.key for c in spec.fit + spec.validate}
    measured = result.faithful.get("before") or result.faithful.get("after") or {}
    out = []
    for case, methods in measured.items():
        for method in methods:
            for metric in ("iae", "rmse"):
                values = (
                    PAPER_TARGETS[metric].get(case, {}).get(method)
                    if spec.targets == "paper"
                    else None
                )
                if values is None or len(values) != spec.scenarios[case].num_joints:
                    continue
                weight = 1.0 if metric == "iae" else spec.rmse_weight
                out += [
                    c
                    for j in range(len(values))
                    if (c := Cell(metric, case, method, j, values[j], weight)).key not in used
                ]
    return out


def within(cells, measured) -> int:
    return sum(BAND[0] <= ratio(c, measured) <= BAND[1] for c in cells) if measured else 0


def rms_log(objective):
    return math.sqrt(objective) if objective is not None else None
