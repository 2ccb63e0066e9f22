"""`fara-drake reproduce`: every table and figure of the paper from fresh simulations.

`reproduce(out_dir, *, quick, jobs, progress)` runs the paper's closed loops in parallel,
draws the figures, records Meshcat playbacks and writes REPORT.md and tables/*.csv. The
tree is built in a staging folder and moved into place at the end, so a failed run
leaves no half-written results behind. `progress(message)` reports each step.

Its outputs go in their own folder (the command line's default is results/paper/, beside
what run, sweep and study write); a file MANIFEST there lists what reproduce made, and
only those are ever replaced: a folder of the same name that reproduce did not make
(runs/ of `fara-drake run`, say) stops it before any work starts."""

from __future__ import annotations

import json
import os
import shutil
import time
from concurrent.futures import as_completed
from importlib import metadata
from pathlib import Path

from ..errors import InputError
from ..output.plotting import save
from ..output.results import (
    atomic_write_text,
    check_output_dir,
    remove_leftovers,
    staging_folder,
    swap_in,
)
from ..paper.values import PAPER_IAE, PAPER_RMSE
from ..runtime.pool import process_pool
from ..runtime.workers import pool_of
from . import figures as fig
from . import manifest
from .manifest import MANIFEST
from .report import markdown
from .runs import execute, paper_specs
from .tables import write_tables

FIGURE_NUMBERS = {"exponential": (4, 5, 8, 9), "sinusoidal": (10, 11, 14, 15)}
OUTPUTS = ("REPORT.md", "runs", "figures", "tables", "recordings")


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


def load_reproduce_model(name: str):
    """None for the representative model, else the CalibratedModel `name` (a shipped one
    or a calibrated.toml), checked on both paper cases."""
    from ..config.scenario import PAPER_CASES
    from ..optimize.calibrate.model import REPRESENTATIVE, load_model

    if name == REPRESENTATIVE:
        return None
    return load_model(name, tuple(PAPER_CASES.values()))


def reproduce(
    out_dir="results", *, quick=False, jobs=None, progress=print, recordings=True, model=None
):
    """Builds the whole results tree; returns {"report": path, "results": runs, "wall": s}.
    With `model` (a CalibratedModel) every case runs on its values and the report says so.

    One process pool does everything that takes time: the closed-loop runs, the fixed-time
    systems of Figure 1, and each case's figures as soon as that case's runs are done."""
    start = time.perf_counter()
    out_dir = Path(out_dir)
    check_reproduce_dir(out_dir)
    jobs = jobs or os.cpu_count() or 1
    remove_leftovers(out_dir.parent, out_dir.name)
    stage = staging_folder(out_dir)
    try:
        specs = sorted(paper_specs(quick, model), key=lambda s: list(FIGURE_NUMBERS).index(s.case))
        progress(
            f"simulating {len(specs)} closed-loop runs and Figure 1 on {jobs} process(es) ..."
        )
        with pool_of(process_pool, jobs) as pool:
            results, fig1, figures = _run_pipeline(pool, specs, stage, progress)
        figures = [_figure1(fig1, stage)] + figures
        paths = []
        if recordings:
            progress("recording Meshcat playbacks ...")
            paths = record(results, stage)
        write = lambda rel, text: atomic_write_text(stage / rel, text)  # noqa: E731
        write_tables(results, fig1, write)
        context = _context(quick, jobs, figures, paths, model)
        context["wall"] = time.perf_counter() - start
        write("REPORT.md", markdown(results, fig1, context))
        _swap(stage, out_dir)
    finally:
        shutil.rmtree(stage, ignore_errors=True)
    return {
        "report": out_dir / "REPORT.md",
        "results": results,
        "fig1": fig1,
        "wall": time.perf_counter() - start,
    }


def _figure1(fig1, stage) -> tuple[str, str]:
    save(fig.figure1(fig1), stage / "figures" / "fig01_fixed_time.png")
    return ("Figure 1: fixed-time systems", "figures/fig01_fixed_time.png")


def _context(quick, jobs, figures, recordings, model) -> dict:
    """What REPORT.md says about the invocation (its wall time is added last)."""
    return {
        "quick": quick,
        "jobs": jobs,
        "cpus": os.cpu_count(),
        "versions": versions(),
        "figures": figures,
        "recordings": recordings,
        "model": model,
    }


