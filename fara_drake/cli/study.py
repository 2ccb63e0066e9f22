"""`fara-drake study NAME`: a robustness study shipped in scenarios/studies/
(fara_drake/studies/shipped.py), on its own base or on `--case`."""

from __future__ import annotations

import dataclasses

from ..errors import UsageError
from ..runtime.progress import MessageProgress
from ..sim.preflight import describe
from .batch import Plan, run_batch
from .options import BUDGET, CLUSTER, out_option, positive_int


def add_parser(sub) -> None:
    study = sub.add_parser(
        "study",
        parents=[BUDGET, out_option("results/studies/NAME"), CLUSTER],
        help="a robustness study shipped in scenarios/studies/",
    )
    study.add_argument(
        "name",
        help="initial-conditions | initial-conditions-6dof | noise | "
        "saturation | payload | realworld",
    )
    study.add_argument(
        "--samples", type=positive_int, help="override the number of random samples"
    )
    study.add_argument(
        "--case",
        help="run the study on this scenario (as run --case reads it: a paper case, a "
        "shipped scenario or PATH.toml, any arm) instead of its own base",
    )


def cmd_study(args) -> int:
    from ..studies.on_case import case_label, study_cost, study_specs
    from ..studies.shipped import STUDIES, run_study

    if args.name not in STUDIES:
        raise UsageError(f"study = {args.name!r}: must be one of {', '.join(STUDIES)}")

    def plan():
        specs = [with_samples(spec, args) for spec in study_specs(args.name, args.case)]
        points, cost = study_cost(specs)
        what = f"study {args.name!r}: {points} points (base: {describe(specs[0].base)})"
        name = f"{args.name}-{case_label(args.case)}" if args.case else args.name
        return Plan(name, specs, cost, what)

    def work(specs, out, jobs):
        return run_study(
            args.name,
            out=out,
            jobs=jobs,
            scheduler=args.scheduler,
            progress=MessageProgress(),
            case=args.case,
            timeout=args.timeout,
            specs=specs,
        )

    return run_batch(args, "study", "results/studies", plan, work)


def with_samples(spec, args):
    """`spec` with --samples applied (refused for a study without random axes)."""
    from ..studies.sweep import check_size

    if not args.samples:
        return spec
    if not any(a.random for a in spec.axes):
        raise UsageError(
            f"--samples {args.samples}: study {args.name!r} has no random "
            f"axes, so it takes no samples"
        )
    spec = dataclasses.replace(spec, samples=args.samples)
    check_size(spec, f"study {args.name!r}")
    return spec
