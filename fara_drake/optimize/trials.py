"""Optuna studies driven from this process, shared by `fara-drake tune` and
`fara-drake calibrate`.

Only this process asks and tells (so SQLite sees one writer); the workers (local processes
or Dask, `pool.Executor`) only simulate. A study lives in any SQLAlchemy URL (default an
SQLite file DIR/study.db). Running again continues it to the budget: finished trials are
never rerun, and trials left running by an interrupted process are marked failed and queued
again with the same parameters. A study made from a different spec is refused (only the
budget may change on resume). A run that fails is a penalised trial: complete, every value
inf, the reason in its `failure` attribute (worse than any run, and still a member of
NSGA-II's population, which counts complete trials only)."""

from __future__ import annotations

import contextlib
import math
import time
import traceback
from pathlib import Path

from ..errors import InputError
from ..runtime.progress import hide_password


def default_storage(out_dir) -> str:
    return f"sqlite:///{(Path(out_dir) / 'study.db').resolve()}"


@contextlib.contextmanager
def study_session(
    out_dir, storage, command: str, studies, error, jobs=1, scheduler=None, timeout=None
):
    """The worker pool and the storage URL of a tune or a calibrate run, opened in an order
    that writes nothing when refused: the storage checked (a foreign database, a missing
    folder), the scheduler reached, then the output folder claimed for `command` and the
    `studies` held for this process (optimize.storage). `storage` None: the default SQLite
    file in `out_dir`."""
    from ..output.ownership import claim
    from ..runtime.pool import Executor
    from .storage import check_storage, claimed

    made_here = storage is None
    storage = default_storage(out_dir) if made_here else storage
    check_storage(storage, error, made_here)
    with Executor(jobs, scheduler, timeout) as pool:
        claim(out_dir, command)
        with claimed(storage, studies, error):
            yield pool, storage


def make_sampler(name: str, seed: int, population: int = 20, multivariate: bool = False):
    """Optuna's sampler `name`: tpe (`multivariate`: one joint model of all parameters),
    cmaes (ImportError without the cmaes package) or nsga2."""
    import optuna

    if name == "nsga2":
        return optuna.samplers.NSGAIISampler(population_size=population, seed=seed)
    if name == "cmaes":
        return optuna.samplers.CmaEsSampler(seed=seed, warn_independent_sampling=False)
    return optuna.samplers.TPESampler(seed=seed, multivariate=multivariate)


def open_study(
    storage: str,
    name: str,
    sampler,
    objectives: int,
    fingerprint: dict,
    first: dict | None = None,
    first_attrs: dict | None = None,
    error=InputError,
):
    """The study `name` in `storage`, created or resumed (module docstring). A new study
    gets `first` (parameter values, with user attributes `first_attrs`) as its first
    trial. Raises `error` for a storage that cannot be opened or a study that does not
    match `objectives` and `fingerprint`."""
    from .storage import check_storage

    shown = hide_password(storage)
    check_storage(storage, error)
    study = _create_study(storage, shown, name, sampler, objectives, error)
    if len(study.directions) != objectives:
        raise error(
            f"study {name!r} in {shown} has {len(study.directions)} objective(s); "
            f"the spec has {objectives}: use another --out, --storage or name"
        )
    _check_fingerprint(study, shown, fingerprint, error)
    trials = study.get_trials(deepcopy=False)
    if not trials and first is not None:
        study.enqueue_trial(first, user_attrs=first_attrs or {})
    _requeue_interrupted(study, trials, first_attrs or {})
    return study


def _create_study(storage: str, shown: str, name: str, sampler, objectives: int, error):
    """optuna.create_study, its errors as one line naming --storage."""
    import optuna

    try:
        return optuna.create_study(
            storage=storage,
            study_name=name,
            sampler=sampler,
            directions=["minimize"] * objectives,
            load_if_exists=True,
        )
    except ImportError as err:
        raise error(
            f"--storage {shown!r}: {err} (the database's driver, such as "
            f"psycopg2-binary for PostgreSQL)"
        ) from None
    except Exception as err:  # SQLAlchemy's and Optuna's errors, one line
        raise error(
            f"--storage {shown!r}: {type(err).__name__}: {str(err).splitlines()[0]}"
        ) from None


