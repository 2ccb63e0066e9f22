"""The spec of `fara-drake tune` (TuneFile, documented field by field in docs/specs.md),
checked when it is loaded, and the tuning it describes (TuneSpec: its scenarios loaded,
its search spaces built)."""

from __future__ import annotations

import dataclasses
import json
from dataclasses import dataclass
from pathlib import Path

from ...config.presets import PRESETS, with_preset
from ...config.scenario import Scenario
from ...config.spec import (
    Refused,
    entry,
    is_number,
    load,
    names,
    one_of,
    resolved,
    whole_at_least,
)
from ...controllers import PAPER_METHODS, get_method
from ...errors import InputError
from ...sim import metrics as metrics_lib
from ..spec_checks import CASES_RULE, code_fingerprint, read_spec, scenario_digest, scenarios
from .space import TuneError, build_space

OBJECTIVES = ("rmse", "iae", "chattering", "convergence_time", "max_abs_torque")
SAMPLERS = {1: ("tpe", "cmaes"), 2: ("nsga2", "tpe")}
PRUNERS = ("median", "percentile", "none")
LIMIT_RULE = "expected a positive number (N m) or one per joint"


def _limit(value) -> tuple[float, ...]:
    """torque_limit: one number, or a list of them; every one positive."""
    value = [value] if is_number(value) else value
    if not (isinstance(value, list) and all(is_number(x) and x > 0 for x in value)):
        raise Refused(LIMIT_RULE)
    return tuple(float(x) for x in value)


@dataclass(frozen=True)
class TuneFile:
    """A tuning spec: the methods, the budget, the objectives and the scenarios; every
    method gets the same budget of closed-loop trials.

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
    `torque_constraint = true` a command beyond the limit is instead a constraint: the run
    goes on, its objectives are the measured ones, the trial is infeasible (c_j = peak |u_j|
    / L_j - 1 > 0, stored per trial, fara_drake/optimize/tune/constraint.py) and only feasible
    gains are chosen; the sampler must then honour constraints (nsga2 or tpe).

    Preset. `preset` applies a preset's tables (fara_drake/config/presets.py, `--preset` of
    `run`) on top of every train and validate scenario, so every trial and every faithful
    re-run has its actuators and sensors; its fields win over the scenario's.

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

    name: str | None = entry(
        None,
        doc="the studies are named NAME-METHOD (default: the file's stem)",
        rule="expected a non-empty string",
        test=lambda s: bool(s.strip()),
    )
    methods: tuple[str, ...] = entry(
        PAPER_METHODS, doc="any registered method with parameters", **names()
    )
    trials: int = entry(50, doc="counted trials per method", **whole_at_least(1))
    objectives: tuple[str, ...] = entry(
        ("iae",),
        doc=f"one: single objective; several: a Pareto front ({', '.join(OBJECTIVES)})",
        **names(),
    )
    train: tuple[str, ...] = entry(
        ("exponential",),
        doc="paper cases or scenario files, relative to the spec",
        rule=CASES_RULE,
    )
    validate: tuple[str, ...] = entry(
        (), doc="held out: only Table 1's and the chosen gains run here", rule=CASES_RULE
    )
    duration: float | None = entry(
        None,
        doc="horizon of every run (default: each scenario's)",
        rule=f"must be a number of seconds above {metrics_lib.RMSE_START:g} (where the RMSE "
        f"and chattering windows start)",
        test=lambda x: x > metrics_lib.RMSE_START,
    )
    seed: int = entry(0, doc="of the sampler", **whole_at_least(0))
    sampler: str | None = entry(
        None, doc='one objective: "tpe" (default) or "cmaes"; several: "nsga2" (default) or "tpe"'
    )
    population: int = entry(20, doc="NSGA-II's population size", **whole_at_least(2))
    pruner: str | None = entry(
        None,
        doc='one objective: "median" (default), "percentile" (25th) or "none"; several: '
        '"none" only',
    )
    prune_at: tuple[float, ...] | None = entry(
        None,
        doc="horizons (s) of the intermediate reports (default: 40, 60, 80 % of the "
        "shortest train run, from 1.51 s)",
    )
    fast_trials: bool = entry(True, doc="trials on RK5 at one step per control period")
    torque_limit: tuple[float, ...] = entry(
        (),
        doc="N m, one or one per joint (default: the arm's effort limits)",
        parse=_limit,
        rule=LIMIT_RULE,
    )
    space: dict[str, dict] = entry(
        {},
        doc='`[space.METHOD]`: `NAME = [low, high]` narrows a gain (`"NAME[i]"` one joint '
        "of it), `NAME = value` fixes it (`{fix = [...]}` a per-joint one)",
        rule="expected one table per method, e.g. [space.A5]",
    )
    preset: str | None = entry(
        None, doc="a preset applied to every train and validate scenario", **one_of(PRESETS)
    )
    torque_constraint: bool = entry(
        False, doc="the torque limit as a constraint, not a failure (nsga2 or tpe)"
    )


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
        edited between two runs is another scenario), a user's controller by its file's
        content (spec_checks.code_fingerprint) and the sampler's seed."""
        extra = {
            k: v
            for k, v in (("preset", self.preset), ("torque_constraint", self.torque_constraint))
            if v
        }
        extra.update(code_fingerprint(self.methods))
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
    """The tuning of `data` (a TuneFile's table): its fields checked (config.spec), then its
    methods, objectives, scenarios, sampler, pruner, horizons and spaces."""
    table = load(TuneFile, data, source, TuneError)
    _check_methods(table.methods, source)
    _check_objectives(table.objectives, source)
    sources = {}
    train = scenarios(
        table.train, folder, table.duration, f"{source}: train", sources, TuneError, True
    )
    validate = scenarios(
        table.validate, folder, table.duration, f"{source}: validate", sources, TuneError
    )
    _check_held_out(train, validate, f"{source}: validate = {list(table.validate)!r}")
    if table.preset is not None:
        train, validate = (
            with_preset(s, table.preset, source, TuneError) for s in (train, validate)
        )
    sampler, pruner = _sampler_and_pruner(table, source)
    prune_at = _horizons(
        table.prune_at,
        min(s.duration for s in train),
        train[0].control_period,
        f"{source}: prune_at",
    )
    if len(table.torque_limit) not in (0, 1, train[0].num_joints):
        raise TuneError(f"{source}: torque_limit = {list(table.torque_limit)!r}: {LIMIT_RULE}")
    return resolved(
        TuneSpec,
        table,
        source,
        train=train,
        validate=validate,
        sources=sources,
        spaces=_spaces(table, train[0], source),
        sampler=sampler,
        pruner=pruner,
        prune_at=prune_at,
    )


