"""The robustness studies shipped in scenarios/studies/: sweeps with a short Markdown
summary of what they found, computed from the sweep they just ran."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np

from ..errors import InputError
from ..output.ownership import claim
from ..output.plotting import COLORS, save, styled, subplots
from ..output.results import atomic_write_text
from ..paper.fixed_time import a5_settling_bounds
from ..resources import scenarios_dir
from ..sim.simulation import resolve_params
from .on_case import study_spec
from .plots import scalar, worst, write_plots
from .sweep import load_spec, run_sweep

STUDIES_DIR = scenarios_dir() / "studies"
STUDIES = (
    "initial-conditions",
    "initial-conditions-6dof",
    "noise",
    "saturation",
    "payload",
    "realworld",
)


def run_study(
    name,
    *,
    out=None,
    jobs=None,
    scheduler=None,
    samples=None,
    progress=None,
    case=None,
    timeout=None,
    specs=None,
) -> Path:
    """Runs a study's sweep and writes DIR/SUMMARY.md; returns its path. The
    initial-conditions studies (any arm) get the convergence-time summary. With `case`
    (a paper case or a scenario file) the study runs on it (studies/on_case.py). `specs`:
    the sweeps as on_case.study_specs loaded them (the command line loads them once)."""
    if name not in STUDIES:
        raise InputError(f"study = {name!r}: must be one of {', '.join(STUDIES)}")
    if name == "realworld":  # four sweeps on both cases: fara_drake/studies/realworld.py
        from .realworld import CASES, run_realworld_study

        cases = (case,) if case else CASES
        return run_realworld_study(
            out, jobs, scheduler, progress, cases=cases, timeout=timeout, specs=specs
        )
    if not specs:
        specs = [study_spec(name, case) if case else load_spec(STUDIES_DIR / f"{name}.toml")]
    (spec,) = specs
    if samples:
        spec = dataclasses.replace(spec, samples=samples)
    out = claim(out or f"results/studies/{name}", "study")
    rows = run_sweep(spec, out, jobs, scheduler, progress, timeout=timeout)
    plots = write_plots(spec, rows, out)
    lines = _head(name, rows, case)
    if name.startswith("initial-conditions"):
        lines += _initial_conditions(spec, rows, out)
    else:
        lines += _by_axis(spec, rows)
    lines += [f"![{p}]({p})" for p in plots] + [""]
    return atomic_write_text(out / "SUMMARY.md", "\n".join(lines) + "\n")


def _head(name: str, rows, case) -> list[str]:
    on = f" on `{case}`" if case else ""
    return [
        f"# Study: {name}",
        "",
        f"{len(rows)} closed-loop runs, "
        f"{sum(r['status'] == 'ok' for r in rows)} completed; spec "
        f"`scenarios/studies/{name}.toml`{on}, table `results.csv`.",
        "",
    ]


def a5_t_max(spec) -> tuple[float, int]:
    """(T_max of eq 44, joints) for A5 as the study runs it: the base scenario's own
    [params.A5] (and TDE delay) on its own number of joints."""
    scenario = spec.base
    params = resolve_params(scenario, "A5")
    return a5_settling_bounds(params, scenario.num_joints).t_max, scenario.num_joints


@styled
def _initial_conditions(spec, rows, out: Path) -> list[str]:
    """Convergence time against the initial error norm (over the initial_error axes),
    with A5's T_max (eq 44)."""
    t_max, n = a5_t_max(spec)
    varied = [a.name for a in spec.axes if a.name.startswith("initial_error[")]
    norm = np.array([np.linalg.norm([r[k] for k in varied]) for r in rows])
    conv = worst(rows, "convergence_time")
    fig, ax = subplots(figsize=(8, 5))
    lines = _convergence_table(ax, spec, rows, norm, conv)
    ax.axhline(t_max, color="k", ls="--", label=f"A5 T_max (eq 44) = {t_max:.3f} s")
    ax.set(
        xlabel="initial error norm ||e(0)|| (rad)",
        ylabel="convergence time, slowest joint (s)",
        title="Convergence time (|e| < 1e-3 rad) against the initial error",
    )
    ax.legend()
    save(fig, out / "plots/convergence_vs_initial_error.png")
    return (
        [
            f"A5's guaranteed bound T_max (eq 44) = {t_max:.4f} s, from the base scenario's A5 "
            f"parameters on its {n} joints. Initial errors on {len(varied)} of them. "
            "Convergence: first time after which |e| < 1e-3 rad on every joint (slowest joint "
            "shown).",
            "",
        ]
        + lines
        + ["", "![convergence](plots/convergence_vs_initial_error.png)", ""]
    )


def _convergence_table(ax, spec, rows, norm, conv) -> list[str]:
    """Per method: its runs' convergence times plotted on `ax` against the initial error
    norm, and a table row of how many converged, the largest, the median and the slope."""
    lines = [
        "| method | runs | converged | largest convergence time (s) | median (s) | "
        "slope vs initial error (s/rad) |",
        "|---|---|---|---|---|---|",
    ]
    for m in spec.methods:
        mask = np.array([r["method"] == m for r in rows])
        ok = mask & np.isfinite(conv)
        ax.plot(
            norm[mask],
            np.where(np.isfinite(conv[mask]), conv[mask], np.nan),
            "o",
            ms=3,
            color=COLORS.get(m),
            label=m,
        )
        slope = np.polyfit(norm[ok], conv[ok], 1)[0] if ok.sum() > 2 else np.nan
        lines.append(
            f"| {m} | {mask.sum()} | {ok.sum()} | "
            f"{np.max(conv[ok]) if ok.any() else np.nan:.3f} | "
            f"{np.median(conv[ok]) if ok.any() else np.nan:.3f} | {slope:.3f} |"
        )
    return lines


def _mean(values) -> str:
    """Mean, or "never" when a run never converged (NaN), "-" when there is nothing."""
    if not len(values):
        return "-"
    return "never" if np.isnan(values).any() else f"{np.mean(values):.3e}"


def _by_axis(spec, rows) -> list[str]:
    """A table per axis value and method of the worst joint's RMSE, convergence, chattering."""
    lines = []
    for axis in spec.axes:
        try:
            values = sorted({scalar(r[axis.name]) for r in rows})
        except (TypeError, ValueError):
            continue
        lines += [
            f"Worst joint per run, against `{axis.name}` (mean over the other axes; "
            'convergence: |e| < 1e-3 rad on every joint, "never" if any run did not):',
            "",
            "| " + axis.name + " | method | ok | RMSE (rad) | convergence (s) | chattering (N m) "
            "| peak torque (N m) |",
            "|---|---|---|---|---|---|---|",
        ]
        metrics = {
            k: worst(rows, k) for k in ("rmse", "convergence_time", "chattering", "max_abs_torque")
        }
        for v in values:
            for m in spec.methods:
                mask = np.array([r["method"] == m and scalar(r[axis.name]) == v for r in rows])
                ok = mask & np.isfinite(metrics["rmse"])
                cells = [_mean(metrics[k][ok]) for k in metrics]
                lines.append(
                    f"| {v:g} | {m} | {ok.sum()}/{mask.sum()} | " + " | ".join(cells) + " |"
                )
        lines.append("")
    return lines
