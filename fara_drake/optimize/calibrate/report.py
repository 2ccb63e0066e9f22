"""`fara-drake calibrate`'s files: DIR/calibrated.toml (the identified values as scenario
overrides), DIR/SUMMARY.md, its numbers in DIR/summary.json and DIR/figures/*.png, all
computed from the calibration just run."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
from matplotlib.ticker import FuncFormatter, NullFormatter

from ...output.plotting import COLORS, save, subplots
from ...output.results import atomic_write_text, json_safe
from ...runtime.progress import hide_password
from ...sim.preflight import Cost, run_cost
from ..tune.trial import fast
from .model import model_toml
from .run import CalibrateResult, run_calibrate
from .spec import PAPER_TARGETS, CalibrateSpec, Cell
from .trial import cell_value

BAND = (0.9, 1.1)
TARGETS = {"paper": "the paper's Tables 2-5", "spec": "the spec's own [targets]"}
PLAIN = FuncFormatter(lambda y, _: f"{y:g}")
RATIO_TICKS = (0.2, 0.3, 0.5, 0.7, 0.8, 0.9, 1.0, 1.1, 1.25, 1.5, 2.0, 3.0, 5.0)
SOME = FuncFormatter(lambda y, _: f"{y:g}" if f"{y:.1e}"[0] in "25" else "")  # minor ticks


def estimated_cost(spec: CalibrateSpec, trials=None) -> Cost:
    """The trials' runs on the fitted cases, and the two faithful passes."""

    def runs(cells, convert):
        return sum(
            run_cost(convert(spec.scenarios[c])).seconds * len(spec.methods(cells, c))
            for c in spec.cases(cells)
        )

    seconds = (trials or spec.trials) * runs(spec.fit, fast if spec.fast_trials else (lambda s: s))
    seconds += 2 * runs(spec.fit + spec.validate, lambda s: s)
    biggest = max((run_cost(s) for s in spec.scenarios.values()), key=lambda c: c.bytes)
    return Cost(seconds / 6e-5, seconds, biggest.bytes)


def calibrate_command(
    spec: CalibrateSpec,
    out,
    trials=None,
    jobs=1,
    scheduler=None,
    storage=None,
    stream=None,
    timeout=None,
) -> Path:
    """Runs a calibration with progress on `stream` and writes its files into `out` (the
    command line checks it and the cost first); returns SUMMARY.md."""
    import optuna

    from ...runtime.progress import StudyProgress

    optuna.logging.set_verbosity(optuna.logging.WARNING)
    fit = len(spec.fit)

    def header(event):
        return (
            f"{len(spec.unknowns)} unknowns, {fit} fitted cells, {len(spec.validate)} held "
            f"out; {event['total']} trials, {event['done']} already done"
        )

    def describe(event):
        if event["status"] != "complete":
            return f"#{event['number']} {event['status']} {event['error'][:80]}"
        return f"#{event['number']} objective {event['values'][0]:.4g}"

    progress = StudyProgress(f"calibrate {spec.name}", header, describe, stream, scheduler)
    result = run_calibrate(spec, out, trials, jobs, scheduler, storage, progress, timeout)
    progress.close()
    return write_outputs(result, out)


def write_outputs(result: CalibrateResult, out) -> Path:
    out = Path(out)
    atomic_write_text(out / "calibrated.toml", calibrated_toml(result))
    figures = []
    for name, draw in (
        ("ratios", ratio_figure),
        ("unknowns", unknowns_figure),
        ("history", history_figure),
    ):
        save(draw(result), out / "figures" / f"{name}.png")
        figures.append(f"figures/{name}.png")
    atomic_write_text(out / "summary.json", json.dumps(json_safe(record(result)), indent=1) + "\n")
    shown = hide_password(result.storage).replace(str(out.resolve()), str(out))
    return atomic_write_text(out / "SUMMARY.md", summary(result, figures, shown))


# --- numbers ------------------------------------------------------------------------------


def ratio(cell: Cell, measured) -> float | None:
    if measured is None:
        return None
    return cell_value(cell, measured) / cell.target


def describe_cells(cells) -> str:
    """'iae on sinusoidal: A1, A2 (6 cells)' per metric and case."""
    groups = {}
    for c in cells:
        groups.setdefault((c.metric, c.case), []).append(c.method)
    parts = [
        f"{m.upper()} of {', '.join(dict.fromkeys(ms))} on {case}"
        for (m, case), ms in groups.items()
    ]
    return "; ".join(parts) + f" ({len(cells)} cells)" if cells else "none"


