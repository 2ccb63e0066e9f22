"""One trial of `fara-drake tune`, as a worker runs it: the gains on the train scenarios,
paused at the prune horizons, with the torque check and Optuna's pruner on a snapshot.
Workers never touch the study's storage."""

from __future__ import annotations

import logging
import math
from dataclasses import dataclass

import numpy as np

from ...config.scenario import Scenario, apply_overrides
from ...errors import TrialFailed
from ...sim import metrics as metrics_lib
from ..trials import evaluated
from .constraint import torque_constraint
from .space import with_gains


@dataclass(frozen=True)
class Task:
    """What a worker needs to run one set of gains on the train (or validate) scenarios."""

    method: str
    overrides: dict
    scenarios: tuple[Scenario, ...]
    objectives: tuple[str, ...]
    torque_limits: tuple[tuple[float, ...], ...]
    horizons: tuple[float, ...] = ()
    pruner: str = "none"
    history: tuple = ()  # finished trials for the pruner: ((state, value, {step: v}), ...)
    label: str = ""
    constrain: bool = False  # the torque limit as a constraint (tune.constraint), not a failure
    timeout: float | None = None  # s of wall-clock time (None: deadline.default_timeout)


def objective_values(runs, objectives) -> list[float]:
    """Mean over scenarios of the sum over joints, per objective; `runs` are (Metrics, t_end)."""
    out = []
    for key in objectives:
        totals = []
        for m, t_end in runs:
            x = np.asarray(getattr(m, key), dtype=float)
            totals.append(float(np.sum(np.where(np.isfinite(x), x, t_end))))
        out.append(float(np.mean(totals)))
    return out


def evaluate(task: Task) -> dict:
    """Runs one set of gains; always returns a result ("complete", "pruned" or "failed")."""
    result = {"label": task.label, "method": task.method, "intermediate": {}}
    return evaluated(
        lambda: _evaluate(task, result["intermediate"]),
        result,
        time_limit(task.scenarios, task.timeout),
        task.label or "a trial",
    )


def time_limit(scenarios, timeout=None) -> float:
    """`timeout`, or deadline.default_timeout of running every one of `scenarios`."""
    from ...runtime.deadline import default_timeout
    from ...sim.preflight import run_cost

    return timeout or default_timeout(sum(run_cost(s).seconds for s in scenarios))


def _evaluate(task: Task, intermediate: dict) -> dict:
    from ...sim.simulation import simulate_stages

    runs = [
        simulate_stages(s, task.method, with_gains(s, task.method, task.overrides), task.horizons)
        for s in task.scenarios
    ]
    pruning = _pruning_trial(task)
    try:
        for stage in range(len(task.horizons) + 1):
            parts = [next(run) for run in runs]
            for limit, part in zip(task.torque_limits, parts):
                if not task.constrain:
                    _check_torque(part, limit)
            if stage == len(task.horizons):
                break
            step = int(round(task.horizons[stage] * 1000))
            value = objective_values(_measure(parts), task.objectives)[0]
            intermediate[step] = value
            if pruning is not None:
                pruning.report(value, step)
                if pruning.should_prune():
                    return {
                        "status": "pruned",
                        "error": f"pruned at t = {task.horizons[stage]:g} s",
                    }
    finally:
        for run in runs:
            run.close()
    return _completed(task, parts)


def _completed(task: Task, parts) -> dict:
    """The objectives and metrics of the whole runs `parts` (failed where not finite)."""
    measured = _measure(parts)
    values = objective_values(measured, task.objectives)
    if not all(math.isfinite(v) for v in values):
        return {"status": "failed", "error": f"objective values {values} are not finite"}
    out = {
        "status": "complete",
        "values": values,
        "error": "",
        "metrics": {s.name: m.as_dict() for s, (m, _) in zip(task.scenarios, measured)},
    }
    if task.constrain:
        out["constraint"] = torque_constraint(parts, task.torque_limits)
    return out


def _measure(parts):
    return [(metrics_lib.compute(p), float(p.t[-1])) for p in parts]


def _check_torque(part, limit) -> None:
    peak = np.max(np.abs(part.tau), axis=0)
    over = np.flatnonzero(peak > np.broadcast_to(limit, peak.shape))
    if over.size:
        j = int(over[0])
        at = float(part.t[int(np.argmax(np.abs(part.tau[:, j])))])
        raise TrialFailed(
            f"torque beyond the limit {np.broadcast_to(limit, peak.shape)[j]:g} "
            f"N m: {peak[j]:.4g} N m on joint {j + 1} at t = {at:.3f} s "
            f"({part.scenario.name})"
        )


def _pruning_trial(task: Task):
    """A trial in an in-memory copy of the study's finished trials, for Optuna's pruner."""
    if task.pruner == "none" or not task.horizons:
        return None
    import optuna
    from optuna.study import StudyDirection
    from optuna.trial import TrialState, create_trial

    storage = optuna.storages.InMemoryStorage()
    # Optuna logs every in-memory study it creates; this one is an internal copy.
    logger = logging.getLogger("optuna.storages._in_memory")
    quiet = _Drop("A new study created in memory")
    logger.addFilter(quiet)
    try:
        storage.create_new_study([StudyDirection.MINIMIZE], "snapshot")
    finally:
        logger.removeFilter(quiet)
    study = optuna.Study(
        "snapshot",
        storage,
        sampler=optuna.samplers.RandomSampler(0),
        pruner=make_pruner(task.pruner),
    )
    study.add_trials(
        [
            create_trial(
                state=TrialState[state],
                value=value,
                intermediate_values={int(k): v for k, v in steps.items()},
            )
            for state, value, steps in task.history
        ]
    )
    return study.ask()


class _Drop(logging.Filter):
    def __init__(self, prefix: str):
        super().__init__()
        self.prefix = prefix

    def filter(self, record) -> bool:
        return not str(record.msg).startswith(self.prefix)


def make_pruner(name: str):
    import optuna

    if name == "median":
        return optuna.pruners.MedianPruner(n_startup_trials=5, n_warmup_steps=0)
    if name == "percentile":
        return optuna.pruners.PercentilePruner(25.0, n_startup_trials=5, n_warmup_steps=0)
    return optuna.pruners.NopPruner()


def fast(scenario: Scenario) -> Scenario:
    """The cheaper integration of trials: RK5, one fixed step per control period."""
    return apply_overrides(
        scenario,
        {
            "simulator.integration_scheme": "runge_kutta5",
            "simulator.max_step_size": scenario.control_period,
            "simulator.use_error_control": False,
        },
    )
