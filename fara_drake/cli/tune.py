"""`fara-drake tune SPEC`: every method's gains tuned with an equal budget of closed-loop
trials (fara_drake/optimize/tune/)."""

from __future__ import annotations

from .batch import Plan, optuna_work, run_batch
from .options import add_optuna_command


def add_parser(sub) -> None:
    tune = add_optuna_command(
        sub, "tune", "trials per method", "tune every method's gains with an equal budget (Optuna)"
    )
    tune.add_argument("spec", help="the tuning spec, see docs/specs.md")


def cmd_tune(args) -> int:
    from ..optimize.tune.cost import estimated_cost
    from ..optimize.tune.report import write_outputs
    from ..optimize.tune.run import load_spec, run_tune

    def plan():
        spec = load_spec(args.spec)
        trials = args.trials or spec.trials
        what = (
            f"tune {spec.name!r}: {len(spec.methods)} methods x {trials} trials on "
            f"{len(spec.train)} train scenario(s)"
        )
        return Plan(spec.name, spec, estimated_cost(spec, trials), what)

    work = optuna_work(args, "tune", _header, _describe, run_tune, write_outputs)
    return run_batch(args, "tune", "results/tune", plan, work)


def _header(spec, event) -> str:
    return (
        f"{len(spec.methods)} methods x {event['total'] // len(spec.methods)} "
        f"trials, {event['done']} already done"
    )


def _describe(spec, event) -> str:
    values = ", ".join(f"{k}={v:.4g}" for k, v in zip(spec.objectives, event["values"] or []))
    why = event["error"][:80] if event["status"] != "complete" else values
    return f"{event['method']} #{event['number']} {event['status']} {why}"
