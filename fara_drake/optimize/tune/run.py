"""Gain tuning on Optuna, with the same budget of closed-loop trials for every method: the
tuning of a TuneSpec (optimize.tune.spec; the format and how each field acts: docs/specs.md,
"Tune"), in the main process, then the faithful re-runs of the candidates and the choice.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np

from ...config.scenario import Scenario
from ...errors import InputError
from ..trials import (
    StudyState,
    default_storage,
    make_sampler,
    open_study,
    run_all,
    run_trials,
    study_session,
    trial_counts,
    trial_event,
    trial_kind,
)
from .constraint import (
    failed_constraint,
    feasible_points,
    is_feasible,
    stored_constraint,
    tell_constraint,
)
from .space import Space, TuneError, with_gains
from .spec import OBJECTIVES, TuneFile, TuneSpec, load_spec, spec_from_dict
from .trial import Task, evaluate, fast

CANDIDATES = 3  # best trials re-run faithfully beside Table 1
MAX_INVALID = 200  # invalid samples in a row before giving up on a space

__all__ = [
    "OBJECTIVES",
    "TuneError",
    "TuneFile",
    "TuneSpec",
    "TuneResult",
    "MethodResult",
    "load_spec",
    "spec_from_dict",
    "run_tune",
    "choose",
    "candidates",
    "default_storage",
]


# --- the tuning, in the main process ----------------------------------------------------


@dataclass
class MethodResult:
    """A method's tuning: the study's trials and the faithful numbers of Table 1's and the
    chosen gains (`train` / `validate`: label -> {scenario: metrics}; objectives likewise)."""

    method: str
    study_name: str
    space: Space
    table1: dict  # parameter symbol -> Table 1's value
    chosen: dict  # parameter symbol -> chosen value (Table 1's if no better)
    chosen_trial: int | None  # None: no trial completed
    table1_trial: int | None
    trials: list  # [(number, kind (see _kind), values, is_table1)]
    pareto: list  # numbers of the Pareto-optimal trials
    overrides: dict  # trial number -> its parameter overrides (complete ones)
    counts: dict  # trials per kind (see _kind) and "counted"
    train: dict = field(default_factory=dict)
    validate: dict = field(default_factory=dict)
    train_objective: dict = field(default_factory=dict)
    validate_objective: dict = field(default_factory=dict)
    candidates: list = field(default_factory=list)  # [(trial number, faithful values or None)]
    constraints: dict = field(default_factory=dict)  # trial number -> its torque constraint
    train_constraint: dict = field(default_factory=dict)  # label -> faithful constraint
    validate_constraint: dict = field(default_factory=dict)

    @property
    def improved(self) -> bool:
        return self.chosen_trial is not None and self.chosen_trial != self.table1_trial

    def feasible(self, number) -> bool:
        """The trial met the torque constraint (always, without one)."""
        return is_feasible(self.constraints.get(number))


@dataclass
class TuneResult:
    spec: TuneSpec
    storage: str
    methods: dict  # method -> MethodResult
    ran: int  # trials run by this invocation
    wall: float


def run_tune(
    spec: TuneSpec,
    out_dir,
    trials=None,
    jobs=1,
    scheduler=None,
    storage=None,
    progress=None,
    timeout=None,
) -> TuneResult:
    """Runs every method's study to `trials` (default: the spec's) counted trials, then the
    faithful re-runs; `progress(event)` gets a dict after each trial and phase. Each trial
    has `timeout` s of wall-clock time (default: tune_trial.time_limit). The scheduler is
    reached and the storage checked before anything is written; one process at a time
    holds the studies (optimize.storage)."""
    start = time.perf_counter()
    names = [f"{spec.name}-{m}" for m in spec.methods]
    with study_session(out_dir, storage, "tune", names, TuneError, jobs, scheduler, timeout) as (
        pool,
        storage,
    ):
        return _tune(spec, pool, storage, trials or spec.trials, progress, start)


def _tune(spec: TuneSpec, pool, storage: str, target: int, progress, start) -> TuneResult:
    limits = {s.name: _torque_limit(spec, s) for s in spec.train + spec.validate}
    states = {m: _MethodState.open(spec, m, storage) for m in spec.methods}
    report = progress or (lambda event: None)
    total = target * len(spec.methods)
    report(
        {
            "kind": "start",
            "total": total,
            "done": sum(min(s.counted, target) for s in states.values()),
            "storage": storage,
        }
    )

    def trial_done(state, trial, result, done):
        report(trial_event(trial, result, done, total, method=state.method))

    ran = run_trials(pool, list(states.values()), target, evaluate, trial_done)
    report({"kind": "phase", "message": "faithful re-runs of Table 1's and the best gains"})
    results = {m: states[m].result() for m in spec.methods}
    _faithful(spec, results, pool, limits)
    return TuneResult(spec, storage, results, ran, time.perf_counter() - start)


def _torque_limit(spec: TuneSpec, scenario: Scenario) -> tuple[float, ...]:
    from ...plant.model import effort_limits, make_plant

    n = scenario.num_joints
    limit = np.asarray(effort_limits(make_plant(scenario.arm)), dtype=float)
    if scenario.perturbations.torque_limit:
        limit = np.minimum(limit, np.broadcast_to(scenario.perturbations.torque_limit, (n,)))
    if spec.torque_limit:
        limit = np.broadcast_to(np.asarray(spec.torque_limit, dtype=float), (n,))
    return tuple(float(x) for x in limit)


class _MethodState(StudyState):
    """One method's Optuna study, as this process asks and tells it."""

    def __init__(self, spec, method, study):
        super().__init__(study, len(spec.objectives))
        self.spec, self.method = spec, method
        self.space = spec.spaces[method]
        self.limits = tuple(_torque_limit(spec, s) for s in spec.train)

    @classmethod
    def open(cls, spec, method, storage):
        try:
            sampler = _sampler(spec)
        except ImportError as err:
            raise TuneError(f"sampler = {spec.sampler!r}: {err} (pip install cmaes)") from None
        study = open_study(
            storage,
            f"{spec.name}-{method}",
            sampler,
            len(spec.objectives),
            spec.fingerprint(),
            spec.spaces[method].table1(),
            {"table1": True},
            TuneError,
        )
        return cls(spec, method, study)

    def tell(self, trial, result) -> None:
        if self.spec.torque_constraint and result["status"] != "pruned":
            n = self.spec.train[0].num_joints
            tell_constraint(trial, result.get("constraint") or failed_constraint(n))
        super().tell(trial, result)

    def snapshot(self) -> tuple:
        return tuple(self.history) if self.spec.pruner != "none" else ()

    def ask(self):
        from optuna.trial import TrialState

        for _ in range(MAX_INVALID):
            trial = self.study.ask()
            table1 = bool(trial.user_attrs.get("table1"))
            values = {
                d.name: trial.suggest_float(d.name, d.low, d.high, log=d.log)
                for d in self.space.dimensions
            }
            overrides = self.space.overrides(values, table1)
            try:
                for s in self.spec.train:
                    with_gains(s, self.method, overrides)
            except InputError as err:
                trial.set_user_attr("invalid", str(err))
                self.study.tell(trial, state=TrialState.FAIL)
                continue
            trial.set_user_attr("overrides", _plain(overrides))
            spec = self.spec
            return trial, Task(
                self.method,
                overrides,
                tuple(fast(s) if spec.fast_trials else s for s in spec.train),
                spec.objectives,
                self.limits,
                spec.prune_at,
                "none" if table1 else spec.pruner,
                self.snapshot(),
                constrain=spec.torque_constraint,
            )
        raise TuneError(
            f"space.{self.method}: {MAX_INVALID} samples in a row broke "
            f"{self.method}'s parameter rules; narrow the space"
        )

    def result(self) -> MethodResult:
        trials = self.study.get_trials(deepcopy=False)
        rows = [(t.number, _kind(t), t.values, bool(t.user_attrs.get("table1"))) for t in trials]
        table1 = next(
            (t for t in trials if t.user_attrs.get("table1") and _kind(t) == "complete"), None
        )
        pareto = (
            [t.number for t in self.study.best_trials if _kind(t) == "complete"]
            if any(_kind(t) == "complete" for t in trials)
            else []
        )
        overrides = {
            t.number: _as_overrides(t.user_attrs.get("overrides", {}))
            for t in trials
            if _kind(t) == "complete"
        }
        return MethodResult(
            self.method,
            self.study.study_name,
            self.space,
            _plain(self.space.defaults),
            {},
            None,
            table1.number if table1 else None,
            rows,
            pareto,
            overrides,
            trial_counts(trials),
            constraints={
                t.number: stored_constraint(t) for t in trials if stored_constraint(t) is not None
            },
        )


