"""Gain tuning on Optuna, with the same budget of closed-loop trials for every method.

A spec (TOML) names the methods, the budget, the objectives and the scenarios:

    name = "fair"
    methods = ["A1", "A5"]            # any registered method (default A1-A5)
    trials = 100                      # per method: every method gets the same budget (50)
    objectives = ["iae", "chattering"]  # one: single objective; several: a Pareto front (iae)
    train = ["exponential"]           # paper cases or scenario TOMLs, relative to the spec
    validate = ["sinusoidal"]         # held out: only Table 1's and the chosen gains run here
    duration = 5.0                    # horizon of every run (default: each scenario's)
    seed = 1                          # of the sampler (0)
    sampler = "tpe"                   # one objective: "tpe" (default) or "cmaes";
                                      # several: "nsga2" (default) or "tpe"
    population = 20                   # NSGA-II's population size (20)
    pruner = "median"                 # one objective: "median" (default), "percentile"
                                      # (25th) or "none"; several: "none" only
    prune_at = [2.0, 3.0, 4.0]        # horizons (s) of the intermediate reports (default:
                                      # 40, 60, 80 % of the shortest train run, from 1.51 s)
    fast_trials = true                # trials on RK5 at one step per control period (true)
    torque_limit = 1500.0             # N m, one or one per joint (default below)
    preset = "realistic"              # applied to every train and validate scenario (none)
    torque_constraint = true          # the limit as a constraint, not a failure (false)

    [space.A5]                        # optional, per method
    Hbar = [0.1, 2.0]                 # narrow to [low, high] (every joint of a per-joint gain)
    "Hbar[2]" = [0.1, 0.5]            # ... or one joint of it
    a = 4.0                           # fix a value ({fix = [..]} fixes a per-joint one)

Search space. Each method's space comes from its parameters' Rules (controllers/params.py)
and Table 1's value d (the first train scenario's resolved parameters). A gain Table 1 gives
as one number stays one number for every joint; one given per joint is tuned per joint.
- a rule 0 < x (a gain) or 0 < x < H (a width such as A3's zeta): log scale over
  [d/10, min(10 d, H)];
- a rule L < x or L <= x with L > 0 (such as lambda > 1, varsigma >= 1): log scale over
  [L + (d - L)/10, L + 10 (d - L)]; a parameter at its bound (CTC's ki = 0) stays fixed;
- a two-sided rule L < x < H with L > 0 (exponents): uniform over [L, H], open ends moved
  in by 0.1 % of the width;
- a parameter marked `tune=False` (A5's TDE timing j and P) or without a rule is not tuned.
Open ends of `[space]` ranges must keep the rule, and a range must contain Table 1's value:
Table 1's gains are always the first trial, so tuning never reports worse than them.
A sampled set breaking a rule between parameters (A2's theta1 > theta2) is recorded as a
failed trial with the reason in its `invalid` attribute, costs no simulation and does not
count towards the budget.

Objectives. All are minimised. Objective k of a trial = the mean over the train scenarios of
the sum over the joints of metric k (fara_drake.sim.metrics: rmse, iae, chattering,
convergence_time, max_abs_torque); a joint that never converges counts the whole horizon.

Failures. A run that diverges, fails, or commands a torque beyond the limit (by default the
arm's actuator effort limits, which Drake would silently clamp, or the scenario's smaller
torque_limit) is a penalised trial: complete, with every objective = inf (worse than any
run, yet a member of NSGA-II's population, which counts complete trials only) and the
reason in its `failure` attribute; it counts towards the budget and the tuning goes on.
Runs are checked at every prune horizon, so such a run stops early. With
`torque_constraint = true` a command beyond the limit is instead a constraint: the run goes
on, its objectives are the measured ones, the trial is infeasible (c_j = peak |u_j| / L_j - 1
> 0, stored per trial, fara_drake/optimize/tune/constraint.py) and only feasible gains are chosen;
the sampler must then honour constraints (nsga2 or tpe).

Preset. `preset` applies a preset's tables (fara_drake/config/presets.py, `--preset` of `run`) on
top of every train and validate scenario, so every trial and every faithful re-run has its
actuators and sensors; its fields win over the scenario's.

Pruning (one objective). Each trial reports its objective on [0, h] at every horizon of
`prune_at` (Optuna step = h in ms) and stops when Optuna's pruner says so. Workers never
touch the storage: each decides with the same pruner on a snapshot of the study's finished
trials taken when the trial started (as any asynchronous worker would see them); the main
process then records the reports in the study. Optuna's pruners are single-objective, so a
multi-objective tuning only stops runs early on failure.

Speed. With `fast_trials` (default) trials integrate with RK5 at a fixed step of one control
period instead of each scenario's own integrator. The numbers reported for Table 1's and
the chosen gains are never those: the best candidates are re-run faithfully and chosen on
the faithful numbers. The setting moves IAE by at most 0.17 % over the paper runs, but A4's
and A5's Case 1 RMSE and chattering by up to 15 % (docs/integration.md, "The trials'
setting"); for those objectives `fast_trials = false` ranks trials faithfully.

Choice. One objective: the lowest faithful objective among Table 1 and the three best
trials. Several: among Table 1 and the three best Pareto points no worse than Table 1 on
objectives 2..k, the one with the lowest first objective whose faithful re-run is still no
worse than Table 1's faithful one on objectives 2..k. Either way the choice is Table 1
itself when no candidate beats it. With `torque_constraint`, only candidates feasible in
their faithful re-run are chosen; an infeasible Table 1 is no reference (the lowest first
objective among the feasible candidates wins), and no feasible candidate means no choice.

Storage, resume, workers. One Optuna study per method, named "<name>-<method>", in any
SQLAlchemy URL (default: an SQLite file DIR/study.db). Running again continues every study
to `trials` counted trials; finished trials are never rerun, and trials left running by an
interrupted process are marked failed and queued again with the same parameters. Only this
process asks and tells (so SQLite sees one writer); local processes or Dask workers only
simulate. One process holds a study at a time (a second is refused, optimize.storage), and
a database that is not an Optuna storage is refused. A trial whose worker process dies (a
segfault) is a failed, penalised trial; each trial has a wall-clock limit (runtime.deadline).
"""

