"""The spec of `fara-drake calibrate` (TOML); the format is documented in
fara_drake/optimize/calibrate/run.py. Everything is checked at load time, naming the field."""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

from ...config.scenario import PAPER_CASES, Scenario, apply_overrides, parse_path
from ...controllers import PAPER_METHODS, get_method
from ...errors import InputError, SweepError
from ...paper.values import PAPER_IAE, PAPER_RMSE
from ..spec_checks import is_number, names, read_spec, scenarios, unknown_fields, whole

METRICS = ("iae", "rmse")
SAMPLERS = ("tpe", "cmaes")
SPEC_KEYS = {
    "name",
    "trials",
    "seed",
    "sampler",
    "fast_trials",
    "duration",
    "near_best",
    "slice_points",
    "slice_refine",
    "slice_passes",
    "start",
    "note",
    "rmse_weight",
    "unknowns",
    "fixed",
    "fit",
    "validate",
    "targets",
}
GROUP_KEYS = {"cases", "methods", "metrics"}
PAPER_TARGETS = {"iae": PAPER_IAE, "rmse": PAPER_RMSE}
PAPER_DURATION = 15.0
NEAR_BEST = 0.01  # see calibrate.py, "Spread"
SLICE_POINTS = 6  # see calibrate.py, "Slices"
SLICE_REFINE = 3
SLICE_PASSES = 2
RMSE_WEIGHT = 0.1  # see calibrate.py, "Objective"
# Scenario fields that set a controller's Table 1 parameters by another path.
GAIN_PATHS = {"perturbations.tde_delay": "it sets A5's TDE delay j"}


class CalibrateError(SweepError):
    """A bad calibration spec or model file; the message names the field."""


@dataclass(frozen=True)
class Unknown:
    """One value to identify: an `apply_overrides` path searched over [low, high]."""

    path: str
    low: float
    high: float
    log: bool

    def width(self, a: float, b: float) -> float:
        """|b - a| as a share of the range, on the unknown's own scale."""
        f = (lambda x: math.log(x)) if self.log else (lambda x: x)
        return abs(f(b) - f(a)) / (f(self.high) - f(self.low))


@dataclass(frozen=True)
class Cell:
    """One number of a table: `metric` of `method` on joint `joint` (0-based) of `case`."""

    metric: str
    case: str
    method: str
    joint: int
    target: float
    weight: float

    @property
    def key(self) -> str:
        return f"{self.metric} {self.case} {self.method} j{self.joint + 1}"


@dataclass(frozen=True)
class CalibrateSpec:
    name: str
    trials: int
    seed: int
    sampler: str
    fast_trials: bool
    duration: float | None
    near_best: float
    slice_points: int
    slice_refine: int
    slice_passes: int
    rmse_weight: float
    unknowns: tuple[Unknown, ...]
    fixed: dict  # path -> value, in every trial and the result
    start: dict  # path -> value of the first trial (some unknowns)
    fit: tuple[Cell, ...]
    validate: tuple[Cell, ...]
    scenarios: dict  # case name -> Scenario (the base, duration applied)
    sources: dict  # case name -> paper case name or absolute TOML path
    targets: str  # "paper" or "spec"
    note: str = ""  # said in calibrated.toml, SUMMARY.md and reproduce's report

    def cases(self, cells) -> list[str]:
        return list(dict.fromkeys(c.case for c in cells))

    def methods(self, cells, case=None) -> list[str]:
        return list(dict.fromkeys(c.method for c in cells if case is None or c.case == case))

    def fingerprint(self) -> dict:
        """What a resumed study must share with the spec (the budget may change); the
        cases also by content, and the sampler's seed (tune.TuneSpec.fingerprint)."""
        from ..spec_checks import scenario_digest

        return {
            "seed": self.seed,
            "cases_content": {k: scenario_digest(self.scenarios[k]) for k in self.cases(self.fit)},
            "unknowns": [[u.path, u.low, u.high, u.log] for u in self.unknowns],
            "fixed": {k: _plain(v) for k, v in self.fixed.items()},
            "fit": [[c.key, c.target, c.weight] for c in self.fit],
            "cases": {k: self.sources[k] for k in self.cases(self.fit)},
            "duration": self.duration,
            "fast_trials": self.fast_trials,
            "sampler": self.sampler,
            **({"start": self.start} if self.start else {}),
        }


