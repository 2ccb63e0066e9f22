"""What a sweep runs: its spec (`SweepFile`, a TOML or YAML file documented field by field in
docs/specs.md), checked when it is loaded, and its points (`points`: one run each, in a
fixed order). Running them is `studies.sweep`."""

from __future__ import annotations

import hashlib
import itertools
import json
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from ..config.documents import read_table_file
from ..config.presets import with_preset
from ..config.scenario import Scenario, apply_overrides, case_source, load_scenario, to_dict
from ..config.spec import Refused, entry, is_number, load, resolved, shown, whole_at_least
from ..controllers import PAPER_METHODS, code_digest, get_method
from ..errors import InputError, ParameterRangeError, SweepError
from .axes import check_distinct, has_param, param_axis

MAX_POINTS = 1_000_000
NON_EMPTY = {"rule": "expected a non-empty string", "test": lambda s: bool(s.strip())}


def _range(value) -> tuple[float, float]:
    """A random axis's [low, high]: finite numbers, low < high, a finite width."""
    if not (
        isinstance(value, list)
        and len(value) == 2
        and all(isinstance(x, (int, float)) and not isinstance(x, bool) for x in value)
    ):
        raise Refused("must be [low, high] numbers")
    low, high = value
    if not (is_number(low) and is_number(high) and low < high and math.isfinite(high - low)):
        raise Refused("must be finite numbers with low < high")
    return (low, high)


@dataclass(frozen=True)
class Axis:
    """One `[[axis]]` table: a field that takes each of `values` in turn (a grid axis; grid
    axes multiply) or is drawn uniformly from `range` (a random axis; random axes are
    drawn together, `samples` times)."""

    name: str = entry(
        doc="any path of `apply_overrides` (a field, `q0[i]`, `params.A5.a`, "
        '`initial_error[i]`, ...); `"params.NAME"` sets NAME for each method that has it, '
        '`"params.A5.NAME"` on A5\'s points only. Each value is checked on the base scenario '
        "with each method it changes before any point runs",
        rule='expected a field path such as "perturbations.noise_q"',
        test=bool,
        hint='e.g. name = "perturbations.noise_q"',
    )
    values: tuple[Any, ...] = entry(
        (), doc="the values of a grid axis", rule="must be a non-empty list", test=bool
    )
    range: tuple[float, ...] = entry(
        (),
        doc="`[low, high]` of a random axis",
        parse=_range,
        rule="[low, high]: finite numbers, low < high",
    )

    def __post_init__(self):
        if bool(self.values) == bool(self.range):
            raise InputError(f"({self.name}) give either values or range")

    @property
    def random(self) -> bool:
        return bool(self.range)


@dataclass(frozen=True)
class SweepFile:
    """A sweep spec: a base scenario, the methods, the axes to vary. Each point is one run,
    recorded (whatever its outcome) as DIR/points/<id>.json as soon as it finishes, so an
    interrupted sweep resumes where it stopped; DIR/results.csv is the tidy table of all."""

    base: str = entry(
        "sinusoidal",
        doc="a paper case, a shipped scenario (`fara_at2_6dof`) or a scenario file (relative "
        "to the spec), read as `run --case` reads it",
        **NON_EMPTY,
    )
    methods: tuple[str, ...] = entry(
        PAPER_METHODS,
        doc="the methods; each runs every point",
        rule='expected a list such as ["A1", "A5"]',
        test=bool,
    )
    duration: float | None = entry(None, doc="overrides the base scenario's (s)")
    samples: int = entry(0, doc="random axes: this many draws ...", **whole_at_least(0))
    seed: int = entry(0, doc="... from this seed", **whole_at_least(0))
    axis: tuple[Axis, ...] = entry(
        (),
        doc="the axes, `[[axis]]` tables (below)",
        rule="expected [[axis]] tables, each with a name and values or a range",
    )
    name: str | None = entry(None, doc="the sweep's name (default: the file's stem)", **NON_EMPTY)
    preset: str | None = entry(
        None,
        doc="a preset applied to the base scenario (`run --preset`; its fields win)",
    )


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
    """One run of a sweep: a method and a value per axis, on a base scenario. The base's
    digest and that of a user's controller file (controllers.code_digest; none for a
    built-in method) are part of the id, so a changed base or an edited controller is
    never resumed from old results."""

    index: int
    method: str
    values: tuple = field(default_factory=tuple)  # ((axis name, value), ...)
    base_digest: str = ""
    code_digest: str = ""

    @property
    def id(self) -> str:
        key = [self.base_digest, self.method, [[k, v] for k, v in self.values]]
        if self.code_digest:  # a built-in's id is as it was before plugins were hashed
            key.append(self.code_digest)
        return hashlib.sha1(json.dumps(key).encode()).hexdigest()[:12]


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
        data["base"] = case_source(base)
    return spec_from_dict(data, path.parent, source=str(path), yes=yes)


def spec_from_dict(
    data: dict, folder: Path = Path("."), source: str = "sweep", yes: bool = True
) -> SweepSpec:
    """The spec of `data` (a SweepFile's table), every axis value checked. Unless `yes`, a
    sweep whose points cost more than preflight.MAX_CPU_SECONDS at the base run's cost is
    refused before its values are checked one by one (`check_work`)."""
    table = load(SweepFile, data, source, SweepError)
    for m in table.methods:
        try:
            get_method(m)
        except InputError as err:
            raise SweepError(f"{source}: methods: {err}") from None
    if any(a.random for a in table.axis) and table.samples < 1:
        raise SweepError(f"{source}: samples = {table.samples!r}: random axes need samples >= 1")
    spec = resolved(SweepSpec, table, source, base=_base(table, folder, source), axes=table.axis)
    check_size(spec, source)
    if not yes:
        check_work(spec, source)
    _check_runs(spec, source)  # the base first: what no point can run is the base's fault
    for axis in spec.axes:
        _check_axis(spec, axis, source)
    check_distinct(spec.axes, spec.methods, source)
    return spec