from __future__ import annotations

import dataclasses
import json
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ...config.scenario import Scenario
from ...controllers import PAPER_METHODS, get_method
from ...sim import metrics as metrics_lib
from ..spec_checks import (
    is_number,
    names,
    read_spec,
    scenario_digest,
    scenarios,
    unknown_fields,
    whole,
    with_preset,
)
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
from .space import Space, TuneError, build_space, with_gains
from .trial import Task, evaluate, fast

OBJECTIVES = ("rmse", "iae", "chattering", "convergence_time", "max_abs_torque")
SAMPLERS = {1: ("tpe", "cmaes"), 2: ("nsga2", "tpe")}
PRUNERS = ("median", "percentile", "none")
SPEC_KEYS = {
    "name",
    "methods",
    "trials",
    "objectives",
    "train",
    "validate",
    "duration",
    "seed",
    "sampler",
    "population",
    "pruner",
    "prune_at",
    "fast_trials",
    "torque_limit",
    "space",
    "preset",
    "torque_constraint",
}
CANDIDATES = 3  # best trials re-run faithfully beside Table 1
MAX_INVALID = 200  # invalid samples in a row before giving up on a space

__all__ = [
    "TuneError",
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


# --- the spec ---------------------------------------------------------------------------


@dataclass(frozen=True)
class TuneSpec:
    name: str
    methods: tuple[str, ...]
    trials: int
    objectives: tuple[str, ...]
    train: tuple[Scenario, ...]  # as run faithfully (the spec's duration applied)
    validate: tuple[Scenario, ...]
    sources: dict  # scenario name -> paper case name or absolute TOML path
    spaces: dict  # method -> Space
    duration: float | None = None
    seed: int = 0
    sampler: str = "tpe"
    population: int = 20
    pruner: str = "median"
    prune_at: tuple[float, ...] = ()
    fast_trials: bool = True
    torque_limit: tuple[float, ...] = ()
    preset: str | None = None
    torque_constraint: bool = False

    @property
    def multi(self) -> bool:
        return len(self.objectives) > 1

    def fingerprint(self) -> dict:
        """What a resumed study must share with the spec (the budget may change): every
        field that changes what a trial is, with the train scenarios by content (a file
        edited between two runs is another scenario) and the sampler's seed."""
        extra = {
            k: v
            for k, v in (("preset", self.preset), ("torque_constraint", self.torque_constraint))
            if v
        }
        return json.loads(
            json.dumps(
                {
                    **extra,
                    "objectives": self.objectives,
                    "train": [self.sources[s.name] for s in self.train],
                    "train_content": [scenario_digest(s) for s in self.train],
                    "seed": self.seed,
                    "duration": self.duration,
                    "fast_trials": self.fast_trials,
                    "prune_at": self.prune_at,
                    "pruner": self.pruner,
                    "sampler": self.sampler,
                    "population": self.population,
                    "torque_limit": self.torque_limit,
                    "spaces": {
                        m: [dataclasses.asdict(d) for d in s.dimensions] + [s.fixed]
                        for m, s in self.spaces.items()
                    },
                }
            )
        )


def load_spec(path) -> TuneSpec:
    return spec_from_dict(
        read_spec(path, "tuning spec", TuneError), Path(path).parent, source=str(path)
    )


def spec_from_dict(data: dict, folder: Path = Path("."), source: str = "tune") -> TuneSpec:
    unknown_fields(data, SPEC_KEYS, source, TuneError)
    where = lambda key: f"{source}: {key}"  # noqa: E731
    methods = _names(data.get("methods", list(PAPER_METHODS)), where("methods"))
    for m in methods:
        try:
            method = get_method(m)
        except ValueError as err:
            raise TuneError(f"{where('methods')}: {err}") from None
        if method.params is None:
            raise TuneError(
                f"{where('methods')}: {m!r} takes no parameters (its factory has no "
                f"`params` attribute), so it has nothing to tune"
            )
    objectives = _names(data.get("objectives", ["iae"]), where("objectives"))
    for o in objectives:
        if o not in OBJECTIVES:
            raise TuneError(f"{where('objectives')}: {o!r} is not one of {', '.join(OBJECTIVES)}")
    trials = _whole(data.get("trials", 50), where("trials"), 1)
    seed = _whole(data.get("seed", 0), where("seed"), 0)
    population = _whole(data.get("population", 20), where("population"), 2)
    duration = data.get("duration")
    if duration is not None and not (_number(duration) and duration > metrics_lib.RMSE_START):
        raise TuneError(
            f"{where('duration')} = {duration!r}: must be a number of seconds above "
            f"{metrics_lib.RMSE_START:g} (where the RMSE and chattering windows start)"
        )
    sources = {}
    train = _scenarios(
        data.get("train", ["exponential"]),
        folder,
        duration,
        where("train"),
        sources,
        required=True,
    )
    validate = _scenarios(data.get("validate", []), folder, duration, where("validate"), sources)
    preset = data.get("preset")
    if preset is not None:
        train, validate = (with_preset(s, preset, source, TuneError) for s in (train, validate))
    multi = len(objectives) > 1
    sampler = data.get("sampler", SAMPLERS[2 if multi else 1][0])
    if sampler not in SAMPLERS[2 if multi else 1]:
        raise TuneError(
            f"{where('sampler')} = {sampler!r}: with {len(objectives)} objective"
            f"{'s' if multi else ''} it must be one of {', '.join(SAMPLERS[2 if multi else 1])}"
        )
    pruner = data.get("pruner", "none" if multi else "median")
    if pruner not in PRUNERS or (multi and pruner != "none"):
        raise TuneError(
            f"{where('pruner')} = {pruner!r}: must be one of {', '.join(PRUNERS)}"
            + (" ; Optuna's pruners need a single objective, so 'none' here" if multi else "")
        )
    shortest = min(s.duration for s in train)
    prune_at = _horizons(
        data.get("prune_at"), shortest, train[0].control_period, where("prune_at")
    )
    fast = data.get("fast_trials", True)
    if not isinstance(fast, bool):
        raise TuneError(f"{where('fast_trials')} = {fast!r}: expected true or false")
    limit = data.get("torque_limit", [])
    limit = [limit] if _number(limit) else limit
    if not (
        isinstance(limit, list)
        and all(_number(x) and x > 0 for x in limit)
        and len(limit) in (0, 1, train[0].num_joints)
    ):
        raise TuneError(
            f"{where('torque_limit')} = {data.get('torque_limit')!r}: expected a "
            f"positive number (N m) or one per joint"
        )
    space = data.get("space", {})
    if not isinstance(space, dict) or not all(isinstance(v, dict) for v in space.values()):
        raise TuneError(f"{where('space')}: expected one table per method, e.g. [space.A5]")
    for m in space:
        if m not in methods:
            raise TuneError(
                f"{where('space')}.{m}: {m!r} is not one of the methods {', '.join(methods)}"
            )
    constrain = data.get("torque_constraint", False)
    if not isinstance(constrain, bool) or (constrain and sampler == "cmaes"):
        raise TuneError(
            f"{where('torque_constraint')} = {constrain!r}: expected true or false"
            + ("; the cmaes sampler ignores constraints, use tpe" if constrain is True else "")
        )
    spaces = {
        m: build_space(m, train[0], space.get(m, {}), f"{source}: space.{m}") for m in methods
    }
    for m, s in spaces.items():
        if not s.dimensions:
            raise TuneError(f"{source}: space.{m}: every parameter is fixed; nothing to tune")
    return TuneSpec(
        str(data.get("name", Path(source).stem)),
        tuple(methods),
        trials,
        tuple(objectives),
        train,
        validate,
        sources,
        spaces,
        duration,
        seed,
        sampler,
        population,
        pruner,
        prune_at,
        fast,
        tuple(float(x) for x in limit),
        preset,
        constrain,
    )


def _number(x) -> bool:
    return is_number(x)


def _whole(value, where, low):
    return whole(value, where, low, TuneError)


def _names(value, where):
    return names(value, where, TuneError)


def _scenarios(value, folder, duration, where, sources, required=False):
    return scenarios(value, folder, duration, where, sources, TuneError, required)


def _horizons(value, duration, period, where):
    low = metrics_lib.RMSE_START + 10 * period
    if value is None:
        return tuple(h for h in (0.4 * duration, 0.6 * duration, 0.8 * duration) if h >= low)
    if not (isinstance(value, list) and all(_number(h) and low <= h < duration for h in value)):
        raise TuneError(
            f"{where} = {value!r}: expected horizons (s) in [{low:g}, {duration:g}) "
            f"(after the RMSE window opens, before the shortest train run ends)"
        )
    return tuple(sorted(set(float(h) for h in value)))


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
            except ValueError as err:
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
    tasks = {}
    for m, r in results.items():
        for n in candidates(r, spec.multi):
            tasks[(m, n)] = Task(
                m,
                r.overrides[n],
                spec.train,
                spec.objectives,
                tuple(limits[s.name] for s in spec.train),
                spec.prune_at,
                label=f"{m} trial {n}",
                constrain=spec.torque_constraint,
            )
    done = _run_all(pool, tasks)
    validate = {}
    for m, r in results.items():
        faithful = {n: done[(m, n)].get("values") for (mm, n) in tasks if mm == m}
        held = {n: done[(m, n)].get("constraint") for n in faithful}
        r.candidates = sorted(faithful.items())
        base = r.table1_trial if is_feasible(held.get(r.table1_trial)) else None
        pick = choose(feasible_points(faithful, held), base, spec.multi)
        r.chosen_trial = pick
        for label, n in (("table1", r.table1_trial), ("tuned", pick)):
            if n is None or done.get((m, n), {}).get("status") != "complete":
                continue
            r.train[label] = done[(m, n)]["metrics"]
            r.train_objective[label] = done[(m, n)]["values"]
            r.train_constraint[label] = done[(m, n)].get("constraint")
            if spec.validate and not (label == "tuned" and n == r.table1_trial):
                validate[(m, label)] = Task(
                    m,
                    tasks[(m, n)].overrides,
                    spec.validate,
                    spec.objectives,
                    tuple(limits[s.name] for s in spec.validate),
                    label=f"{m} {label} on validate",
                    constrain=spec.torque_constraint,
                )
        overrides = tasks[(m, pick)].overrides if pick is not None else {}
        params = with_gains(spec.train[0], m, overrides).as_dict()
        r.chosen = _plain({k: params[k] for k in r.table1})
    for (m, label), out in _run_all(pool, validate).items():
        r = results[m]
        if out["status"] == "complete":
            r.validate[label] = out["metrics"]
            r.validate_objective[label] = out["values"]
            r.validate_constraint[label] = out.get("constraint")
        else:
            r.validate[label] = {"failed": out["error"]}
    for r in results.values():  # Table 1 kept: its held-out numbers are the tuned ones
        if r.chosen_trial is not None and not r.improved and "table1" in r.validate:
            r.validate["tuned"] = r.validate["table1"]
            if "table1" in r.validate_objective:
                r.validate_objective["tuned"] = r.validate_objective["table1"]
                r.validate_constraint["tuned"] = r.validate_constraint.get("table1")


def _as_overrides(stored: dict) -> dict:
    return {k: tuple(v) if isinstance(v, list) else v for k, v in stored.items()}


def _run_all(pool, tasks: dict) -> dict:
    return run_all(pool, evaluate, tasks)
