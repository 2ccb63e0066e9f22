"""Calibration: the values of the model the paper did not publish (link masses and
inertias, rotor inertias, actuator limits, any scenario field), identified from the
paper's own Tables 2-5 on Optuna. Controller gains are never changed.

A spec (TOML):

    name = "paper"
    note = "..."                    # optional: said in calibrated.toml and the reports
    trials = 200                    # counted trials (100)
    seed = 0                        # of the sampler (0)
    sampler = "tpe"                 # "tpe" (multivariate, default) or "cmaes"
    fast_trials = true              # trials on RK5 at one step per control period (true)
    near_best = 0.01                # the spread's tolerance (0.01, below)
    slice_points = 6                # per unknown, through the best trial (6, below)
    slice_refine = 3                # bisections of each slice's edges (3, below)
    slice_passes = 2                # passes of slices, each through the best so far (2)
    rmse_weight = 0.1               # an RMSE cell's weight beside an IAE cell's 1 (0.1)
    # duration = 15.0               # only with [targets] of its own: the tables are 15 s runs

    [fit]                           # the cells fitted
    cases = ["sinusoidal"]          # paper cases or scenario TOMLs (relative to the spec)
    methods = ["A1", "A2", "A3", "A4", "A5"]   # (default A1-A5)
    metrics = ["iae"]               # "iae" and/or "rmse" (default iae)

    [validate]                      # held out: those of its cells that are not fitted,
    cases = ["exponential"]         # run with the identified values only
    metrics = ["iae"]

    # Either table may be an array of tables, their cells united: e.g. every method on
    # Case 1 and A5 alone on Case 2 (scenarios/calibrate/blind.toml):
    #   [[fit]]  cases = ["exponential"]
    #   [[fit]]  cases = ["sinusoidal"]   methods = ["A5"]

    [unknowns]                      # apply_overrides paths, each with its range
    "perturbations.torque_limit[2]" = {log = [30.0, 1500.0]}   # N m, joint 3's actuator
    "arm.mass_scale[2]" = {log = [0.5, 2.0]}                    # link 3's density
    "arm.inertia_scale[1]" = {log = [0.5, 2.0]}                 # link 2's spread about its COM
    "arm.reflected_inertia[0]" = {log = [0.1, 2.0]}             # joint 1's rotor, kg m^2
    "friction.viscous" = [1.0, 3.0]                              # [low, high]: linear

    [fixed]                         # in every trial and in the result
    "params.A5.tde_torque" = "applied"

    [start]                         # optional: the first trial's values of some unknowns
    "perturbations.torque_limit[2]" = 60.0   # (e.g. an earlier calibration's)

    [targets.sinusoidal.A5]         # optional: targets of one's own instead of the paper's
    iae = [0.0155, 0.0196, 0.110]   # (then every fitted and held-out cell needs one)

Unknowns. Any path of `apply_overrides` (models/README.md, "Changing the model", for the
arm's). Masses, inertias and rotors are physically valid by construction: a link's mass and
central inertia are scaled by positive factors, a rotor inertia is >= 0, and both ends of
every range are checked on every case when the spec is loaded. Element paths of the
actuator limits fill the other joints with the case's limits, or with the arm's effort
limits (Drake's own clamp) where it has none. A controller's gain is refused by name, as
is `perturbations.tde_delay` (A5's j): the gains are the paper's. Settings that are no
gain (`params.A5.tde_torque`, `params.A4.observer_scaling`) may be fixed, not fitted: one
calibration per setting compares them.

Objective (minimised): the weighted mean over the fitted cells of ln(measured / target)^2,
weight 1 for an IAE cell and `rmse_weight` for an RMSE cell. A log ratio treats 0.8x and
1.25x alike and cells of every size on one footing; its square root is the typical
relative miss. RMSE cells weigh 0.1 by default: A4's and A5's sub-microradian RMSE are set
by the 1 ms sampling (docs/integration.md) and move by tens of percent under any change,
so at weight 1 they would drown the IAE cells.

Slices. After the trials, the objective is evaluated along each unknown through the best
trial (the other unknowns at its values), at `slice_points` values evenly spread over the
range on its scale, ends included (6; 0 for none); then, `slice_refine` times (3), at the
middle of each bracket where the slice leaves the near-best bound (one per side), so its
edges are resolved to 1/8 of the grid's spacing. If a slice point beats the best trial,
the slices are run again through it (a coordinate search), up to `slice_passes` (2)
passes. They show how the cells depend on each
unknown alone (the figure), and find what the sampled trials miss: a direction in which
the objective is flat (a limit above every torque of the runs, say) or a better point
(which then becomes the identified value).

Spread. The points (trials and slice points) whose objective is within the best's, on the
scale of a typical miss: sqrt(objective) <= sqrt(best) + near_best, i.e. cells on average
at most `near_best` (1 %) further from their targets than at the best. An unknown's spread
is the range of its value over those points: the values the tables cannot tell apart from
the best at that tolerance, as far as the search visited them (a lower bound of the true
spread). An unknown whose
spread reaches the end of its range is only bounded from one side; one whose spread covers
most of its range is not identified by these cells; with fewer than 3 near-best points the
spread is unresolved (run more trials).

Outputs (fara_drake/optimize/calibrate/report.py): the best trial is re-run faithfully on every
fitted and held-out case, beside the base model (the cases as they are: plain
`fara-drake reproduce`); DIR/calibrated.toml, DIR/SUMMARY.md, DIR/summary.json and
DIR/figures/. Storage, resume and workers are those of `fara-drake tune`
(fara_drake/optimize/trials.py): one study "calibrate-<name>", default sqlite DIR/study.db.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field

from ...config.scenario import apply_overrides, parse_path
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
            except ValueError as err:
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
