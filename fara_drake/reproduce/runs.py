"""The paper's closed-loop runs, executed in parallel processes, each written to
DIR/runs/<case>-<label>/ as `fara-drake run` writes it."""

from __future__ import annotations

import time
from concurrent.futures import as_completed
from dataclasses import dataclass, field
from pathlib import Path

from ..config.scenario import PAPER_CASES
from ..controllers import PAPER_METHODS
from ..output.results import write_run
from ..runtime.pool import process_pool
from ..runtime.workers import pool_of
from ..sim import metrics as metrics_lib
from ..sim.simulation import Trajectory, resolve_params, simulate

QUICK_DURATION = 3.0


@dataclass(frozen=True)
class RunSpec:
    case: str
    method: str
    label: str  # folder and table name: the method, or a variant such as A4-as-printed
    overrides: dict = field(default_factory=dict)
    duration: float | None = None
    model: object = (
        None  # a CalibratedModel (fara_drake.optimize.calibrate.model) applied to the case
    )

    @property
    def name(self) -> str:
        return f"{self.case}-{self.label}"


@dataclass
class RunResult:
    spec: RunSpec
    trajectory: Trajectory
    metrics: metrics_lib.Metrics
    record: dict
    wall: float


def paper_specs(quick: bool = False, model=None) -> list[RunSpec]:
    """Both cases x A1-A5, plus A4 with its observer as printed (paper-notes reading 7),
    on the representative model or on `model`."""
    duration = QUICK_DURATION if quick else None
    specs = [
        RunSpec(case, m, m, duration=duration, model=model)
        for case in PAPER_CASES
        for m in PAPER_METHODS
    ]
    specs += [
        RunSpec(case, "A4", "A4-as-printed", {"observer_scaling": "as_printed"}, duration, model)
        for case in PAPER_CASES
    ]
    return specs


def execute(spec: RunSpec, out_dir: Path) -> RunResult:
    """One run: simulate, measure, write DIR/runs/<name>/{metrics.json,timeseries.csv}."""
    scenario = PAPER_CASES[spec.case]
    if spec.model is not None:
        scenario = spec.model.apply(scenario)
    if spec.duration is not None:
        scenario = scenario.replace(duration=spec.duration)
    params = resolve_params(scenario, spec.method, spec.overrides)
    start = time.perf_counter()
    trajectory = simulate(scenario, spec.method, params)
    wall = time.perf_counter() - start
    m = metrics_lib.compute(trajectory)
    record = write_run(
        Path(out_dir) / "runs" / spec.name,
        trajectory,
        m,
        {"label": spec.label, "wall_time": wall, "params": params.as_dict()},
    )
    return RunResult(spec, trajectory, m, record, wall)


def run_all(specs, out_dir: Path, jobs: int, progress=None) -> dict[str, RunResult]:
    """Runs every spec on `jobs` processes; `progress(done, total, result)` after each."""
    results = {}
    if jobs <= 1:
        for spec in specs:
            results[spec.name] = execute(spec, out_dir)
            if progress:
                progress(len(results), len(specs), results[spec.name])
        return results
    with pool_of(process_pool, jobs) as pool:
        futures = [pool.submit(execute, spec, out_dir) for spec in specs]
        for future in as_completed(futures):
            result = future.result()
            results[result.spec.name] = result
            if progress:
                progress(len(results), len(specs), result)
    return {spec.name: results[spec.name] for spec in specs}