_kind = trial_kind


def _plain(overrides: dict) -> dict:
    return {k: list(v) if isinstance(v, tuple) else v for k, v in overrides.items()}


def _sampler(spec: TuneSpec):
    return make_sampler(spec.sampler, spec.seed, spec.population)


# --- candidates, faithful re-runs and the choice ------------------------------------------


def candidates(result: MethodResult, multi: bool) -> list[int]:
    """Trial numbers to re-run faithfully: Table 1's, then up to CANDIDATES best by the
    choice rule on the trials' own values."""
    complete = {n: v for n, kind, v, _ in result.trials if kind == "complete"}
    if not complete:
        return []
    base = complete.get(result.table1_trial)
    pool = [
        n
        for n in (result.pareto if multi else complete)
        if n != result.table1_trial and result.feasible(n)
    ]
    if not result.feasible(result.table1_trial):
        base = None  # an infeasible Table 1 is no reference (it is still re-run)
    if multi and base is not None:
        pool = [n for n in pool if all(a <= b for a, b in zip(complete[n][1:], base[1:]))]
    pool.sort(key=lambda n: complete[n])
    head = [result.table1_trial] if result.table1_trial in complete else []
    return head + pool[:CANDIDATES]


def choose(points: dict, table1, multi: bool):
    """The chosen key of `points` (key -> objective values or None): the lowest first
    objective among those no worse than Table 1's (`table1`, a key) on the others."""
    ok = {k: v for k, v in points.items() if v is not None}
    if not ok:
        return None
    base = ok.get(table1)
    if multi and base is not None:
        ok = {k: v for k, v in ok.items() if all(a <= b for a, b in zip(v[1:], base[1:]))}
    # Table 1 first, so a tie keeps it.
    order = sorted(ok, key=lambda k: (ok[k][0], k != table1))
    return order[0]


