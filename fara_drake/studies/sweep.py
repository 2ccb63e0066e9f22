"""Parameter sweeps: many closed-loop runs from one spec, on local cores or a Dask cluster.

A spec (TOML) names a base scenario, the methods and the axes to vary:

    base = "sinusoidal"            # a paper case or a scenario TOML (relative to the spec)
    methods = ["A1", "A5"]
    duration = 5.0                 # optional: overrides the base scenario's
    samples = 20                   # random axes: this many joint samples ...
    seed = 1                       # ... from this seed

    [[axis]]
    name = "perturbations.noise_q" # any path of fara_drake.config.scenario.apply_overrides
    values = [0.0, 1e-5, 1e-4]     # (a field, q0[i], params.A5.a, initial_error[i], ...);
                                   # "params.NAME" sets NAME for each method that has it
    [[axis]]
    name = "initial_error[0]"
    range = [-1.5, 1.5]            # a random axis

Grid axes multiply; random axes are sampled together. Each point is one run, recorded
(whatever its outcome) as DIR/points/<id>.json as soon as it finishes, so an interrupted
sweep resumes where it stopped; DIR/results.csv is the tidy table of all of them.
"""

from __future__ import annotations

import csv
import hashlib
import io
import itertools
import json
import math
import re
import time
import traceback
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..config.scenario import (
    PAPER_CASES,
    Scenario,
    apply_overrides,
    load_scenario,
    read_table_file,
    to_dict,
)
from ..controllers import get_method
from ..errors import InputError, ParameterError, SweepError
from ..output.ownership import claim
from ..output.results import atomic_write_text, json_safe, remove_leftovers
from .axes import check_distinct

METRIC_KEYS = ("rmse", "iae", "convergence_time", "chattering", "max_abs_torque")
SPEC_KEYS = {"base", "methods", "duration", "samples", "seed", "axis", "name"}
MAX_POINTS = 1_000_000


@dataclass(frozen=True)
class Axis:
    name: str
    values: tuple = ()
    range: tuple = ()

    @property
    def random(self) -> bool:
        return bool(self.range)


@dataclass(frozen=True)
class SweepSpec:
    base: Scenario
    methods: tuple[str, ...]
    axes: tuple[Axis, ...]
    samples: int = 0
    seed: int = 0
    name: str = "sweep"


@dataclass(frozen=True)
class Point:
    """One run of a sweep: a method and a value per axis, on a base scenario (whose
    digest is part of the id, so a changed base is never resumed from old results)."""

    index: int
    method: str
    values: tuple = field(default_factory=tuple)  # ((axis name, value), ...)
    base_digest: str = ""

    @property
    def id(self) -> str:
        text = json.dumps([self.base_digest, self.method, [[k, v] for k, v in self.values]])
        return hashlib.sha1(text.encode()).hexdigest()[:12]


def _digest(base: Scenario) -> str:
    return hashlib.sha1(json.dumps(to_dict(base), sort_keys=True).encode()).hexdigest()[:12]


def load_spec(path, base: str | None = None, yes: bool = True) -> SweepSpec:
    """The spec in file `path`; `base` (a paper case or a scenario file, relative to the
    working folder) replaces its base scenario; `yes`: see spec_from_dict."""
    path = Path(path)
    if not path.is_file():  # a FIFO or a device would block the read, a folder fail it
        raise SweepError(
            f"sweep spec {str(path)!r}: "
            + ("not a regular file" if path.exists() else "no such file")
        )
    data = read_table_file(path, SweepError)
    if base is not None:
        data["base"] = base if base in PAPER_CASES else str(Path(base).resolve())
    return spec_from_dict(data, path.parent, source=str(path), yes=yes)


def spec_from_dict(
    data: dict, folder: Path = Path("."), source: str = "sweep", yes: bool = True
) -> SweepSpec:
    """The spec of `data`, every axis value checked. Unless `yes`, a sweep whose points
    cost more than preflight.MAX_CPU_SECONDS at the base run's cost is refused before its
    values are checked one by one (`check_work`)."""
    unknown = sorted(set(data) - SPEC_KEYS)
    if unknown:
        raise SweepError(
            f"{source}: unknown field {unknown[0]!r} (known: {', '.join(sorted(SPEC_KEYS))})"
        )
    base_name = data.get("base", "sinusoidal")
    for key in ("base", "name"):
        if key in data and not (isinstance(data[key], str) and data[key].strip()):
            raise SweepError(f"{source}: {key} = {data[key]!r}: expected a non-empty string")
    if not isinstance(data.get("axis", []), list):
        raise SweepError(
            f"{source}: axis = {data['axis']!r}: expected [[axis]] tables, each "
            f"with a name and values or a range"
        )
    try:
        base = load_scenario(base_name if base_name in PAPER_CASES else folder / base_name)
        if "duration" in data:
            base = apply_overrides(base, {"duration": data["duration"]})
    except InputError as err:
        raise SweepError(f"{source}: base: {err}") from None
    methods = data.get("methods", ["A1", "A2", "A3", "A4", "A5"])
    if not isinstance(methods, list) or not methods:
        raise SweepError(f'{source}: methods = {methods!r}: expected a list such as ["A1", "A5"]')
    for m in methods:
        try:
            get_method(m)
        except InputError as err:
            raise SweepError(f"{source}: methods: {err}") from None
    axes = tuple(_axis(a, i, source) for i, a in enumerate(data.get("axis", [])))
    samples, seed = data.get("samples", 0), data.get("seed", 0)
    for key, value in (("samples", samples), ("seed", seed)):
        if isinstance(value, bool) or not isinstance(value, int) or value < 0:
            raise SweepError(f"{source}: {key} = {value!r}: expected a whole number >= 0")
    if any(a.random for a in axes) and samples < 1:
        raise SweepError(f"{source}: samples = {samples!r}: random axes need samples >= 1")
    spec = SweepSpec(
        base, tuple(methods), axes, samples, seed, str(data.get("name", Path(source).stem))
    )
    check_size(spec, source)
    if not yes:
        check_work(spec, source)
    for axis in axes:
        _check_axis(spec, axis, source)
    check_distinct(axes, spec.methods, source)
    _check_runs(spec, source)
    return spec


