"""The spec of `fara-drake calibrate` (CalibrateFile, documented field by field in
docs/specs.md), checked when it is loaded, naming the field; and the calibration it
describes (CalibrateSpec: its cases loaded, its cells and unknowns resolved)."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

from ...config.scenario import PAPER_CASES
from ...config.spec import entry, load, names, one_of, positive, resolved, whole_at_least
from ...controllers import PAPER_METHODS, get_method
from ...errors import InputError
from ...paper.values import PAPER_IAE, PAPER_RMSE
from ..spec_checks import CASES_RULE, read_spec, scenarios
from .unknowns import (
    GAIN_PATHS,
    CalibrateError,
    Unknown,
    check_path,
    first_trial,
    fixed_settings,
    overrides,
    unknown_ranges,
)

__all__ = [
    "CalibrateError",
    "CalibrateFile",
    "CalibrateSpec",
    "Cell",
    "GAIN_PATHS",
    "Group",
    "PAPER_TARGETS",
    "Unknown",
    "check_path",
    "load_spec",
    "overrides",
    "spec_from_dict",
]

METRICS = ("iae", "rmse")
SAMPLERS = ("tpe", "cmaes")
PAPER_TARGETS = {"iae": PAPER_IAE, "rmse": PAPER_RMSE}
PAPER_DURATION = 15.0
TARGETS_RULE = "expected positive numbers, one per joint"
TARGET = {"doc": "per joint", "rule": TARGETS_RULE, "test": lambda v: bool(v) and min(v) > 0}
# [fit] and [validate]: one table, or an array of tables whose cells are united.
GROUPS = {"rule": "expected at least one table of cases", "test": bool, "single": True}


@dataclass(frozen=True)
class Group:
    """A `[fit]` or `[validate]` table: metric x method x joint cells on each case."""

    cases: tuple[str, ...] = entry(
        doc="paper cases or scenario files (relative to the spec)",
        rule=CASES_RULE,
        hint=f"paper cases {', '.join(PAPER_CASES)} or scenario TOMLs",
    )
    methods: tuple[str, ...] = entry(PAPER_METHODS, doc="the methods", **names())
    metrics: tuple[str, ...] = entry(("iae",), doc=f"{' and/or '.join(METRICS)}", **names())


@dataclass(frozen=True)
class Targets:
    """`[targets.CASE.METHOD]`: one's own targets for the paper's (every cell needs one)."""

    iae: tuple[float, ...] | None = entry(None, **TARGET)
    rmse: tuple[float, ...] | None = entry(None, **TARGET)


def _slices(x) -> bool:
    return x == 0 or x >= 2


@dataclass(frozen=True, kw_only=True)
class CalibrateFile:
    """A calibration spec: the values of the model the paper did not publish (link masses
    and inertias, rotor inertias, actuator limits, any scenario field), identified from the
    paper's own Tables 2-5 on Optuna. Controller gains are never changed. `[fit]` and
    `[validate]` may each be an array of tables whose cells are united (`[[fit]]`: e.g.
    every method on Case 1 and A5 alone on Case 2, scenarios/calibrate/blind.toml).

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

    name: str | None = entry(
        None,
        doc="the study is calibrate-NAME (default: the file's stem)",
        rule="expected a non-empty string",
        test=lambda s: bool(s.strip()),
    )
    note: str = entry("", doc="said in calibrated.toml, SUMMARY.md and reproduce's report")
    trials: int = entry(100, doc="counted trials", **whole_at_least(1))
    seed: int = entry(0, doc="of the sampler", **whole_at_least(0))
    sampler: str = entry("tpe", doc='"tpe" (multivariate) or "cmaes"', **one_of(SAMPLERS))
    fast_trials: bool = entry(True, doc="trials on RK5 at one step per control period")
    near_best: float = entry(0.01, doc="the spread's tolerance (Spread)", **positive())
    slice_points: int = entry(
        6,
        doc="per unknown, through the best trial (Slices)",
        rule="0 (no slices) or at least 2 (the ends of each range)",
        test=_slices,
    )
    slice_refine: int = entry(3, doc="bisections of each slice's edges", **whole_at_least(0))
    slice_passes: int = entry(
        2, doc="passes of slices, each through the best so far", **whole_at_least(1)
    )
    rmse_weight: float = entry(
        0.1, doc="an RMSE cell's weight beside an IAE cell's 1 (Objective)", **positive()
    )
    duration: float | None = entry(
        None,
        doc=f"only with `[targets]` of its own: the tables are {PAPER_DURATION:g} s runs",
        rule="expected a number of seconds",
    )
    fit: tuple[Group, ...] = entry(
        doc="the cells fitted", hint='e.g. [fit] cases = ["sinusoidal"]', **GROUPS
    )
    validate: tuple[Group, ...] = entry(
        (),
        doc="held out: those of its cells that are not fitted, run with the identified values",
        **GROUPS,
    )
    unknowns: dict[str, Any] = entry(
        {},
        doc='`"path" = {log = [low, high]}`, `{linear = [low, high]}` or `[low, high]` '
        "(linear): `apply_overrides` paths, each with its range (Unknowns)",
        rule='expected a table of "path" = {log = [low, high]} or {linear = [low, high]}',
    )
    fixed: dict[str, Any] = entry(
        {},
        doc='`"path" = value`: in every trial and in the result',
        rule='expected a table of "path" = value',
    )
    start: dict[str, Any] = entry(
        {},
        doc='`"path" = value`: the first trial\'s values of some unknowns',
        rule='expected a table of "path" = value',
    )
    targets: dict[str, dict[str, Targets]] | None = entry(
        None,
        doc="`[targets.CASE.METHOD]` (below); default: the paper's tables",
        rule="expected tables [targets.CASE.METHOD] with iae / rmse lists",
    )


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
        """What a resumed study must share with the spec (the budget may change): the cases
        and a plugin's file also by content, the sampler's seed (tune.TuneSpec.fingerprint)."""
        from ..spec_checks import code_fingerprint, scenario_digest

        return {
            **code_fingerprint(self.methods(self.fit)),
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
    """The calibration of `data` (a CalibrateFile's table): its fields checked
    (config.spec), then its cases, cells, fixed settings, unknowns and first trial."""
    table = load(CalibrateFile, data, source, CalibrateError)
    where = lambda key: f"{source}: {key}"  # noqa: E731
    groups = {
        key: [
            _group(g, where(key if len(parts) == 1 else f"{key}[{i}]"))
            for i, g in enumerate(parts)
        ]
        for key, parts in (("fit", table.fit), ("validate", table.validate))
    }
    cases, sources = _cases(groups, folder, table.duration, source)
    if table.targets is None and table.duration is not None and table.duration != PAPER_DURATION:
        raise CalibrateError(
            f"{where('duration')} = {table.duration!r}: the paper's tables are "
            f"{PAPER_DURATION:g} s runs; a horizon of its own needs targets of "
            f"its own ([targets])"
        )
    cells = _all_cells(groups, _targets(table.targets), table.rmse_weight, cases, source)
    fixed = fixed_settings(table.fixed, where("fixed"), list(cases.values()))
    unknowns = unknown_ranges(table.unknowns, where("unknowns"), list(cases.values()), fixed)
    return resolved(
        CalibrateSpec,
        table,
        source,
        unknowns=unknowns,
        fixed=fixed,
        start=first_trial(table.start, where("start"), unknowns),
        fit=cells["fit"],
        validate=cells["validate"],
        scenarios=cases,
        sources=sources,
        targets="paper" if table.targets is None else "spec",
        note=" ".join(table.note.split()),
    )


def _all_cells(groups: dict, targets: dict, rmse_weight, cases: dict, source: str) -> dict:
    """ "fit" and "validate" -> their cells, each group's united; a fitted cell is never
    held out, and a [validate] that names only fitted cells is refused."""
    cells = {
        key: _union(_cells(g, targets, rmse_weight, cases, f"{source}: {key}") for g in parts)
        for key, parts in groups.items()
    }
    fitted = {c.key for c in cells["fit"]}
    cells["validate"] = tuple(c for c in cells["validate"] if c.key not in fitted)
    if any(g["cases"] for g in groups["validate"]) and not cells["validate"]:
        raise CalibrateError(
            f"{source}: validate: every cell it names is fitted; a held-out "
            f"cell must not be fitted"
        )
    return cells


def _group(group: Group, where: str) -> dict:
    """A [fit] or [validate] table with its methods and metrics checked by name."""
    for m in group.methods:
        try:
            get_method(m)
        except InputError as err:
            raise CalibrateError(f"{where}.methods: {err}") from None
    for m in group.metrics:
        if m not in METRICS:
            raise CalibrateError(f"{where}.metrics: {m!r} is not one of {', '.join(METRICS)}")
    return {
        "where": where,
        "cases": group.cases,
        "methods": group.methods,
        "metrics": group.metrics,
    }


def _cases(groups: dict, folder: Path, duration, source: str) -> tuple[dict, dict]:
    """Every case the groups name (case name -> Scenario, duration applied), and where each
    came from; the names are added to each group ("names")."""
    sources, cases = {}, {}
    for key, parts in groups.items():
        for group in parts:
            found = scenarios(
                group["cases"],
                folder,
                duration,
                f"{group['where']}.cases",
                sources,
                CalibrateError,
                required=key == "fit",
            )
            for s in found:
                cases[s.name] = s
                group.setdefault("names", []).append(s.name)
    return cases, sources


def _targets(value) -> dict:
    """metric -> case -> method -> per-joint values: the paper's, or the spec's tables
    [targets.CASE.METHOD] iae = [...], rmse = [...]."""
    if value is None:
        return PAPER_TARGETS
    out = {m: {} for m in METRICS}
    for case, methods in value.items():
        for method, row in methods.items():
            for metric in METRICS:
                if getattr(row, metric) is not None:
                    out[metric].setdefault(case, {})[method] = getattr(row, metric)
    return out


def _union(parts) -> tuple[Cell, ...]:
    out = {}
    for cells in parts:
        out.update((c.key, c) for c in cells if c.key not in out)
    return tuple(out.values())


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
