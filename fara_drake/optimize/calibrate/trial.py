"""One evaluation of `fara-drake calibrate`, as a worker runs it: a set of values on the
cases, every method a cell needs, and the objective over the cells."""

from __future__ import annotations

import math
from dataclasses import dataclass

from ...config.scenario import Scenario, apply_overrides
from ...errors import TrialFailed
from ...sim import metrics as metrics_lib
from ..trials import evaluated
from .spec import Cell, overrides


@dataclass(frozen=True)
class Task:
    values: dict  # path -> value (fixed and unknowns); {}: the base model
    scenarios: tuple[Scenario, ...]  # the cases to run, as they run (fast or faithful)
    methods: dict  # case name -> methods to run on it
    cells: tuple[Cell, ...]  # the cells of the objective
    label: str = ""
    timeout: float | None = None  # s of wall-clock time (None: the default)


def objective(cells, measured: dict) -> float:
    """The weighted mean of ln(measured / target)^2 over `cells` (docs/specs.md,
    "Calibrate", Objective); `measured` is {case: {method: Metrics dict}}."""
    total = sum(c.weight for c in cells)
    return (
        math.fsum(c.weight * math.log(cell_value(c, measured) / c.target) ** 2 for c in cells)
        / total
    )


def cell_value(cell: Cell, measured: dict) -> float:
    return float(measured[cell.case][cell.method][cell.metric][cell.joint])


def run_case(scenario: Scenario, values: dict, methods) -> dict:
    """{method: Metrics dict} of `methods` on `scenario` with `values` applied."""
    from ...sim.simulation import simulate

    changed = apply_overrides(scenario, overrides(scenario, values)) if values else scenario
    return {m: metrics_lib.compute(simulate(changed, m)).as_dict() for m in methods}


def evaluate(task: Task) -> dict:
    """Runs the task; always returns a result: status "complete" with `values` =
    [objective] and `metrics`, or "failed" with the reason in `error`."""
    from ..tune.trial import time_limit

    runs = [s for s in task.scenarios for _ in task.methods[s.name]]
    return evaluated(
        lambda: _evaluate(task),
        {"label": task.label, "intermediate": {}},
        time_limit(runs, task.timeout),
        task.label or "a trial",
    )


def _evaluate(task: Task) -> dict:
    measured = {s.name: run_case(s, task.values, task.methods[s.name]) for s in task.scenarios}
    bad = [
        c
        for c in task.cells
        if not (cell_value(c, measured) > 0 and math.isfinite(cell_value(c, measured)))
    ]
    if bad:
        raise TrialFailed(
            f"{bad[0].key} = {cell_value(bad[0], measured)!r}: a ratio to the "
            f"target needs a positive finite value"
        )
    value = objective(task.cells, measured) if task.cells else math.nan
    return {"status": "complete", "values": [value], "metrics": measured, "error": ""}
