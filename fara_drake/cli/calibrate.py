"""`fara-drake calibrate SPEC`: the model's unknowns identified from the paper's tables
(fara_drake/optimize/calibrate/); the gains are never changed."""

from __future__ import annotations

from .batch import Plan, optuna_work, run_batch
from .options import add_optuna_command


def add_parser(sub) -> None:
    cal = add_optuna_command(
        sub,
        "calibrate",
        "counted trials",
        "identify the model's unknowns from the paper's tables (Optuna); gains are never changed",
    )
    cal.add_argument("spec", help="the calibration spec, see docs/specs.md")


def cmd_calibrate(args) -> int:
    from ..optimize.calibrate.report import estimated_cost, write_outputs
    from ..optimize.calibrate.run import load_spec, run_calibrate

    def plan():
        spec = load_spec(args.spec)
        trials = args.trials or spec.trials
        runs = sum(len(spec.methods(spec.fit, c)) for c in spec.cases(spec.fit))
        what = f"calibrate {spec.name!r}: {trials} trials of {runs} runs each"
        return Plan(spec.name, spec, estimated_cost(spec, trials), what)

    work = optuna_work(args, "calibrate", _header, _describe, run_calibrate, write_outputs)
    return run_batch(args, "calibrate", "results/calibrate", plan, work)


def _header(spec, event) -> str:
    return (
        f"{len(spec.unknowns)} unknowns, {len(spec.fit)} fitted cells, {len(spec.validate)} "
        f"held out; {event['total']} trials, {event['done']} already done"
    )


def _describe(spec, event) -> str:
    if event["status"] != "complete":
        return f"#{event['number']} {event['status']} {event['error'][:80]}"
    return f"#{event['number']} objective {event['values'][0]:.4g}"