def other_cells(result: CalibrateResult) -> list[Cell]:
    """The cells of the cases run that are neither fitted nor held out, where a target
    exists (the paper's tables, or the spec's own)."""
    spec = result.spec
    used = {c.key for c in spec.fit + spec.validate}
    measured = result.faithful.get("before") or result.faithful.get("after") or {}
    out = []
    for case, methods in measured.items():
        for method in methods:
            for metric in ("iae", "rmse"):
                values = (
                    PAPER_TARGETS[metric].get(case, {}).get(method)
                    if spec.targets == "paper"
                    else None
                )
                if values is None or len(values) != spec.scenarios[case].num_joints:
                    continue
                weight = 1.0 if metric == "iae" else spec.rmse_weight
                out += [
                    c
                    for j in range(len(values))
                    if (c := Cell(metric, case, method, j, values[j], weight)).key not in used
                ]
    return out


def within(cells, measured) -> int:
    return sum(BAND[0] <= ratio(c, measured) <= BAND[1] for c in cells) if measured else 0


def rms_log(objective):
    return math.sqrt(objective) if objective is not None else None


def record(result: CalibrateResult) -> dict:
    spec = result.spec
    cells = {"fit": spec.fit, "validate": spec.validate, "other": other_cells(result)}
    return {
        "name": spec.name,
        "study": result.study_name,
        "best_trial": result.best_trial,
        "best_from": result.best_from,
        "values": result.values,
        "best_objective": result.best_objective,
        "trial_objective": result.trial_objective,
        "threshold": result.threshold,
        "near_best": result.near,
        "near_points": result.near_points,
        "slices": result.slices,
        "unknowns": {
            u.unknown.path: {
                "low": u.unknown.low,
                "high": u.unknown.high,
                "log": u.unknown.log,
                "base": u.base,
                "best": u.best,
                "spread": [u.low, u.high],
                "status": u.status,
            }
            for u in result.unknowns
        },
        "objective": {
            kind: {label: result.objective(label, cells[kind]) for label in ("before", "after")}
            for kind in ("fit", "validate")
        },
        "cells": {
            kind: [
                {
                    "cell": c.key,
                    "target": c.target,
                    "weight": c.weight,
                    "before": ratio(c, result.faithful.get("before")),
                    "after": ratio(c, result.faithful.get("after")),
                }
                for c in cs
            ]
            for kind, cs in cells.items()
        },
        "counts": result.counts,
        "trials_run": result.ran,
        "wall": result.wall,
        "failures": result.failures,
    }


# --- calibrated.toml ----------------------------------------------------------------------


def calibrated_toml(result: CalibrateResult) -> str:
    spec = result.spec
    fit = result.objective("after", spec.fit)
    held = result.objective("after", spec.validate)
    info = {
        "spec": spec.name,
        "targets": TARGETS[spec.targets],
        "study": result.study_name,
        "trial": result.best_trial,
        "best": result.best_from,
        "trials": result.counts["counted"],
        "fit": describe_cells(spec.fit),
        "validate": describe_cells(spec.validate),
        "objective": "weighted mean of ln(measured / target)^2 over the fitted cells "
        f"(IAE weight 1, RMSE weight {spec.rmse_weight:g})",
        "near_best": f"points (trials and slices) with sqrt(objective) <= sqrt(best) + "
        f"{spec.near_best:g} ({result.near_points} points)",
    }
    if spec.note:
        info["note"] = spec.note
    if fit is not None:
        info["fit_objective"] = fit
    if held is not None:
        info["validate_objective"] = held
    comment = (
        f"fara-drake calibrate: spec {spec.name!r}, {result.best_from} of study "
        f"{result.study_name!r}.\nThe identified values (and the fixed settings) as "
        f"scenario overrides; `fara-drake reproduce --model FILE` runs the paper on them."
    )
    spread = {u.unknown.path: (u.low, u.high) for u in result.unknowns}
    status = {u.unknown.path: u.status for u in result.unknowns}
    return model_toml(info, result.values, spread, status, comment)


# --- figures ------------------------------------------------------------------------------