def _plain(value):
    return list(value) if isinstance(value, tuple) else value


def load_spec(path) -> CalibrateSpec:
    return spec_from_dict(
        read_spec(path, "calibration spec", CalibrateError), Path(path).parent, source=str(path)
    )


def spec_from_dict(
    data: dict, folder: Path = Path("."), source: str = "calibrate"
) -> CalibrateSpec:
    unknown_fields(data, SPEC_KEYS, source, CalibrateError)
    where = lambda key: f"{source}: {key}"  # noqa: E731
    trials = whole(data.get("trials", 100), where("trials"), 1, CalibrateError)
    seed = whole(data.get("seed", 0), where("seed"), 0, CalibrateError)
    sampler = data.get("sampler", "tpe")
    if sampler not in SAMPLERS:
        raise CalibrateError(
            f"{where('sampler')} = {sampler!r}: must be one of {', '.join(SAMPLERS)}"
        )
    fast = data.get("fast_trials", True)
    if not isinstance(fast, bool):
        raise CalibrateError(f"{where('fast_trials')} = {fast!r}: expected true or false")
    near_best = _positive(data.get("near_best", NEAR_BEST), where("near_best"))
    slice_points = whole(
        data.get("slice_points", SLICE_POINTS), where("slice_points"), 0, CalibrateError
    )
    if slice_points == 1:
        raise CalibrateError(
            f"{where('slice_points')} = 1: 0 (no slices) or at least 2 (the ends of each range)"
        )
    slice_refine = whole(
        data.get("slice_refine", SLICE_REFINE), where("slice_refine"), 0, CalibrateError
    )
    slice_passes = whole(
        data.get("slice_passes", SLICE_PASSES), where("slice_passes"), 1, CalibrateError
    )
    rmse_weight = _positive(data.get("rmse_weight", RMSE_WEIGHT), where("rmse_weight"))
    duration = data.get("duration")
    if duration is not None and not is_number(duration):
        raise CalibrateError(f"{where('duration')} = {duration!r}: expected a number of seconds")
    targets = data.get("targets")
    groups = {key: _groups(data.get(key), where(key), key == "fit") for key in ("fit", "validate")}
    sources, cases = {}, {}
    for key, parts in groups.items():
        for i, group in enumerate(parts):
            at = where(f"{key}.cases" if len(parts) == 1 else f"{key}[{i}].cases")
            for s in scenarios(
                group["cases"],
                folder,
                duration,
                at,
                sources,
                CalibrateError,
                required=key == "fit",
            ):
                cases[s.name] = s
                group.setdefault("names", []).append(s.name)
    if targets is None and duration is not None and duration != PAPER_DURATION:
        raise CalibrateError(
            f"{where('duration')} = {duration!r}: the paper's tables are "
            f"{PAPER_DURATION:g} s runs; a horizon of its own needs targets of "
            f"its own ([targets])"
        )
    table = _targets(targets, where("targets"))
    cells = {
        key: _union(_cells(group, table, rmse_weight, cases, where(key)) for group in parts)
        for key, parts in groups.items()
    }
    fitted = {c.key for c in cells["fit"]}
    cells["validate"] = tuple(c for c in cells["validate"] if c.key not in fitted)
    if any(g["cases"] for g in groups["validate"]) and not cells["validate"]:
        raise CalibrateError(
            f"{where('validate')}: every cell it names is fitted; a held-out "
            f"cell must not be fitted"
        )
    fixed = _fixed(data.get("fixed", {}), where("fixed"), list(cases.values()))
    unknowns = _unknowns(data.get("unknowns"), where("unknowns"), list(cases.values()), fixed)
    start = _start(data.get("start", {}), where("start"), unknowns)
    return CalibrateSpec(
        str(data.get("name", Path(source).stem)),
        trials,
        seed,
        sampler,
        fast,
        duration,
        near_best,
        slice_points,
        slice_refine,
        slice_passes,
        rmse_weight,
        unknowns,
        fixed,
        start,
        cells["fit"],
        cells["validate"],
        cases,
        sources,
        "paper" if targets is None else "spec",
        _text(data.get("note", ""), where("note")),
    )


