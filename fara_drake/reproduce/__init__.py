"""`fara-drake reproduce`: every table and figure of the paper from fresh simulations.

`reproduce(out_dir, quick, jobs, progress)` runs the paper's closed loops in parallel,
draws the figures, records Meshcat playbacks and writes REPORT.md and tables/*.csv. The
tree is built in a staging folder and moved into place at the end, so a failed run
leaves no half-written results behind. `progress(message)` reports each step."""

from __future__ import annotations

import os
import shutil
import time
from importlib import metadata
from pathlib import Path

from ..results import atomic_write_text
from . import figures as fig
from .paper_values import PAPER_IAE, PAPER_RMSE
from .report import markdown, write_tables
from .runs import paper_specs, run_all

FIGURE_NUMBERS = {"exponential": (4, 5, 8, 9), "sinusoidal": (10, 11, 14, 15)}


def versions() -> str:
    names = ("fara-drake", "drake", "numpy", "matplotlib")
    found = []
    for name in names:
        try:
            found.append(f"{name} {metadata.version(name)}")
        except metadata.PackageNotFoundError:
            pass
    import platform
    return ", ".join(found + [f"Python {platform.python_version()}"])


def reproduce(out_dir="results", quick=False, jobs=None, progress=print, recordings=True):
    """Builds the whole results tree; returns {"report": path, "results": runs, "wall": s}."""
    start = time.perf_counter()
    out_dir = Path(out_dir)
    jobs = jobs or os.cpu_count() or 1
    stage = out_dir.parent / f".{out_dir.name}.partial-{os.getpid()}"
    shutil.rmtree(stage, ignore_errors=True)
    try:
        specs = paper_specs(quick)
        progress(f"simulating {len(specs)} closed-loop runs on {jobs} process(es) ...")
        results = run_all(specs, stage, jobs, lambda done, total, r: progress(
            f"  [{done}/{total}] {r.spec.name}: {r.wall:.2f} s, "
            f"RMSE {', '.join(f'{x:.3e}' for x in r.metrics.rmse)} rad"))
        progress("simulating the fixed-time systems of Remark 3 (Figure 1) ...")
        fig1 = fig.figure1_data()
        progress("drawing figures ...")
        figures = draw_figures(results, fig1, stage)
        paths = []
        if recordings:
            progress("recording Meshcat playbacks ...")
            paths = record(results, stage)
        write = lambda rel, text: atomic_write_text(stage / rel, text)  # noqa: E731
        write_tables(results, fig1, write)
        context = {"quick": quick, "jobs": jobs, "cpus": os.cpu_count(), "versions": versions(),
                   "figures": figures, "recordings": paths,
                   "wall": time.perf_counter() - start}
        write("REPORT.md", markdown(results, fig1, context))
        _swap(stage, out_dir)
    finally:
        shutil.rmtree(stage, ignore_errors=True)
    return {"report": out_dir / "REPORT.md", "results": results, "fig1": fig1,
            "wall": time.perf_counter() - start}


def draw_figures(results, fig1, stage: Path):
    """Every paper figure as figures/*.png; returns [(title, relative path)]."""
    made = []

    def keep(title, name, figure):
        fig.save(figure, stage / "figures" / name)
        made.append((title, f"figures/{name}"))

    keep("Figure 1: fixed-time systems", "fig01_fixed_time.png", fig.figure1(fig1))
    for case, (n_track, n_err, n_bar, n_tau) in FIGURE_NUMBERS.items():
        runs = {r.spec.label: r for r in results.values()
                if r.spec.case == case and r.spec.label in fig.COLORS and "-" not in r.spec.label}
        keep(f"Figure {n_track}: tracking, {case}", f"fig{n_track:02d}_tracking_{case}.png",
             fig.tracking(runs, case, n_track))
        for j in range(3):
            keep(f"Figure {n_err + j}: joint {j + 1} error, {case}",
                 f"fig{n_err + j:02d}_error_joint{j + 1}_{case}.png",
                 fig.tracking_error(runs, case, j, n_err + j))
        keep(f"Figure {n_bar}: RMSE and IAE, {case}", f"fig{n_bar:02d}_rmse_iae_{case}.png",
             fig.rmse_iae_bars(runs, case, PAPER_RMSE[case], PAPER_IAE[case], n_bar))
        keep(f"Figure {n_tau}: torques, {case}", f"fig{n_tau:02d}_torque_{case}.png",
             fig.torques(runs, case, n_tau))
    return made


def record(results, stage: Path):
    from pydrake.geometry import Meshcat

    from ..recording import write_recording
    meshcat = Meshcat()
    paths = []
    for r in results.values():
        if r.spec.label == "A5":
            rel = f"recordings/{r.spec.case}-A5.html"
            write_recording(r.trajectory, stage / rel, meshcat=meshcat)
            paths.append(rel)
    return paths


def _swap(stage: Path, out_dir: Path) -> None:
    """Moves the finished tree into place, replacing an older one only at the very end."""
    old = out_dir.parent / f".{out_dir.name}.old-{os.getpid()}"
    if out_dir.exists():
        out_dir.rename(old)
    stage.rename(out_dir)
    shutil.rmtree(old, ignore_errors=True)