def _check_objectives(objectives, source: str) -> None:
    for o in objectives:
        if o not in OBJECTIVES:
            raise TuneError(f"{source}: objectives: {o!r} is not one of {', '.join(OBJECTIVES)}")


def _check_held_out(train, validate, where: str) -> None:
    """No validate scenario is a train one: the summary ranks the methods on validate as
    held out."""
    trained = [s.name for s in validate if s.name in {t.name for t in train}]
    if trained:
        raise TuneError(
            f"{where}: {trained[0]!r} is also a train scenario; a held-out scenario must not "
            "be trained on"
        )


def _check_methods(methods, source: str) -> None:
    for m in methods:
        try:
            method = get_method(m)
        except InputError as err:
            raise TuneError(f"{source}: methods: {err}") from None
        if method.params is None:
            raise TuneError(
                f"{source}: methods: {m!r} takes no parameters (its factory has no "
                f"`params` attribute), so it has nothing to tune"
            )


def _sampler_and_pruner(table: TuneFile, source: str) -> tuple[str, str]:
    """The sampler and pruner the number of objectives allows (their defaults: the first
    of each), and the sampler the torque constraint needs."""
    multi = len(table.objectives) > 1
    allowed = SAMPLERS[2 if multi else 1]
    sampler = table.sampler if table.sampler is not None else allowed[0]
    if sampler not in allowed:
        raise TuneError(
            f"{source}: sampler = {sampler!r}: with {len(table.objectives)} objective"
            f"{'s' if multi else ''} it must be one of {', '.join(allowed)}"
        )
    pruner = table.pruner if table.pruner is not None else ("none" if multi else "median")
    if pruner not in PRUNERS or (multi and pruner != "none"):
        raise TuneError(
            f"{source}: pruner = {pruner!r}: must be one of {', '.join(PRUNERS)}"
            + (" ; Optuna's pruners need a single objective, so 'none' here" if multi else "")
        )
    if table.torque_constraint and sampler == "cmaes":
        raise TuneError(
            f"{source}: torque_constraint = true with sampler = 'cmaes': the cmaes sampler "
            "ignores constraints; use sampler = 'tpe', or leave torque_constraint out"
        )
    return sampler, pruner


def _spaces(table: TuneFile, scenario: Scenario, source: str) -> dict:
    """Each method's search space (space.build_space), on the first train scenario."""
    for m in table.space:
        if m not in table.methods:
            raise TuneError(
                f"{source}: space.{m}: {m!r} is not one of the methods {', '.join(table.methods)}"
            )
    spaces = {
        m: build_space(m, scenario, table.space.get(m, {}), f"{source}: space.{m}")
        for m in table.methods
    }
    for m, s in spaces.items():
        if not s.dimensions:
            raise TuneError(f"{source}: space.{m}: every parameter is fixed; nothing to tune")
    return spaces


def _horizons(value, duration, period, where):
    low = metrics_lib.RMSE_START + 10 * period
    if value is None:
        return tuple(h for h in (0.4 * duration, 0.6 * duration, 0.8 * duration) if h >= low)
    if not all(low <= h < duration for h in value):
        raise TuneError(
            f"{where} = {list(value)!r}: expected horizons (s) in [{low:g}, {duration:g}) "
            f"(after the RMSE window opens, before the shortest train run ends)"
        )
    return tuple(sorted(set(float(h) for h in value)))