def _text(value, where) -> str:
    if not isinstance(value, str):
        raise CalibrateError(f"{where} = {value!r}: expected a string")
    return " ".join(value.split())


def _positive(value, where) -> float:
    if not (is_number(value) and value > 0):
        raise CalibrateError(f"{where} = {value!r}: expected a positive number")
    return float(value)


def _groups(value, where, required) -> list[dict]:
    """[fit] / [validate] as one table, or as an array of tables ([[fit]]) whose cells are
    united: e.g. every method on one case and A5 alone on the other."""
    if isinstance(value, list):
        if not value:
            raise CalibrateError(f"{where} = []: expected at least one table of cases")
        return [_group(v, f"{where}[{i}]", True) for i, v in enumerate(value)]
    return [_group(value, where, required)]


def _union(parts) -> tuple[Cell, ...]:
    out = {}
    for cells in parts:
        out.update((c.key, c) for c in cells if c.key not in out)
    return tuple(out.values())


def _group(value, where, required) -> dict:
    if value is None:
        if required:
            raise CalibrateError(f'{where}: missing; e.g. [fit] cases = ["sinusoidal"]')
        return {"cases": [], "methods": list(PAPER_METHODS), "metrics": ["iae"]}
    if not isinstance(value, dict):
        raise CalibrateError(f"{where} = {value!r}: expected a table with cases, methods, metrics")
    unknown_fields(value, GROUP_KEYS, where, CalibrateError)
    if "cases" not in value:
        raise CalibrateError(
            f"{where}.cases: missing (paper cases {', '.join(PAPER_CASES)} or scenario TOMLs)"
        )
    methods = names(value.get("methods", list(PAPER_METHODS)), f"{where}.methods", CalibrateError)
    for m in methods:
        try:
            get_method(m)
        except InputError as err:
            raise CalibrateError(f"{where}.methods: {err}") from None
    metrics = names(value.get("metrics", ["iae"]), f"{where}.metrics", CalibrateError)
    for m in metrics:
        if m not in METRICS:
            raise CalibrateError(f"{where}.metrics: {m!r} is not one of {', '.join(METRICS)}")
    return {"cases": value["cases"], "methods": methods, "metrics": metrics}


def _targets(value, where) -> dict:
    """metric -> case -> method -> per-joint values: the paper's, or the spec's table
    [targets.CASE.METHOD] iae = [...], rmse = [...]."""
    if value is None:
        return PAPER_TARGETS
    if not isinstance(value, dict) or not all(isinstance(v, dict) for v in value.values()):
        raise CalibrateError(
            f"{where}: expected tables [targets.CASE.METHOD] with iae / rmse lists"
        )
    out = {m: {} for m in METRICS}
    for case, methods in value.items():
        for method, table in methods.items():
            if not isinstance(table, dict):
                raise CalibrateError(
                    f"{where}.{case}.{method} = {table!r}: expected a table with iae and/or rmse"
                )
            unknown_fields(table, METRICS, f"{where}.{case}.{method}", CalibrateError)
            for metric, values in table.items():
                if not (
                    isinstance(values, list)
                    and values
                    and all(is_number(x) and x > 0 for x in values)
                ):
                    raise CalibrateError(
                        f"{where}.{case}.{method}.{metric} = {values!r}: "
                        f"expected positive numbers, one per joint"
                    )
                out[metric].setdefault(case, {})[method] = tuple(float(x) for x in values)
    return out