def _run_pipeline(pool, specs, stage, progress):
    runs = {pool.submit(execute, spec, stage): spec for spec in specs}
    fig1 = pool.submit(fig.figure1_data)
    pending = {case: {s.name for s in specs if s.case == case} for case in FIGURE_NUMBERS}
    results, figure_jobs = {}, []
    for future in as_completed(runs):
        r = future.result()
        results[r.spec.name] = r
        progress(
            f"  [{len(results)}/{len(specs)}] {r.spec.name}: {r.wall:.2f} s, "
            f"RMSE {', '.join(f'{x:.3e}' for x in r.metrics.rmse)} rad"
        )
        pending[r.spec.case].discard(r.spec.name)
        if not pending[r.spec.case]:
            case_runs = {
                n: v
                for n, v in results.items()
                if v.spec.case == r.spec.case and v.spec.label in fig.PAPER_LABELS
            }
            figure_jobs += [
                pool.submit(draw_figure, case_runs, r.spec.case, item, stage)
                for item in case_figures(r.spec.case)
            ]
            progress(f"  drawing the {r.spec.case} figures ...")
    figures = [job.result() for job in figure_jobs]
    results = {spec.name: results[spec.name] for spec in specs}
    return results, fig1.result(), sorted(figures, key=lambda item: item[1])


def case_figures(case):
    """(title, file name, drawing function, extra args) of one case's paper figures."""
    n_track, n_err, n_bar, n_tau = FIGURE_NUMBERS[case]
    items = [
        (
            f"Figure {n_track}: tracking, {case}",
            f"fig{n_track:02d}_tracking_{case}.png",
            fig.tracking,
            (n_track,),
        )
    ]
    items += [
        (
            f"Figure {n_err + j}: joint {j + 1} error, {case}",
            f"fig{n_err + j:02d}_error_joint{j + 1}_{case}.png",
            fig.tracking_error,
            (j, n_err + j),
        )
        for j in range(3)
    ]
    items += [
        (
            f"Figure {n_bar}: RMSE and IAE, {case}",
            f"fig{n_bar:02d}_rmse_iae_{case}.png",
            fig.rmse_iae_bars,
            (PAPER_RMSE[case], PAPER_IAE[case], n_bar),
        ),
        (
            f"Figure {n_tau}: torques, {case}",
            f"fig{n_tau:02d}_torque_{case}.png",
            fig.torques,
            (n_tau,),
        ),
    ]
    return items


def draw_figure(results, case, item, stage: Path):
    """Draws one figure of `case_figures` to figures/NAME; returns (title, relative path)."""
    title, name, draw, args = item
    runs = {r.spec.label: r for r in results.values() if r.spec.label in fig.PAPER_LABELS}
    save(draw(runs, case, *args), stage / "figures" / name)
    return title, f"figures/{name}"


def record(results, stage: Path):
    from pydrake.geometry import Meshcat

    from ..output.recording import release_meshcat_references, write_recording

    meshcat = Meshcat()
    paths = []
    for r in results.values():
        if r.spec.label == "A5":
            rel = f"recordings/{r.spec.case}-A5.html"
            write_recording(r.trajectory, stage / rel, meshcat=meshcat)
            paths.append(rel)
    del meshcat
    release_meshcat_references()
    return paths


def made_here(out_dir: Path) -> set:
    """The names in out_dir that an earlier reproduce made (its MANIFEST)."""
    return manifest.made_items(Path(out_dir))


def check_reproduce_dir(out_dir) -> None:
    """Raises InputError, before any work, if out_dir cannot be written or holds one of
    reproduce's names that reproduce did not make (it would be replaced, and lost)."""
    out_dir = Path(out_dir)
    check_output_dir(out_dir, "--out")
    if not out_dir.is_dir():
        return
    ours = made_here(out_dir)
    foreign = [name for name in OUTPUTS if (out_dir / name).exists() and name not in ours]
    if foreign:
        raise InputError(
            f"--out {str(out_dir)!r}: {', '.join(foreign)} there was not made by "
            f"reproduce, and reproduce replaces only what it made; choose another "
            f"folder (the default is results/paper)"
        )
    unlisted = manifest.foreign_files(out_dir, [name for name in OUTPUTS if name in ours])
    if unlisted:
        raise InputError(
            f"--out {str(out_dir)!r}: {', '.join(unlisted[:3])}"
            f"{' ...' if len(unlisted) > 3 else ''} there was not made by "
            f"reproduce, and reproduce replaces its folders as a whole; move "
            f"{'it' if len(unlisted) == 1 else 'them'} or choose another folder"
        )


def _swap(stage: Path, out_dir: Path) -> None:
    """Moves each finished part (REPORT.md, runs/, figures/, ...) into out_dir, each
    replacing the one an earlier reproduce made as a unit; anything else in out_dir stays."""
    out_dir.mkdir(parents=True, exist_ok=True)
    check_reproduce_dir(out_dir)
    remove_leftovers(out_dir)
    items = sorted(item.name for item in stage.iterdir())
    atomic_write_text(
        out_dir / MANIFEST, json.dumps(manifest.contents(out_dir, stage, items)) + "\n"
    )
    for name in items:
        target = out_dir / name
        if target.is_dir() != (stage / name).is_dir() and target.exists():
            shutil.rmtree(target) if target.is_dir() else target.unlink()
        if (stage / name).is_dir():
            swap_in(stage / name, target)
        else:
            os.replace(stage / name, target)