def _check_fingerprint(study, shown: str, fingerprint: dict, error) -> None:
    """A new study keeps the spec's fingerprint; a resumed one must have the same."""
    stored = study.user_attrs.get("spec")
    if stored is None:
        study.set_user_attr("spec", fingerprint)
    elif stored != fingerprint:
        changed = sorted(
            k for k in set(fingerprint) | set(stored) if stored.get(k) != fingerprint.get(k)
        )
        said = [_changed_code(stored, fingerprint) if k == "code" else k for k in changed]
        raise error(
            f"study {study.study_name!r} in {shown} was made from a different spec "
            f"({', '.join(said)} changed); only trials may change on resume: "
            f"use another --out, --storage or name"
        )


def _changed_code(stored: dict, fingerprint: dict) -> str:
    """`the file of METHOD`, for each user's controller whose code digest differs."""
    old, new = stored.get("code") or {}, fingerprint.get("code") or {}
    methods = sorted(m for m in set(old) | set(new) if old.get(m) != new.get(m))
    return ", ".join(f"the file of {m}" for m in methods)


def _requeue_interrupted(study, trials, attrs: dict) -> None:
    """Trials left running by an interrupted process: failed, and queued again with the
    same parameters (and those of their user attributes named in `attrs`)."""
    from optuna.trial import TrialState

    for t in trials:
        if t.state == TrialState.RUNNING:
            study.tell(t.number, state=TrialState.FAIL)
            study.enqueue_trial(
                t.params,
                user_attrs={k: v for k, v in t.user_attrs.items() if k in attrs},
            )


def trial_event(trial, result: dict, done: int, total: int, **extra) -> dict:
    """The progress event of a finished trial (`extra`: what names its study)."""
    return {
        "kind": "trial",
        **extra,
        "number": trial.number,
        "status": result["status"],
        "values": result.get("values"),
        "error": result.get("error", ""),
        "wall": result["wall"],
        "done": done,
        "total": total,
    }


def trial_kind(trial) -> str:
    """complete, failed (a penalised run), pruned (all three counted), invalid (a sample
    refused before any run), interrupted, waiting."""
    state = trial.state.name
    if state == "COMPLETE":
        return "failed" if "failure" in trial.user_attrs else "complete"
    if state == "FAIL":
        return "invalid" if "invalid" in trial.user_attrs else "interrupted"
    return state.lower()


def trial_counts(trials) -> dict:
    """Trials per kind (trial_kind), "counted" (complete, pruned and failed ones) and
    "worker_time" (s, the workers' wall time summed)."""
    counts = {"complete": 0, "pruned": 0, "failed": 0, "invalid": 0, "interrupted": 0}
    for t in trials:
        counts[trial_kind(t)] = counts.get(trial_kind(t), 0) + 1
    counts["counted"] = counts["complete"] + counts["pruned"] + counts["failed"]
    counts["worker_time"] = sum(t.user_attrs.get("wall", 0.0) for t in trials)
    return counts