def _cells(group, table, rmse_weight, cases, where) -> tuple[Cell, ...]:
    out = []
    for case in group.get("names", []):
        n = cases[case].num_joints
        for method in group["methods"]:
            for metric in group["metrics"]:
                values = table[metric].get(case, {}).get(method)
                if values is None or len(values) != n:
                    have = "" if values is None else f" (it has {len(values)} values)"
                    raise CalibrateError(
                        f"{where}: no target {metric} of {method} on {case} for its {n} joints"
                        f"{have}; the paper's tables have {', '.join(PAPER_CASES)} x "
                        f"{', '.join(PAPER_METHODS)} on 3 joints, other targets go in [targets]"
                    )
                weight = 1.0 if metric == "iae" else rmse_weight
                out += [Cell(metric, case, method, j, values[j], weight) for j in range(n)]
    return tuple(out)


# --- unknowns and fixed settings -----------------------------------------------------------


def check_path(path: str, where: str, what: str = "an unknown") -> None:
    """Refuses a path that would change a controller gain (never calibrated)."""
    try:
        keys = parse_path(path)
    except InputError as err:
        raise CalibrateError(f"{where}: {err}") from None
    if path in GAIN_PATHS:
        raise CalibrateError(
            f"{where}: {path!r} {GAIN_PATHS[path]}, a Table 1 parameter; "
            f"calibrate never changes a controller gain (the unknowns are the "
            f"plant's and the simulation's)"
        )
    if keys[0] != "params":
        return
    if len(keys) < 3 or not isinstance(keys[2], str):
        raise CalibrateError(f"{where}: {path!r}: name one setting, e.g. params.A5.tde_torque")
    method, name = keys[1], keys[2]
    try:
        cls = get_method(method).params
    except InputError as err:
        raise CalibrateError(f"{where}: {path!r}: {err}") from None
    field = cls.__dataclass_fields__.get(cls.aliases.get(name, name)) if cls else None
    if field is not None and field.metadata.get("rule") is not None:
        raise CalibrateError(
            f"{where}: {path!r} is a controller gain of {method} (Table 1); "
            f"calibrate never changes a gain: the unknowns are the plant's and "
            f"the simulation's (settings that are no gain, such as "
            f"params.A5.tde_torque, may be fixed)"
        )
    if field is not None and what == "an unknown":
        raise CalibrateError(
            f"{where}: {path!r} is a setting, not a number to fit: put it in "
            f"[fixed] (one calibration per setting compares them)"
        )


def _fixed(value, where, cases) -> dict:
    if not isinstance(value, dict):
        raise CalibrateError(f'{where} = {value!r}: expected a table of "path" = value')
    for path, x in value.items():
        check_path(path, f"{where}.{path!r}", "a fixed setting")
        for scenario in cases:
            _apply(scenario, {path: x}, f"{where}.{path!r}")
    return dict(value)


def _unknowns(value, where, cases, fixed) -> tuple[Unknown, ...]:
    if not isinstance(value, dict) or not value:
        raise CalibrateError(
            f'{where}: expected a table of "path" = {{log = [low, high]}} or '
            f"{{linear = [low, high]}}, at least one"
        )
    out = []
    for path, entry in value.items():
        at = f"{where}.{path!r}"
        check_path(path, at)
        if path in fixed:
            raise CalibrateError(f"{at}: also in [fixed]; a path is either fixed or fitted")
        out.append(_range(path, entry, at))
    # Each end of each range, the other unknowns at their low ends, with the fixed settings.
    lows = {u.path: u.low for u in out}
    for u in out:
        for scenario in cases:
            for x in (u.low, u.high):
                values = {**fixed, **lows, u.path: x}
                try:
                    changes = overrides(scenario, values)
                except CalibrateError as err:
                    raise CalibrateError(f"{where}.{u.path!r}: {err}") from None
                _apply(scenario, changes, f"{where}.{u.path!r}")
    return tuple(out)