def _base(table: SweepFile, folder: Path, source: str) -> Scenario:
    """The base scenario, with the spec's duration and preset applied."""
    try:
        base = load_scenario(case_source(table.base, folder))
        if table.duration is not None:
            base = apply_overrides(base, {"duration": table.duration})
    except InputError as err:
        raise SweepError(f"{source}: base: {err}") from None
    if table.preset is not None:
        (base,) = with_preset((base,), table.preset, source, SweepError)
    return base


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
    from ..sim.preflight import check_buildable

    for method in spec.methods:
        try:
            params = check_point(spec.base, Point(0, method))
            if method in METHODS:
                check_buildable(spec.base, method, params)
        except InputError as err:
            raise SweepError(f"{source}: {method} on the base scenario: {err}") from None


def check_point(base: Scenario, point: Point, scenario: Scenario | None = None):
    """The point's scenario (or `scenario`, when made already) and its method's parameters,
    made as `run_point` makes them and checked as `run` checks them before simulating
    (preflight: the inputs, the metrics' window, a built-in method's parameters fitting the
    arm and the control period), without building its diagram; returns the parameters.
    Raises InputError naming the field."""
    from ..controllers import METHODS
    from ..sim.preflight import check_fits, check_inputs, check_window
    from ..sim.simulation import resolve_params

    scenario = scenario or apply_point(base, point)
    params = resolve_params(scenario, point.method)
    check_window(scenario)
    check_inputs(scenario, params)
    if point.method in METHODS:
        check_fits(scenario, params)
    return params


def _check_axis(spec: SweepSpec, axis: Axis, source: str) -> None:
    """Checks each of the axis's values (a random axis: both ends of its range) on the base
    scenario with each method it applies to (`check_point`), so a misspelled field, a
    parameter no method has, a value of the wrong kind (a string, NaN, inf) or one that does
    not fit the arm, the control period or the metrics' window is a load-time error naming
    the axis and the value, not a sweep of failed points. Only a parameter outside the
    paper's admissible range (ParameterRangeError), past the first value, is left to its
    point (recorded as an error there): a sweep may probe where a range ends."""
    values = axis.range if axis.random else axis.values
    owners = _owners(spec, axis, source)
    same = not axis.name.startswith("params.")  # one scenario for every method's point
    for k, value in enumerate(values):
        scenario = None
        for method in owners:
            point = Point(0, method, ((axis.name, value),))
            try:
                if same and scenario is None:
                    scenario = apply_point(spec.base, point)
                check_point(spec.base, point, scenario)
            except ParameterRangeError as err:
                if k == 0:
                    raise SweepError(f"{source}: axis {axis.name!r}: {err}") from None
            except InputError as err:
                raise SweepError(
                    f"{source}: axis {axis.name!r}, value {shown(value, 60)}: {err}"
                ) from None


def _owners(spec: SweepSpec, axis: Axis, source: str) -> list[str]:
    """The methods whose points an axis changes: `params.NAME` each method that has NAME,
    `params.METHOD.NAME` that method's, any other axis every method's."""
    try:
        target = param_axis(axis.name)
    except InputError as err:
        raise SweepError(f"{source}: axis {axis.name!r}: {err}") from None
    if target is None:
        return list(spec.methods)
    method, name = target
    if method is None:
        owners = [m for m in spec.methods if has_param(m, name)]
        if not owners:
            raise SweepError(
                f"{source}: axis {axis.name!r}: {name!r} is a parameter of none "
                f"of the methods {', '.join(spec.methods)}"
            )
        return owners
    if method not in spec.methods:
        raise SweepError(
            f"{source}: axis {axis.name!r}: {method!r} is not one of the sweep's methods "
            f"({', '.join(spec.methods)})"
        )
    if not has_param(method, name):
        raise SweepError(f"{source}: axis {axis.name!r}: {name!r} is not a parameter of {method}")
    return [method]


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
        code = code_digest(method)
        for combo in combos:
            for draw in draws:
                values = tuple(zip([a.name for a in grid], combo)) + tuple(
                    zip([a.name for a in rand], draw)
                )
                out.append(Point(len(out), method, values, digest, code))
    ids = [p.id for p in out]
    if len(set(ids)) != len(ids):
        raise SweepError(
            f"sweep {spec.name!r}: some points repeat (a method or a grid value listed twice)"
        )
    return out


def apply_point(base: Scenario, point: Point) -> Scenario:
    """The scenario of one point: its values as overrides of the base. An axis
    `params.NAME` sets NAME for the point's method if that method has it, an axis
    `params.METHOD.NAME` only on METHOD's points (not on A5R's through inheritance)."""
    overrides = {}
    for name, value in point.values:
        target = param_axis(name)
        if target is None or target[0] == point.method:
            overrides[name] = value
        elif target[0] is None and has_param(point.method, target[1]):
            overrides[f'params."{point.method}".{name[len("params.") :]}'] = value
    return apply_overrides(base, overrides)
