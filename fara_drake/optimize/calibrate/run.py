"""Calibration: the values of the model the paper did not publish, identified from the
paper's own Tables 2-5 on Optuna; controller gains are never changed. This module runs the
calibration of a CalibrateSpec (optimize.calibrate.spec; the format, the objective, the
slices and the spread: docs/specs.md, "Calibrate"): the trials, the slices through the
best, and each unknown's spread. Outputs: optimize/calibrate/report.py.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field

import numpy as np

from ...config.scenario import apply_overrides, parse_path
from ...errors import InputError
from ..trials import (
    StudyState,
    make_sampler,
    open_study,
    run_all,
    run_trials,
    study_session,
    trial_counts,
    trial_kind,
)
from ..tune.trial import fast
from .spec import CalibrateError, CalibrateSpec, Unknown, load_spec, overrides, spec_from_dict
from .trial import Task, evaluate, objective

MAX_INVALID = 200  # samples in a row that no case accepts before giving up
BOUND_SHARE = 0.02  # a spread this close to an end of the range (share of it) reaches it
UNIDENTIFIED_SHARE = 0.5  # a spread this wide (share of the range) is not identified
MIN_NEAR = 3  # fewer near-best trials than this leave the spread unresolved

__all__ = [
    "CalibrateError",
    "CalibrateSpec",
    "CalibrateResult",
    "load_spec",
    "spec_from_dict",
    "run_calibrate",
    "spread",
]


@dataclass
class UnknownResult:
    unknown: Unknown
    best: float
    low: float  # the spread: range over the near-best trials
    high: float
    base: object  # the base model's value (None: the case has none)
    status: str  # identified | bounded below | bounded above | not identified |
    # unresolved (fewer than MIN_NEAR near-best trials)


@dataclass
class CalibrateResult:
    spec: CalibrateSpec
    storage: str
    study_name: str
    trials: list  # [(number, kind, objective or None, {path: value})]
    best_trial: int  # the best trial (the slices go through it)
    best_from: str  # "trial N", or "slice of PATH through trial N" if one beat it
    best: dict  # path -> value of the unknowns at the best point
    best_objective: float  # its objective (on the trials' integration)
    trial_objective: float  # the best trial's
    threshold: float  # the near-best objective bound
    near: list  # numbers of the near-best trials
    slices: list  # slice points, see _slices
    unknowns: list  # [UnknownResult]
    counts: dict
    faithful: dict = field(default_factory=dict)  # "before" / "after" -> {case: {method: metrics}}
    failures: dict = field(default_factory=dict)  # "before" / "after" -> error
    ran: int = 0
    wall: float = 0.0

    @property
    def values(self) -> dict:
        """The identified model: fixed settings and the best unknowns, as override paths."""
        return {**self.spec.fixed, **self.best}

    @property
    def near_points(self) -> int:
        """How many points (trials and slice points) are within the near-best bound."""
        return len(self.near) + sum(
            _finite(p["objective"]) and p["objective"] <= self.threshold for p in self.slices
        )

    def objective(self, label: str, cells) -> float | None:
        measured = self.faithful.get(label)
        return objective(cells, measured) if measured is not None and cells else None


class _CalibrationState(StudyState):
    def __init__(self, spec: CalibrateSpec, study):
        super().__init__(study, 1)
        self.spec = spec
        self.scenarios = tuple(
            fast(spec.scenarios[c]) if spec.fast_trials else spec.scenarios[c]
            for c in spec.cases(spec.fit)
        )
        self.methods = {c: tuple(spec.methods(spec.fit, c)) for c in spec.cases(spec.fit)}

    def ask(self):
        from optuna.trial import TrialState

        for _ in range(MAX_INVALID):
            trial = self.study.ask()
            sampled = {
                u.path: trial.suggest_float(u.path, u.low, u.high, log=u.log)
                for u in self.spec.unknowns
            }
            values = {**self.spec.fixed, **sampled}
            try:
                for s in self.scenarios:
                    apply_overrides(s, overrides(s, values))
            except InputError as err:
                trial.set_user_attr("invalid", str(err))
                self.study.tell(trial, state=TrialState.FAIL)
                continue
            return trial, Task(
                values, self.scenarios, self.methods, self.spec.fit, f"trial {trial.number}"
            )
        raise CalibrateError(
            f"unknowns: {MAX_INVALID} samples in a row were refused by the "
            f"cases; narrow the ranges"
        )


def run_calibrate(
    spec: CalibrateSpec,
    out_dir,
    trials=None,
    jobs=1,
    scheduler=None,
    storage=None,
    progress=None,
    timeout=None,
) -> CalibrateResult:
    """Runs the study to `trials` (default: the spec's) counted trials, then the faithful
    runs of the base model and of the best trial; `progress(event)` gets a dict after each
    trial and phase. Each trial has `timeout` s of wall-clock time (default: its cost's);
    the scheduler is reached and the storage checked before anything is written, and one
    process at a time holds the study (optimize.storage)."""
    start = time.perf_counter()
    with study_session(
        out_dir,
        storage,
        "calibrate",
        [f"calibrate-{spec.name}"],
        CalibrateError,
        jobs,
        scheduler,
        timeout,
    ) as (pool, storage):
        result = _calibrate(spec, pool, storage, trials or spec.trials, progress)
    result.wall = time.perf_counter() - start
    return result


def _calibrate(spec: CalibrateSpec, pool, storage: str, target: int, progress):
    try:
        sampler = make_sampler(spec.sampler, spec.seed, multivariate=True)
    except ImportError as err:
        raise CalibrateError(f"sampler = {spec.sampler!r}: {err} (pip install cmaes)") from None
    name = f"calibrate-{spec.name}"
    state = _CalibrationState(
        spec,
        open_study(
            storage,
            name,
            sampler,
            1,
            spec.fingerprint(),
            spec.start or None,
            {"start": True},
            CalibrateError,
        ),
    )
    report = progress or (lambda event: None)
    report(
        {"kind": "start", "total": target, "done": min(state.counted, target), "storage": storage}
    )

    def trial_done(_, trial, result, done):
        report(
            {
                "kind": "trial",
                "number": trial.number,
                "status": result["status"],
                "values": result.get("values"),
                "error": result.get("error", ""),
                "wall": result["wall"],
                "done": done,
                "total": target,
            }
        )

    ran = run_trials(pool, [state], target, evaluate, trial_done)
    trials, done = _completed(state.study)
    report(
        {
            "kind": "phase",
            "message": f"slices through the best trial ({spec.slice_points} points per unknown)",
        }
    )
    slices = _slices(state, done, pool, report)
    result = _result(spec, state.study, storage, trials, done, slices)
    report(
        {"kind": "phase", "message": "faithful runs of the base model and the identified values"}
    )
    _faithful(spec, result, pool)
    result.ran = ran
    return result


def _completed(study):
    """(every trial, the completed ones with a finite objective as (number, objective,
    params))."""
    trials = study.get_trials(deepcopy=False)
    done = [
        (t.number, t.values[0], dict(t.params))
        for t in trials
        if trial_kind(t) == "complete" and t.values and math.isfinite(t.values[0])
    ]
    if not done:
        why = next(
            (t.user_attrs.get("failure") for t in trials if "failure" in t.user_attrs), "none ran"
        )
        raise CalibrateError(f"study {study.study_name!r}: no trial completed ({why})")
    return trials, done


def slice_grid(unknown: Unknown, points: int) -> list[float]:
    """`points` values evenly spread over the range on the unknown's scale, ends included."""
    if points < 2:
        return []
    if unknown.log:
        return [float(x) for x in np.geomspace(unknown.low, unknown.high, points)]
    return [float(x) for x in np.linspace(unknown.low, unknown.high, points)]


def _slices(state, done, pool, report=lambda event: None) -> list:
    """The objective along each unknown through the best point (the others at its values),
    on the trials' integration: the grid, then `slice_refine` bisections of each side's
    crossing of the near-best bound; again through a slice point that beat it, up to
    `slice_passes` passes. Each point is {"pass", "unknown", "value", "objective" (None:
    failed), "params"}. Kept in the study, so a resume with the same best trial does not
    run them again."""
    spec, study = state.spec, state.study
    number, value, center = min(done, key=lambda row: row[1])
    key = {
        "trial": number,
        "points": spec.slice_points,
        "refine": spec.slice_refine,
        "passes": spec.slice_passes,
    }
    stored = study.user_attrs.get("slices")
    if stored and all(stored.get(k) == v for k, v in key.items()):
        return stored["values"]
    out = []
    for k in range(1, spec.slice_passes + 1 if spec.slice_points else 1):
        out += _slice_pass(state, pool, k, center, value, report)
        top = min(
            (p for p in out if _finite(p["objective"])), key=lambda p: p["objective"], default=None
        )
        if top is None or top["objective"] >= value:
            break
        center, value = top["params"], top["objective"]
    study.set_user_attr("slices", {**key, "values": out})
    return out


def _finite(v) -> bool:
    return v is not None and math.isfinite(v)


def _slice_pass(state, pool, k: int, center: dict, value: float, report) -> list:
    spec = state.spec

    def each(key, r):
        shown = f"objective {r['values'][0]:.4g}" if r["status"] == "complete" else r["error"][:60]
        report({"kind": "point", "message": f"pass {k}: {key[0]} = {key[1]:.4g}: {shown}"})

    def run(points):
        tasks = {
            (u.path, x): Task(
                {**spec.fixed, **center, u.path: x},
                state.scenarios,
                state.methods,
                spec.fit,
                f"slice {u.path} = {x:g}",
            )
            for u, x in points
        }
        return [
            {
                "pass": k,
                "unknown": path,
                "value": x,
                "params": {**center, path: x},
                "objective": r["values"][0] if r["status"] == "complete" else None,
                "wall": round(r["wall"], 4),
            }
            for (path, x), r in run_all(pool, evaluate, tasks, each).items()
        ]

    out = run([(u, x) for u in spec.unknowns for x in slice_grid(u, spec.slice_points)])
    for _ in range(spec.slice_refine):
        low = min([value, *(p["objective"] for p in out if _finite(p["objective"]))])
        bound, _ = near_best([(None, low, None)], spec.near_best)
        cut = [(p["unknown"], p["value"], p["objective"]) for p in out]
        middles = [
            (u, mid)
            for u in spec.unknowns
            for mid in crossings(u, center[u.path], value, cut, bound)
        ]
        if not middles:
            break
        out += run(middles)
    return out


def crossings(unknown: Unknown, best: float, best_value: float, points, bound: float):
    """The middles (on the unknown's scale) of the brackets where its slice leaves the
    near-best bound, one per side: between the outermost point within it that is joined
    to the best, and the next one beyond."""
    f = math.log if unknown.log else (lambda x: x)
    g = math.exp if unknown.log else (lambda x: x)
    cut = sorted([(x, v) for path, x, v in points if path == unknown.path] + [(best, best_value)])
    inside = [v is not None and math.isfinite(v) and v <= bound for _, v in cut]
    at = cut.index((best, best_value))
    out = []
    for step in (-1, 1):
        i = at
        while 0 <= i + step < len(cut) and inside[i + step]:
            i += step
        if 0 <= i + step < len(cut):
            out.append(g(0.5 * (f(cut[i][0]) + f(cut[i + step][0]))))
    return out


def _result(spec, study, storage, trials, done, slices) -> CalibrateResult:
    rows = [
        (t.number, trial_kind(t), t.values[0] if t.values else None, dict(t.params))
        for t in trials
    ]
    best_number, best_value, _ = min(done, key=lambda row: row[1])
    # Every point evaluated: the trials, and the slices.
    points = [(n, v, p) for n, v, p in done]
    points += [(None, p["objective"], p["params"]) for p in slices if _finite(p["objective"])]
    threshold, _ = near_best(points, spec.near_best)
    close = [p for _, v, p in points if v <= threshold]
    near = sorted(n for n, v, _ in points if n is not None and v <= threshold)
    top = min(range(len(points)), key=lambda i: points[i][1])
    best = points[top][2]
    best_from = f"trial {best_number}"
    if points[top][0] is None:
        k = next(p["pass"] for p in slices if p["params"] is best)
        best_from = f"the slices through trial {best_number} (pass {k})"
    unknowns = [
        spread(u, best[u.path], [p[u.path] for p in close], base_value(spec, u.path))
        for u in spec.unknowns
    ]
    if len(close) < MIN_NEAR:
        for u in unknowns:
            u.status = "unresolved"
    return CalibrateResult(
        spec,
        storage,
        study.study_name,
        rows,
        best_number,
        best_from,
        {u.path: float(best[u.path]) for u in spec.unknowns},
        points[top][1],
        best_value,
        threshold,
        near,
        list(slices),
        unknowns,
        trial_counts(trials),
    )


def near_best(done, tolerance: float):
    """(objective bound, keys of the points within it) over `done` = [(key, objective,
    params)]: sqrt(objective) <= sqrt(best) + tolerance (module docstring, "Spread")."""
    best = min(v for _, v, _ in done)
    bound = (math.sqrt(best) + tolerance) ** 2
    return bound, [n for n, v, _ in done if v <= bound]


def spread(unknown: Unknown, best: float, values, base) -> UnknownResult:
    """An unknown's spread over the near-best trials' `values`, and what it says."""
    low, high = min(values), max(values)
    lower = unknown.width(unknown.low, low) <= BOUND_SHARE
    upper = unknown.width(high, unknown.high) <= BOUND_SHARE
    if unknown.width(low, high) >= UNIDENTIFIED_SHARE or (lower and upper):
        status = "not identified"
    elif lower:
        status = "bounded above"  # the low end of the range is as good: only an upper bound
    elif upper:
        status = "bounded below"
    else:
        status = "identified"
    return UnknownResult(unknown, float(best), float(low), float(high), base, status)


def base_value(spec: CalibrateSpec, path: str):
    """The value `path` has in the first fitted case as it is (None where it has none,
    such as the actuator limits of a case without any)."""
    from ...plant.model import ArmSpec

    scenario = spec.scenarios[spec.cases(spec.fit)[0]]
    keys = parse_path(path)
    value = scenario
    if keys[0] == "params":
        value, keys = scenario.params_for(keys[1]), keys[2:]
    for i, key in enumerate(keys):
        try:
            if isinstance(key, int):  # one value of a list stands for every joint
                value = value[0] if len(value) == 1 else value[key]
            elif isinstance(value, ArmSpec) and i + 1 < len(keys):
                value = value.per_joint(key)  # the URDF's values where the field is empty
            else:
                value = getattr(value, key)
        except (IndexError, AttributeError, TypeError):
            return None
    return value


def _faithful(spec: CalibrateSpec, result: CalibrateResult, pool) -> None:
    """The base model and the best trial on every fitted and held-out case, each case on
    its own integrator."""
    cells = spec.fit + spec.validate
    cases = spec.cases(cells)
    methods = {c: tuple(spec.methods(cells, c)) for c in cases}
    scenarios = tuple(spec.scenarios[c] for c in cases)
    tasks = {
        label: Task(values, scenarios, methods, (), label)
        for label, values in (("before", {}), ("after", result.values))
    }
    for label, out in run_all(pool, evaluate, tasks).items():
        if out["status"] == "complete":
            result.faithful[label] = out["metrics"]
        else:
            result.failures[label] = out["error"]