def _start(value, where, unknowns) -> dict:
    """The first trial's values of some unknowns (the others: the sampler's first pick)."""
    if not isinstance(value, dict):
        raise CalibrateError(f'{where} = {value!r}: expected a table of "path" = value')
    ranges = {u.path: u for u in unknowns}
    for path, x in value.items():
        u = ranges.get(path)
        if u is None:
            raise CalibrateError(f"{where}.{path!r}: not one of the unknowns")
        if not (is_number(x) and u.low <= x <= u.high):
            raise CalibrateError(
                f"{where}.{path!r} = {x!r}: must be a number in its range [{u.low:g}, {u.high:g}]"
            )
    return {k: float(v) for k, v in value.items()}


def _range(path, entry, where) -> Unknown:
    if isinstance(entry, list):
        entry = {"linear": entry}
    if not (isinstance(entry, dict) and len(entry) == 1 and set(entry) <= {"log", "linear"}):
        raise CalibrateError(
            f"{where} = {entry!r}: expected {{log = [low, high]}}, "
            f"{{linear = [low, high]}} or [low, high] (linear)"
        )
    ((scale, bounds),) = entry.items()
    if not (
        isinstance(bounds, list)
        and len(bounds) == 2
        and all(is_number(x) for x in bounds)
        and bounds[0] < bounds[1]
    ):
        raise CalibrateError(
            f"{where} = {entry!r}: a range is [low, high], numbers with low < high"
        )
    if scale == "log" and bounds[0] <= 0:
        raise CalibrateError(f"{where} = {entry!r}: a log range needs low > 0")
    return Unknown(path, float(bounds[0]), float(bounds[1]), scale == "log")


def _apply(scenario: Scenario, changes: dict, where: str) -> Scenario:
    try:
        return apply_overrides(scenario, changes)
    except InputError as err:
        raise CalibrateError(f"{where}: {err}") from None


# --- a trial's values as scenario overrides -------------------------------------------------

LIMIT = "perturbations.torque_limit"


def overrides(scenario: Scenario, values: dict) -> dict:
    """`values` ({path: value}) as overrides of `scenario`. Per-joint lists that are
    empty or one value for all joints in the scenario (actuator limits, lags, slew rates)
    take a number for every joint at once, and their elements (`X[i]`) become one full
    list: the joints not named keep the scenario's value; where the list is empty, the
    actuator limits are the arm's effort limits (where Drake clamps anyway), and any other
    list needs every joint named. (The arm's inertial lists do this themselves.)"""
    out, lists = {}, {}
    for path, value in values.items():
        keys = parse_path(path)
        whole = keys[:-1] if isinstance(keys[-1], int) else keys
        current = _joint_list(scenario, whole)
        if current is None:
            out[path] = value
        elif whole is keys:  # the whole list: a number for every joint
            out[path] = [value] * scenario.num_joints if is_number(value) else value
        else:
            lists.setdefault(path.rpartition("[")[0], (current, {}))[1][keys[-1]] = value
    for path, (current, elements) in lists.items():
        out[path] = _full_list(scenario, path, current, elements)
    return out


def _joint_list(scenario: Scenario, keys):
    """The tuple at `keys` if it is a per-joint list with fewer values than joints (and
    not one the arm fills in itself), else None."""
    value = scenario
    for key in keys:
        if isinstance(key, int) or hasattr(value, "per_joint") or key == "params":
            return None
        value = getattr(value, key, None)
        if value is None:
            return None
    return value if isinstance(value, tuple) and len(value) < scenario.num_joints else None


def _full_list(scenario, path: str, current: tuple, elements: dict) -> list[float]:
    n = scenario.num_joints
    if current:
        full = [float(current[0])] * n
    elif path == LIMIT:
        from ...plant.model import effort_limits, make_plant

        full = [float(x) for x in effort_limits(make_plant(scenario.arm))]
    else:
        missing = sorted(set(range(n)) - set(elements))
        full = [None] * n
        if missing and all(i < n for i in elements):
            raise CalibrateError(
                f"{path}[{missing[0]}]: {path} is empty in {scenario.name!r}, "
                f"so every joint's value must be given (or {path} as one "
                f"number for all)"
            )
    for i, value in elements.items():
        if i >= n:
            raise CalibrateError(f"{path}[{i}]: the scenario {scenario.name!r} has {n} joints")
        full[i] = float(value)
    return full