def count_points(spec: SweepSpec) -> int:
    """The number of runs, computed without making them (Python integers: no overflow)."""
    grid = math.prod(len(a.values) for a in spec.axes if not a.random)
    draws = spec.samples if any(a.random for a in spec.axes) else 1
    return len(spec.methods) * grid * draws


def check_size(spec: SweepSpec, source: str = "sweep") -> None:
    """A sweep is held in memory point by point: refuse one that cannot be."""
    count = count_points(spec)
    if count > MAX_POINTS:
        sizes = " x ".join(
            [f"{len(spec.methods)} methods"]
            + [f"{len(a.values)} {a.name}" for a in spec.axes if not a.random]
            + ([f"samples = {spec.samples}"] if any(a.random for a in spec.axes) else [])
        )
        raise SweepError(
            f"{source}: {sizes} = {count:.3g} points; a sweep holds at most "
            f"{MAX_POINTS:g} (split it into several sweeps)"
        )


def check_work(spec: SweepSpec, source: str = "sweep") -> None:
    """Refuses (as preflight.check_cost does without --yes) a sweep whose number of points
    times the base run's cost is beyond preflight.MAX_CPU_SECONDS, before any axis value
    is applied: checking a million values one by one takes minutes."""
    from ..sim.preflight import Cost, check_cost, run_cost

    base, count = run_cost(spec.base), count_points(spec)
    try:
        check_cost(
            Cost(base.steps * count, base.seconds * count, base.bytes),
            f"{source}: {count} points at the base run's cost",
            yes=False,
        )
    except InputError as err:
        raise SweepError(str(err)) from None


def estimated_cost(spec: SweepSpec):
    """The cost of all points (fara_drake.sim.preflight.run_cost): the base run's times the
    number of points times each axis's mean factor over its values (for a random axis,
    the larger of its ends)."""
    from ..sim.preflight import Cost, run_cost

    base = run_cost(spec.base)
    factor, memory = 1.0, base.bytes
    for axis in spec.axes:
        if axis.name.startswith("params."):
            continue
        values = axis.range if axis.random else axis.values
        costs = [
            run_cost(apply_point(spec.base, Point(0, spec.methods[0], ((axis.name, v),))))
            for v in values
        ]
        seconds = [c.seconds for c in costs]
        factor *= (max(seconds) if axis.random else sum(seconds) / len(seconds)) / base.seconds
        memory = max([memory] + [c.bytes for c in costs])
    k = count_points(spec) * factor
    return Cost(base.steps * k, base.seconds * k, memory)


def _check_runs(spec: SweepSpec, source: str) -> None:
    """Composes each built-in method's closed loop on the base scenario and runs its first
    sample (about a millisecond each, preflight.check_buildable), so
    an arm, a parameter or a setting that no point can run with is a load-time error. (A
    user's controller is only built in the worker processes, where a crash costs one
    point, not the sweep.)"""
    from ..controllers import METHODS
    from ..sim.preflight import check_buildable, check_inputs
    from ..sim.simulation import resolve_params

    for method in spec.methods:
        try:
            params = resolve_params(spec.base, method)
            check_inputs(spec.base, params)
            if method in METHODS:
                check_buildable(spec.base, method, params)
        except InputError as err:
            raise SweepError(f"{source}: {method} on the base scenario: {err}") from None