def ratio_figure(result: CalibrateResult):
    """measured / target of every fitted, held-out and other cell, before and after."""
    spec = result.spec
    groups = [
        (f"fitted: {describe_cells(spec.fit)}", spec.fit),
        (f"held out: {describe_cells(spec.validate)}", spec.validate),
        ("other cells of the cases run (not used)", other_cells(result)),
    ]
    groups = [(title, cells) for title, cells in groups if cells]
    fig, axes = subplots(len(groups), 1, figsize=(13, 3.6 * len(groups)), squeeze=False)
    for ax, (title, cells) in zip(axes[:, 0], groups):
        x = np.arange(len(cells))
        for shift, label, style in ((-0.2, "before", {"color": "0.7"}), (0.2, "after", {})):
            values = [ratio(c, result.faithful.get(label)) for c in cells]
            if any(v is None for v in values):
                continue
            colors = style.get("color") or [COLORS.get(c.method, "C0") for c in cells]
            ax.bar(
                x + shift,
                np.array(values) - 1.0,
                width=0.4,
                bottom=1.0,
                color=colors,
                label="base model" if label == "before" else "calibrated",
            )
        ax.axhspan(*BAND, color="g", alpha=0.08, label="0.9-1.1")
        ax.axhline(1.0, color="k", lw=0.8)
        ax.set_yscale("log")
        low, high = ax.get_ylim()
        ax.set_yticks([t for t in RATIO_TICKS if low <= t <= high])
        ax.yaxis.set_major_formatter(PLAIN)
        ax.yaxis.set_minor_formatter(NullFormatter())
        ax.set_xticks(
            x,
            [f"{c.metric} {c.case[:3]} {c.method} j{c.joint + 1}" for c in cells],
            rotation=90,
            fontsize=7,
        )
        ax.set_ylabel("measured / target")
        ax.set_title(title, fontsize=9)
        ax.legend(fontsize=7, loc="upper left")
    fig.suptitle(f"Calibration {spec.name}: cells before (grey) and after (method colours)")
    return fig


def _done(result):
    return [
        (n, v, p)
        for n, kind, v, p in result.trials
        if kind == "complete" and v is not None and math.isfinite(v)
    ]


