"""Parameter sweeps: many closed-loop runs from one spec, on local cores or a Dask cluster.

The spec and its points are `studies.sweep_spec` (the format: docs/specs.md, "Sweep");
its names are re-exported here. Each point is one run, recorded (whatever its outcome) as
DIR/points/<id>.json as soon as it finishes, so an interrupted sweep resumes where it
stopped; DIR/results.csv is the tidy table of all of them.
"""

from __future__ import annotations

import csv
import io
import json
import math
import re
import time
import traceback
from pathlib import Path

from ..config.scenario import Scenario
from ..errors import InputError, SweepError
from ..output.ownership import claim
from ..output.results import atomic_write_text, json_safe, remove_leftovers
from .sweep_spec import (
    MAX_POINTS,
    Axis,
    Point,
    SweepFile,
    SweepSpec,
    apply_point,
    check_size,
    check_work,
    count_points,
    estimated_cost,
    load_spec,
    points,
    spec_from_dict,
)

__all__ = [
    "MAX_POINTS",
    "Axis",
    "Point",
    "SweepFile",
    "SweepSpec",
    "apply_point",
    "check_size",
    "check_work",
    "count_points",
    "estimated_cost",
    "load_spec",
    "points",
    "spec_from_dict",
    "run_point",
    "run_sweep",
    "read_table",
    "table_csv",
    "connect",
]

METRIC_KEYS = ("rmse", "iae", "convergence_time", "chattering", "max_abs_torque")


def _metric_columns(m) -> dict:
    """rmse1, rmse2, ..., iae1, ...: one column per metric and joint."""
    return {f"{key}{j + 1}": x for key in METRIC_KEYS for j, x in enumerate(getattr(m, key))}


def run_point(base: Scenario, point: Point, timeout=None) -> dict:
    """Simulates one point; always returns a row (status "ok", "error" or "diverged").
    A point past `timeout` s of wall-clock time (default: deadline.default_timeout of its
    cost) is an error saying so."""
    from ..errors import RunTimedOut, SimulationDiverged
    from ..runtime.deadline import MIN_SECONDS, deadline, default_timeout
    from ..sim import metrics
    from ..sim.preflight import run_cost
    from ..sim.simulation import resolve_params, simulate

    row = {
        "id": point.id,
        "index": point.index,
        "method": point.method,
        **{k: v for k, v in point.values},
    }
    start = time.perf_counter()
    try:
        with deadline(timeout or MIN_SECONDS, f"point {point.id} ({point.method}), its set-up"):
            scenario = apply_point(base, point)
            params = resolve_params(scenario, point.method)
        limit = timeout or default_timeout(run_cost(scenario))
        with deadline(limit, f"point {point.id} ({point.method})"):
            m = metrics.compute(simulate(scenario, point.method, params))
        row.update(status="ok", error="", **_metric_columns(m))
    except SimulationDiverged as err:
        row.update(status="diverged", error=str(err))
    except (RunTimedOut, InputError, ArithmeticError) as err:
        row.update(status="error", error=str(err))
    except Exception as err:  # a sweep records every failure and goes on
        row.update(
            status="error",
            error=f"{type(err).__name__}: {err}; "
            + traceback.format_exc(limit=2).splitlines()[-1],
        )
    row["wall"] = time.perf_counter() - start
    return json_safe(row)


def run_sweep(
    spec: SweepSpec, out_dir, jobs=None, scheduler=None, progress=None, timeout=None
) -> list[dict]:
    """Runs every point not yet recorded under out_dir; returns all rows in point order.
    Each point has `timeout` seconds of wall-clock time (default: runtime.deadline's).
    A point that crashes its worker is recorded as an error like any failed point, and
    results.csv is written in the end whatever the points did."""
    out_dir = Path(out_dir)
    todo_all = points(spec)
    done = _recorded(out_dir)
    todo = [p for p in todo_all if p.id not in done]
    by_id = {p.id: p for p in todo}
    if progress:
        progress(
            f"{len(todo_all)} points, {len(todo_all) - len(todo)} already done, "
            f"{len(todo)} to run" + (f" on {scheduler}" if scheduler else "")
        )
    claim(out_dir, "sweep")
    remove_leftovers(out_dir / "points")
    finished = len(todo_all) - len(todo)  # this spec's points only, not a changed spec's
    for row in _execute(spec.base, todo, jobs, scheduler, timeout):
        atomic_write_text(
            out_dir / "points" / f"{row['id']}.json", json.dumps(row) + "\n", clean=False
        )
        done[row["id"]] = row
        finished += 1
        if progress:
            progress(
                f"  [{finished}/{len(todo_all)}] {row['method']} "
                + ", ".join(f"{k}={_short(v)}" for k, v in by_id[row["id"]].values)
                + f": {row['status']} ({row['wall']:.2f} s)"
            )
    rows = [{**done[p.id], "index": p.index} for p in todo_all]
    atomic_write_text(out_dir / "results.csv", table_csv(spec, rows))
    return rows