def _check_axis(spec: SweepSpec, axis: Axis, source: str) -> None:
    """Applies the axis's values (a random axis: both ends of its range) to the base
    scenario, so a misspelled field, a parameter no method has or a value of the wrong
    kind (a string, NaN, inf) is a load-time error, not a sweep of failed points. Only a
    parameter outside its admissible range, past the first value, is left to its point
    (recorded as an error there): a sweep may probe where a range ends."""
    values = axis.range if axis.random else axis.values
    if axis.name.startswith("params."):
        name = axis.name[len("params.") :]
        owners = [m for m in spec.methods if name.split("[")[0] in _param_names(m)]
        if not owners:
            raise SweepError(
                f"{source}: axis {axis.name!r}: {name!r} is a parameter of none "
                f"of the methods {', '.join(spec.methods)}"
            )
    else:
        owners = spec.methods[:1]
    for k, value in enumerate(values):
        for method in owners:
            try:
                apply_point(spec.base, Point(0, method, ((axis.name, value),)))
            except ParameterError as err:
                if k == 0:
                    raise SweepError(f"{source}: axis {axis.name!r}: {err}") from None
            except InputError as err:
                raise SweepError(f"{source}: axis {axis.name!r}: {err}") from None


def _param_names(method: str) -> set:
    cls = get_method(method).params
    return set(cls.__dataclass_fields__) | set(cls.aliases) if cls is not None else set()


def _axis(data, i, source) -> Axis:
    where = f"{source}: axis[{i}]"
    if not isinstance(data, dict) or "name" not in data:
        raise SweepError(f"{where}: needs a name")
    name = data["name"]
    if not isinstance(name, str) or not name:
        raise SweepError(
            f'{where}: name = {name!r}: expected a field path such as "perturbations.noise_q"'
        )
    extra = sorted(set(data) - {"name", "values", "range"})
    if extra:
        raise SweepError(f"{where}: unknown field {extra[0]!r}")
    if ("values" in data) == ("range" in data):
        raise SweepError(f"{where} ({name}): give either values or range")
    values, rng = data.get("values"), data.get("range")
    if values is not None and (not isinstance(values, list) or not values):
        raise SweepError(f"{where} ({name}): values = {values!r} must be a non-empty list")
    if rng is not None and not (
        isinstance(rng, list)
        and len(rng) == 2
        and all(isinstance(x, (int, float)) and not isinstance(x, bool) for x in rng)
    ):
        raise SweepError(f"{where} ({name}): range = {rng!r} must be [low, high] numbers")
    if rng is not None and not (
        all(math.isfinite(x) for x in rng) and rng[0] < rng[1] and math.isfinite(rng[1] - rng[0])
    ):
        raise SweepError(
            f"{where} ({name}): range = {rng!r} must be finite numbers with low < high"
        )
    return Axis(name, tuple(data.get("values", ())), tuple(data.get("range", ())))


def points(spec: SweepSpec) -> list[Point]:
    """Every run of the sweep, in a fixed order (so ids and results are reproducible)."""
    check_size(spec, f"sweep {spec.name!r}")
    grid = [a for a in spec.axes if not a.random]
    rand = [a for a in spec.axes if a.random]
    combos = list(itertools.product(*[a.values for a in grid])) or [()]
    rng = np.random.default_rng(spec.seed)
    draws = [
        tuple(float(rng.uniform(*a.range)) for a in rand)
        for _ in range(spec.samples if rand else 1)
    ]
    out, digest = [], _digest(spec.base)
    for method in spec.methods:
        for combo in combos:
            for draw in draws:
                values = tuple(zip([a.name for a in grid], combo)) + tuple(
                    zip([a.name for a in rand], draw)
                )
                out.append(Point(len(out), method, values, digest))
    ids = [p.id for p in out]
    if len(set(ids)) != len(ids):
        raise SweepError(
            f"sweep {spec.name!r}: some points repeat (a method or a grid value listed twice)"
        )
    return out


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
        row.update(status="ok", error="")
        for key in METRIC_KEYS:
            for j, x in enumerate(getattr(m, key)):
                row[f"{key}{j + 1}"] = x
    except SimulationDiverged as err:
        row.update(status="diverged", error=str(err))
    except RunTimedOut as err:
        row.update(status="error", error=str(err))
    except (InputError, ArithmeticError) as err:
        row.update(status="error", error=str(err))
    except Exception as err:  # a sweep records every failure and goes on
        row.update(
            status="error",
            error=f"{type(err).__name__}: {err}; "
            + traceback.format_exc(limit=2).splitlines()[-1],
        )
    row["wall"] = time.perf_counter() - start
    return json_safe(row)


def apply_point(base: Scenario, point: Point) -> Scenario:
    """The scenario of one point: its values as overrides of the base. An axis
    `params.NAME` sets NAME for the point's method if that method has it."""
    overrides = {}
    for name, value in point.values:
        keys = name.split(".")
        if keys[0] == "params" and len(keys) == 2:
            if keys[1].split("[")[0] in _param_names(point.method):
                overrides[f'params."{point.method}".{keys[1]}'] = value
        else:
            overrides[name] = value
    return apply_overrides(base, overrides)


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
    for row in _execute(spec.base, todo, jobs, scheduler, timeout):
        atomic_write_text(
            out_dir / "points" / f"{row['id']}.json", json.dumps(row) + "\n", clean=False
        )
        done[row["id"]] = row
        if progress:
            progress(
                f"  [{len(done)}/{len(todo_all)}] {row['method']} "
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