class StudyState:
    """One study as this process asks and tells it. Subclasses give `ask()` ->
    (trial, task for the worker); a worker's result is a dict with `status` (complete,
    pruned, failed), `values`, `error`, `wall` and optionally `intermediate` {step: value}."""

    def __init__(self, study, objectives: int):
        self.study, self.objectives = study, objectives
        self.running = 0
        self.counted = 0
        self.history = []  # (state, value, intermediate) of finished trials, for a pruner
        for t in study.get_trials(deepcopy=False):
            self._record(t.state.name, t.values, t.intermediate_values)

    def _record(self, state, values, intermediate):
        if state in ("COMPLETE", "PRUNED"):
            self.counted += 1
        if state in ("COMPLETE", "PRUNED") and intermediate:
            self.history.append(
                (state, values[0] if values and state == "COMPLETE" else None, dict(intermediate))
            )

    def ask(self):
        raise NotImplementedError

    def tell(self, trial, result) -> None:
        from optuna.trial import TrialState

        trial.set_user_attr("wall", round(result["wall"], 4))
        intermediate = result.get("intermediate", {})
        if self.objectives == 1:
            for step, value in sorted(intermediate.items()):
                trial.report(value, step)
        if result["status"] == "failed":
            trial.set_user_attr("failure", result["error"])
            penalty = [math.inf] * self.objectives
            self.study.tell(trial, penalty)
            self._record("COMPLETE", penalty, intermediate)
            return
        if result["status"] == "pruned":
            self.study.tell(trial, state=TrialState.PRUNED)
            self._record("PRUNED", None, intermediate)
            return
        self.study.tell(trial, result["values"])
        self._record("COMPLETE", result["values"], intermediate)


def run_trials(pool, states, target: int, evaluate, report=None) -> int:
    """Asks every state's study for trials, `pool.slots` at a time, the study with the
    fewest first, until each has `target` counted ones; `report(state, trial, result,
    done)` after each. Returns how many trials ran."""
    running, ran = {}, 0
    while True:
        while len(running) < pool.slots:
            state = min(
                (s for s in states if s.counted + s.running < target),
                key=lambda s: s.counted + s.running,
                default=None,
            )
            if state is None:
                break
            trial, task = state.ask()
            running[pool.submit(evaluate, task)] = (state, trial)
            state.running += 1
        if not running:
            return ran
        done = pool.next_done(list(running))
        state, trial = running.pop(done)
        state.running -= 1
        result = outcome(pool, done)
        state.tell(trial, result)
        ran += 1
        if report is not None:
            report(state, trial, result, sum(min(s.counted, target) for s in states))


def run_all(pool, evaluate, tasks: dict, each=None) -> dict:
    """{key: evaluate(task)} for every task, run on the pool; `each(key, result)` after
    each one."""
    futures = {pool.submit(evaluate, task): key for key, task in tasks.items()}
    out, pending = {}, list(futures)
    while pending:
        done = pool.next_done(pending)
        pending.remove(done)
        out[futures[done]] = outcome(pool, done)
        if each is not None:
            each(futures[done], out[futures[done]])
    return {key: out[key] for key in tasks}


def outcome(pool, job) -> dict:
    """A job's result on `pool` (pool.Executor); a job whose worker process died is a
    failed one with the reason in `error`, as any failed run (so the study goes on)."""
    from ..runtime.pool import WorkerCrashed

    try:
        return pool.result(job)
    except WorkerCrashed as err:
        return {"status": "failed", "error": str(err), "wall": 0.0, "intermediate": {}}


def evaluated(run, result: dict, timeout: float | None = None, what: str = "a trial") -> dict:
    """`result` updated with what `run()` returns, or with status "failed" and the reason
    in `error` (a worker records every failure and the study goes on); `wall` is its time.
    `run()` has `timeout` seconds of wall-clock time (runtime.deadline; None: none)."""
    from ..errors import RunTimedOut, SimulationDiverged, TrialFailed
    from ..runtime.deadline import deadline

    start = time.perf_counter()
    try:
        with deadline(timeout, what):
            result.update(run())
    except (SimulationDiverged, TrialFailed, InputError, ArithmeticError, RunTimedOut) as err:
        result.update(status="failed", error=str(err))
    except Exception as err:  # a bug of its own: its type and where, in one line
        result.update(
            status="failed",
            error=f"{type(err).__name__}: {err}; "
            + traceback.format_exc(limit=2).splitlines()[-1],
        )
    result["wall"] = time.perf_counter() - start
    return result
