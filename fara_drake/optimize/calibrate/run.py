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
    trial_event,
    trial_kind,
)
from ..tune.trial import fast
from .slices import crossings as crossings  # re-exported, as before
from .slices import run_slices
from .spec import CalibrateError, CalibrateSpec, load_spec, overrides, spec_from_dict
from .spread import MIN_NEAR, finite, near_best, spread
from .trial import Task, evaluate, objective

MAX_INVALID = 200  # samples in a row that no case accepts before giving up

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
    slices: list  # slice points, see slices.run_slices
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
            finite(p["objective"]) and p["objective"] <= self.threshold for p in self.slices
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
    state = _CalibrationState(spec, _open(spec, storage))
    report = progress or (lambda event: None)
    report(
        {"kind": "start", "total": target, "done": min(state.counted, target), "storage": storage}
    )

    def trial_done(_, trial, result, done):
        report(trial_event(trial, result, done, target))

    ran = run_trials(pool, [state], target, evaluate, trial_done)
    trials, done = _completed(state.study)
    report(
        {
            "kind": "phase",
            "message": f"slices through the best trial ({spec.slice_points} points per unknown)",
        }
    )
    slices = run_slices(state, done, pool, report)
    result = _result(spec, state.study, storage, trials, done, slices)
    report(
        {"kind": "phase", "message": "faithful runs of the base model and the identified values"}
    )
    _faithful(spec, result, pool)
    result.ran = ran
    return result


def _open(spec: CalibrateSpec, storage: str):
    """The study "calibrate-<name>", its first trial at the spec's [start] values."""
    try:
        sampler = make_sampler(spec.sampler, spec.seed, multivariate=True)
    except ImportError as err:
        raise CalibrateError(f"sampler = {spec.sampler!r}: {err} (pip install cmaes)") from None
    return open_study(
        storage,
        f"calibrate-{spec.name}",
        sampler,
        1,
        spec.fingerprint(),
        spec.start or None,
        {"start": True},
        CalibrateError,
    )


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


def _result(spec, study, storage, trials, done, slices) -> CalibrateResult:
    rows = [
        (t.number, trial_kind(t), t.values[0] if t.values else None, dict(t.params))
        for t in trials
    ]
    best_number, best_value, _ = min(done, key=lambda row: row[1])
    # Every point evaluated: the trials, and the slices.
    points = [(n, v, p) for n, v, p in done]
    points += [(None, p["objective"], p["params"]) for p in slices if finite(p["objective"])]
    threshold, _ = near_best(points, spec.near_best)
    close = [p for _, v, p in points if v <= threshold]
    near = sorted(n for n, v, _ in points if n is not None and v <= threshold)
    top = min(range(len(points)), key=lambda i: points[i][1])
    best = points[top][2]
    best_from = f"trial {best_number}"
    if points[top][0] is None:
        k = next(p["pass"] for p in slices if p["params"] is best)
        best_from = f"the slices through trial {best_number} (pass {k})"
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
        _spreads(spec, best, close),
        trial_counts(trials),
    )


def _spreads(spec: CalibrateSpec, best: dict, close: list) -> list:
    """Each unknown's spread over the near-best points `close`; all unresolved with fewer
    than MIN_NEAR of them."""
    unknowns = [
        spread(u, best[u.path], [p[u.path] for p in close], base_value(spec, u.path))
        for u in spec.unknowns
    ]
    if len(close) < MIN_NEAR:
        for u in unknowns:
            u.status = "unresolved"
    return unknowns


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
