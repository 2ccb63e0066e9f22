"""The one shape of the batch commands (sweep, study, tune, calibrate): the spec loaded and
checked once with Drake's warnings held, the output folder checked (new, or made by this
command: output/ownership.py), the cost checked against --yes, a --storage opened and a
--scheduler reached (a Dask client made and closed), then the work, timed, and its last
line. A refusal comes before the output folder is made, so it writes nothing."""

from __future__ import annotations

import os
import time
from dataclasses import dataclass
from typing import Any

from ..errors import UsageError
from ..optimize.storage import check_storage
from ..output.ownership import check_owned
from ..output.results import check_output_dir, output_path
from ..runtime.pool import check_scheduler
from ..sim.preflight import Cost, check_cost
from .inputs import drake_warnings_held, out_arg


@dataclass(frozen=True)
class Plan:
    """What a batch command is about to start: `name` (its default folder's name), the
    loaded `spec`, its `cost` and `what` (the work and the fields that set its size, for
    the cost check's message)."""

    name: str
    spec: Any
    cost: Cost
    what: str


def run_batch(args, command: str, folder: str, plan, work, last_line=None) -> int:
    """`plan()` (a Plan) loads and checks the input; the output folder is --out, else
    FOLDER/NAME; `work(spec, out, jobs)` runs it, and `last_line(result, seconds)` (default
    "finished in S s; summary: RESULT") is printed. Every check runs before any work."""
    with drake_warnings_held():
        planned = plan()
        out = out_arg(args.out) if args.out else output_path(folder, planned.name)
        check_output_dir(out, "--out")
        check_owned(out, command)
        check_cost(planned.cost, planned.what, args.yes)
        if getattr(args, "storage", None) is not None:
            check_storage(args.storage, UsageError)
        if getattr(args, "scheduler", None) is not None:
            check_scheduler(args.scheduler)
    start = time.perf_counter()
    result = work(planned.spec, out, args.jobs or os.cpu_count())
    seconds = time.perf_counter() - start
    print(
        last_line(result, seconds)
        if last_line
        else f"finished in {seconds:.1f} s; summary: {result}"
    )
    return 0


def optuna_work(args, title: str, header, describe, run, write):
    """The work of tune and calibrate: Optuna's per-trial INFO lines off (the progress line
    shows each trial), `run(spec, out, trials, jobs, scheduler, storage, progress,
    timeout)` with a progress line whose `header(spec, event)` and `describe(spec, event)`
    the command gives, then `write(result, out)` (the SUMMARY.md written)."""

    def work(spec, out, jobs):
        import optuna

        from ..runtime.progress import StudyProgress

        optuna.logging.set_verbosity(optuna.logging.WARNING)
        progress = StudyProgress(
            f"{title} {spec.name}",
            lambda event: header(spec, event),
            lambda event: describe(spec, event),
            scheduler=args.scheduler,
        )
        try:
            result = run(
                spec, out, args.trials, jobs, args.scheduler, args.storage, progress, args.timeout
            )
        finally:
            progress.close()
        return write(result, out)

    return work