def unknowns_figure(result: CalibrateResult):
    """Objective against each unknown over the completed trials: near-best ones coloured,
    the spread shaded, the best starred, the base model's value dashed."""
    k = len(result.unknowns)
    cols = min(3, k)
    rows = -(-k // cols)
    fig, axes = subplots(rows, cols, figsize=(4.6 * cols, 3.6 * rows), squeeze=False)
    done = _done(result)
    near = set(result.near)
    trial = next(p for n, _, p in done if n == result.best_trial)
    for ax, u in zip(axes.ravel(), result.unknowns):
        path = u.unknown.path
        xs = np.array([p[path] for _, _, p in done])
        ys = np.array([v for _, v, _ in done])
        close = np.array([n in near for n, _, _ in done])
        ax.scatter(xs[~close], ys[~close], s=8, color="0.6", label="trials")
        ax.scatter(xs[close], ys[close], s=12, color="C3", label="near-best")
        ax.axvspan(u.low, u.high, color="C3", alpha=0.12)
        last = max((p["pass"] for p in result.slices), default=0)
        for number in range(1, last + 1):
            cut = sorted(
                (p["value"], p["objective"])
                for p in result.slices
                if p["unknown"] == path
                and p["pass"] == number
                and p["objective"] is not None
                and math.isfinite(p["objective"])
            )
            if number == 1:
                cut = sorted(cut + [(trial[path], result.trial_objective)])
            if cut:
                ax.plot(
                    *zip(*cut),
                    "o-",
                    color="C0",
                    ms=3,
                    lw=1,
                    alpha=1.0 if number == last else 0.35,
                    label=f"slice, pass {number}",
                )
        ax.plot(u.best, result.best_objective, "k*", ms=12, label="identified")
        if isinstance(u.base, (int, float)) and u.unknown.low <= u.base <= u.unknown.high:
            ax.axvline(u.base, color="k", ls="--", lw=0.8, label="base model")
        ax.axhline(result.threshold, color="C3", lw=0.8, ls=":")
        if u.unknown.log:
            ax.set_xscale("log")
            ax.xaxis.set_major_formatter(PLAIN)
            ax.xaxis.set_minor_formatter(SOME)
        if np.all(ys > 0):
            ax.set_yscale("log")
        ax.set_xlim(u.unknown.low, u.unknown.high)
        ax.set(xlabel=path, ylabel="objective")
        ax.set_title(u.status, fontsize=9)
    for ax in axes.ravel()[k:]:
        ax.set_visible(False)
    axes[0, 0].legend(fontsize=7)
    fig.suptitle(
        f"Objective against each unknown ({len(done)} trials, the slices through the best "
        f"one; shaded: the spread; dotted: the near-best bound)",
        fontsize=10,
    )
    return fig


def history_figure(result: CalibrateResult):
    fig, ax = subplots(1, 1, figsize=(7.5, 3.4))
    done = _done(result)
    x = np.array([n for n, _, _ in done])
    y = np.array([v for _, v, _ in done])
    ax.scatter(x, y, s=8, color="C0", alpha=0.5, label="trial")
    ax.plot(x, np.fmin.accumulate(y), color="C3", lw=1.5, label="best so far")
    ax.axhline(result.threshold, color="C3", lw=0.8, ls=":", label="near-best bound")
    if np.all(y > 0):
        ax.set_yscale("log")
    ax.set(xlabel="trial", ylabel="objective (fitted cells)")
    ax.legend(fontsize=8)
    return fig


# --- SUMMARY.md ---------------------------------------------------------------------------


def fmt(x, digits=4) -> str:
    if x is None or (isinstance(x, float) and not math.isfinite(x)):
        return "n/a"
    return f"{x:.{digits}g}" if isinstance(x, (int, float)) else str(x)


def summary(result: CalibrateResult, figures, storage: str) -> str:
    spec = result.spec
    c = result.counts
    lines = [
        f"# Calibration: {spec.name}",
        "",
        f"Fitted: {describe_cells(spec.fit)}. Held out: {describe_cells(spec.validate)}. "
        f"Targets: {TARGETS[spec.targets]}.",
        "",
        *([f"Note: {spec.note}", ""] if spec.note else []),
        "Objective: the weighted mean over the fitted cells of ln(measured / target)^2 "
        f"(IAE cells weight 1, RMSE cells {spec.rmse_weight:g}); its square root is the "
        "typical relative miss. Controller gains are the paper's (never calibrated).",
        "",
        f"Study `{result.study_name}` in `{storage}`: {c['counted']} counted trials "
        f"({c['complete']} complete, {c['failed']} failed runs, {c['invalid']} refused "
        f"samples not counted; {spec.sampler}, seed {spec.seed}"
        + (
            ", trials on RK5 at one step per control period, every number below from a "
            "faithful re-run"
            if spec.fast_trials
            else ""
        )
        + "). This invocation ran "
        f"{result.ran} trials in {result.wall:.0f} s wall; all trials took "
        f"{c['worker_time']:.0f} s of worker time, {_slice_time(result.slices)}.",
        "",
    ]
    lines += _unknowns_table(result)
    lines += _objectives(result)
    for title, cells in (
        ("Fitted cells", spec.fit),
        ("Held-out cells", spec.validate),
        ("Other cells of the cases run (neither fitted nor held out)", other_cells(result)),
    ):
        if cells:
            lines += _cells_table(result, title, cells)
    lines += _unexplained(result)
    lines += ["## Figures", ""] + [f"![{Path(f).stem}]({f})" for f in figures] + [""]
    lines += [
        "## Inspecting the study",
        "",
        "```python",
        "import optuna",
        f'study = optuna.load_study(study_name="{result.study_name}", storage="{storage}")',
        "print(study.trials_dataframe())",
        "```",
        "",
    ]
    return "\n".join(lines) + "\n"


def _slice_time(slices) -> str:
    if not slices or any("wall" not in p for p in slices):  # made before times were kept
        return f"the {len(slices)} slice points (their time not recorded)"
    return f"the {len(slices)} slice points {sum(p['wall'] for p in slices):.0f} s"


def _unknowns_table(result) -> list[str]:
    spec = result.spec
    lines = [
        "## Identified values",
        "",
        f"The identified values are those of {result.best_from}. Spread: the range of each "
        f"value over the {result.near_points} points ({len(result.near)} trials, the rest "
        f"slice points) within the near-best bound sqrt(objective) <= sqrt(best) + "
        f"{spec.near_best:g} (objective <= {result.threshold:.4g}; cells on average at most "
        f"{spec.near_best:.0%} further from their targets than at the best), as far as the "
        "search visited them. Slice ends: the objective along the unknown alone, the others at "
        "the values the last slices went through, at the two ends of its range.",
        "",
        "| unknown | searched | base model | identified | spread | says | slice at low end "
        "| at high end |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for u in result.unknowns:
        ends = slice_ends(result, u.unknown.path)
        lines.append(
            f"| `{u.unknown.path}` | [{fmt(u.unknown.low)}, {fmt(u.unknown.high)}]"
            f"{' log' if u.unknown.log else ''} | "
            f"{fmt(u.base) if u.base is not None else 'none'} | {fmt(u.best)} | "
            f"[{fmt(u.low)}, {fmt(u.high)}] | {u.status} | {fmt(ends[0])} | "
            f"{fmt(ends[1])} |"
        )
    if spec.fixed:
        lines += [
            "",
            "Fixed in every trial and in the result: "
            + ", ".join(f"`{k}` = {v!r}" for k, v in spec.fixed.items())
            + ".",
        ]
    return lines + [""]


def slice_ends(result, path: str):
    """The last slice's objective at the low and the high end of the unknown's range."""
    last = max((p["pass"] for p in result.slices), default=0)
    cut = sorted(
        (p["value"], p["objective"])
        for p in result.slices
        if p["unknown"] == path and p["pass"] == last
    )
    return (cut[0][1], cut[-1][1]) if len(cut) >= 2 else (None, None)


def _objectives(result) -> list[str]:
    spec = result.spec
    lines = [
        "## Objective, base model and calibrated (faithful runs)",
        "",
        "| cells | objective before | after | RMS log ratio before | after | within "
        f"{BAND[0]:g}-{BAND[1]:g}x before | after |",
        "|---|---|---|---|---|---|---|",
    ]
    for name, cells in (("fitted", spec.fit), ("held out", spec.validate)):
        if not cells:
            continue
        b, a = result.objective("before", cells), result.objective("after", cells)
        lines.append(
            f"| {name} ({len(cells)}) | {fmt(b)} | {fmt(a)} | {fmt(rms_log(b), 3)} | "
            f"{fmt(rms_log(a), 3)} | {within(cells, result.faithful.get('before'))} | "
            f"{within(cells, result.faithful.get('after'))} |"
        )
    for label, error in result.failures.items():
        lines.append(f"\nThe {label} run failed: {error}")
    return lines + [
        "",
        "Before: the cases as they are (plain `fara-drake reproduce`); after: "
        "with the identified values and the fixed settings.",
        "",
    ]


def _cells_table(result, title, cells) -> list[str]:
    before, after = result.faithful.get("before"), result.faithful.get("after")
    lines = [
        f"## {title}",
        "",
        "| cell | target | before | ratio | after | ratio |",
        "|---|---|---|---|---|---|",
    ]
    for c in cells:
        b = cell_value(c, before) if before else None
        a = cell_value(c, after) if after else None
        flag = "" if a is None or BAND[0] <= a / c.target <= BAND[1] else " **out**"
        lines.append(
            f"| {c.key} | {c.target:.4e} | {fmt(b)} | {fmt(ratio(c, before), 3)} | "
            f"{fmt(a)} | {fmt(ratio(c, after), 3)}{flag} |"
        )
    return lines + [""]


def _unexplained(result) -> list[str]:
    spec = result.spec
    after = result.faithful.get("after")
    lines = ["## What stays unexplained", ""]
    if after is None:
        return lines + [
            f"The calibrated model's faithful run failed: {result.failures.get('after')}",
            "",
        ]
    for kind, cells in (("fitted", spec.fit), ("held-out", spec.validate)):
        out = [c for c in cells if not BAND[0] <= ratio(c, after) <= BAND[1]]
        if out:
            lines.append(
                f"- {len(out)} of {len(cells)} {kind} cells stay outside "
                f"{BAND[0]:g}-{BAND[1]:g}x: "
                + ", ".join(f"{c.key} {ratio(c, after):.3f}x" for c in out)
                + "."
            )
        elif cells:
            lines.append(f"- Every {kind} cell is within {BAND[0]:g}-{BAND[1]:g}x.")
    held_b, held_a = (result.objective(label, spec.validate) for label in ("before", "after"))
    if held_b is not None and held_a is not None and held_a > held_b:
        lines.append(
            f"- The held-out objective got worse ({held_b:.4g} -> {held_a:.4g}): the "
            f"identified values explain the fitted cells better than they carry over."
        )
    for u in result.unknowns:
        if u.status != "identified":
            lines.append(
                f"- `{u.unknown.path}`: {u.status} by these cells (spread "
                f"[{fmt(u.low)}, {fmt(u.high)}] in [{fmt(u.unknown.low)}, "
                f"{fmt(u.unknown.high)}])."
            )
    if result.near_points < 3:
        lines.append(
            f"- Only {result.near_points} point(s) near the best: the spread is not "
            f"resolved by the sampled trials; run more trials."
        )
    if result.best_from != f"trial {result.best_trial}":
        lines.append(
            f"- A slice point beat every trial ({result.best_from}): the search had "
            f"not converged; more trials may find better values still."
        )
    return lines + [""]