def failed_row(point: Point, error: str) -> dict:
    """The row of a point whose run never returned (its worker died, the cluster lost it)."""
    return {
        "id": point.id,
        "index": point.index,
        "method": point.method,
        **{k: v for k, v in point.values},
        "status": "error",
        "error": error,
        "wall": 0.0,
    }


def _short(value):
    return f"{value:.4g}" if isinstance(value, float) else str(value)


def _recorded(out_dir: Path) -> dict:
    rows = {}
    for path in sorted((out_dir / "points").glob("*.json")):
        try:
            row = json.loads(path.read_text())
        except (OSError, json.JSONDecodeError):
            continue  # unreadable: run that point again
        if isinstance(row, dict) and isinstance(row.get("id"), str):
            rows[row["id"]] = row
    return rows


def _execute(base, todo, jobs, scheduler, timeout=None):
    """Yields rows as points finish: a Dask cluster if `scheduler`, else local processes."""
    if not todo:
        return
    if scheduler:
        yield from _execute_dask(base, todo, scheduler, timeout)
        return
    from functools import partial

    from ..runtime.pool import process_pool
    from ..runtime.workers import WorkerCrash, isolated_map

    for point, row in isolated_map(
        partial(run_point, base, timeout=timeout),
        todo,
        max(1, min(jobs or 1, len(todo))),
        process_pool,
    ):
        if isinstance(row, WorkerCrash):
            row = failed_row(
                point,
                f"{row.reason} while running this point (a crash in Drake or in the controller)",
            )
        yield row


def connect(scheduler: str):
    """A Dask client of `scheduler`, or a SweepError within CONNECT_TIMEOUT seconds
    (runtime.pool.connect, the one connection path)."""
    from ..runtime.pool import connect as connect_to

    return connect_to(scheduler, SweepError)


def _execute_dask(base, todo, scheduler, timeout=None):
    from dask.distributed import as_completed as dask_completed

    with connect(scheduler) as client:
        futures = {client.submit(run_point, base, p, timeout=timeout, pure=False): p for p in todo}
        for future in dask_completed(futures):
            try:
                yield future.result()
            except Exception as err:  # the cluster lost the point (KilledWorker, ...)
                yield failed_row(futures[future], f"{type(err).__name__}: {err}")


def table_columns(spec: SweepSpec, rows) -> list[str]:
    n = max((int(k[4:]) for r in rows for k in r if re.fullmatch(r"rmse\d+", k)), default=0)
    metrics = [f"{k}{j}" for k in METRIC_KEYS for j in range(1, n + 1)]
    return (
        ["index", "method"]
        + [a.name for a in spec.axes]
        + ["status"]
        + metrics
        + ["error", "wall"]
    )


def table_csv(spec: SweepSpec, rows) -> str:
    columns = table_columns(spec, rows)
    buffer = io.StringIO()
    writer = csv.DictWriter(buffer, columns, extrasaction="ignore", lineterminator="\n")
    writer.writeheader()
    for row in rows:
        writer.writerow({k: ("" if row.get(k) is None else row.get(k)) for k in columns})
    return buffer.getvalue()


def read_table(path) -> list[dict]:
    with open(path) as f:
        return [{k: _number(v) for k, v in row.items()} for row in csv.DictReader(f)]


def _number(text):
    try:
        value = float(text)
    except ValueError:
        return text
    return value if not math.isnan(value) else float("nan")
