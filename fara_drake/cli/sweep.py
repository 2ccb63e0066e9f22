"""`fara-drake sweep SPEC`: many runs from a sweep spec (fara_drake/studies/sweep.py), a
results table and its plots."""

from __future__ import annotations

from ..runtime.progress import MessageProgress
from ..sim.preflight import describe
from .batch import Plan, run_batch
from .options import BUDGET, CLUSTER, out_option


def add_parser(sub) -> None:
    sweep = sub.add_parser(
        "sweep",
        parents=[out_option("results/sweeps/NAME"), CLUSTER, BUDGET],
        help="many runs from a sweep spec (TOML)",
    )
    sweep.add_argument("spec", help="the sweep spec, see fara_drake/studies/sweep.py")
    sweep.add_argument(
        "--case",
        help="the base scenario, as run --case reads it (a paper case, a shipped scenario "
        "or PATH.toml), in place of the spec's base",
    )


def cmd_sweep(args) -> int:
    from ..studies.plots import write_plots
    from ..studies.sweep import count_points, estimated_cost, load_spec, run_sweep

    def plan():
        spec = load_spec(args.spec, base=args.case, yes=args.yes)
        what = f"sweep {spec.name!r}: {count_points(spec)} points (base: {describe(spec.base)})"
        return Plan(spec.name, spec, estimated_cost(spec), what)

    def work(spec, out, jobs):
        progress = MessageProgress()
        rows = run_sweep(spec, out, jobs, args.scheduler, progress=progress, timeout=args.timeout)
        return out, rows, write_plots(spec, rows, out)

    def last_line(result, seconds):
        out, rows, plots = result
        failed = sum(r["status"] != "ok" for r in rows)
        return (
            f"{len(rows)} points ({failed} failed or diverged) in {seconds:.1f} s; "
            f"wrote {out}/results.csv and {len(plots)} plots"
        )

    return run_batch(args, "sweep", "results/sweeps", plan, work, last_line)