def _faithful(spec: TuneSpec, results: dict, pool, limits) -> None:
    """Re-runs the candidates on train with each scenario's own integrator, chooses, then
    runs Table 1's and the chosen gains on the validate scenarios."""
    tasks = {
        (m, n): _task(spec, m, r.overrides[n], spec.train, limits, f"{m} trial {n}", True)
        for m, r in results.items()
        for n in candidates(r, spec.multi)
    }
    done = _run_all(pool, tasks)
    validate = {}
    for m, r in results.items():
        validate.update(_choose(spec, m, r, tasks, done, limits))
    for (m, label), out in _run_all(pool, validate).items():
        _record_validate(results[m], label, out)
    for r in results.values():  # Table 1 kept: its held-out numbers are the tuned ones
        if r.chosen_trial is not None and not r.improved and "table1" in r.validate:
            r.validate["tuned"] = r.validate["table1"]
            if "table1" in r.validate_objective:
                r.validate_objective["tuned"] = r.validate_objective["table1"]
                r.validate_constraint["tuned"] = r.validate_constraint.get("table1")


def _task(spec: TuneSpec, m, overrides, scenarios, limits, label, prune) -> Task:
    """A re-run of `overrides` on `scenarios` (pruned at spec.prune_at on train only)."""
    return Task(
        m,
        overrides,
        scenarios,
        spec.objectives,
        tuple(limits[s.name] for s in scenarios),
        horizons=spec.prune_at if prune else (),
        label=label,
        constrain=spec.torque_constraint,
    )


def _choose(spec: TuneSpec, m, r, tasks, done, limits) -> dict:
    """Records method m's faithful candidates and chooses among them; returns the validate
    tasks of Table 1's and the chosen gains."""
    faithful = {n: done[(m, n)].get("values") for (mm, n) in tasks if mm == m}
    held = {n: done[(m, n)].get("constraint") for n in faithful}
    r.candidates = sorted(faithful.items())
    base = r.table1_trial if is_feasible(held.get(r.table1_trial)) else None
    pick = choose(feasible_points(faithful, held), base, spec.multi)
    r.chosen_trial = pick
    validate = {}
    for label, n in (("table1", r.table1_trial), ("tuned", pick)):
        if n is None or done.get((m, n), {}).get("status") != "complete":
            continue
        r.train[label] = done[(m, n)]["metrics"]
        r.train_objective[label] = done[(m, n)]["values"]
        r.train_constraint[label] = done[(m, n)].get("constraint")
        if spec.validate and not (label == "tuned" and n == r.table1_trial):
            overrides = tasks[(m, n)].overrides
            where = f"{m} {label} on validate"
            validate[(m, label)] = _task(spec, m, overrides, spec.validate, limits, where, False)
    overrides = tasks[(m, pick)].overrides if pick is not None else {}
    params = with_gains(spec.train[0], m, overrides).as_dict()
    r.chosen = _plain({k: params[k] for k in r.table1})
    return validate


def _record_validate(r, label: str, out: dict) -> None:
    if out["status"] == "complete":
        r.validate[label] = out["metrics"]
        r.validate_objective[label] = out["values"]
        r.validate_constraint[label] = out.get("constraint")
    else:
        r.validate[label] = {"failed": out["error"]}


def _as_overrides(stored: dict) -> dict:
    return {k: tuple(v) if isinstance(v, list) else v for k, v in stored.items()}


def _run_all(pool, tasks: dict) -> dict:
    return run_all(pool, evaluate, tasks)
