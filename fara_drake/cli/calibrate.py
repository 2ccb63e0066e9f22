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
    from ..optimize.calibrate.report import calibrate_command, estimated_cost
    from ..optimize.calibrate.run import load_spec

    def plan():
        spec = load_spec(args.spec)
        trials = args.trials or spec.trials
        runs = sum(len(spec.methods(spec.fit, c)) for c in spec.cases(spec.fit))
        what = f"calibrate {spec.name!r}: {trials} trials of {runs} runs each"
        return Plan(spec.name, spec, estimated_cost(spec, trials), what)

    return run_batch(
        args, "calibrate", "results/calibrate", plan, optuna_work(calibrate_command, args)
    )
