"""`fara-drake calibrate`'s figures: every cell's ratio before and after, the objective
against each unknown, and the optimisation history."""

from __future__ import annotations

import math

import numpy as np
from matplotlib.ticker import FuncFormatter, NullFormatter

from ...output.plotting import COLORS, subplots
from .cells import BAND, describe_cells, other_cells, ratio
from .run import CalibrateResult

PLAIN = FuncFormatter(lambda y, _: f"{y:g}")
RATIO_TICKS = (0.2, 0.3, 0.5, 0.7, 0.8, 0.9, 1.0, 1.1, 1.25, 1.5, 2.0, 3.0, 5.0)
SOME = FuncFormatter(lambda y, _: f"{y:g}" if f"{y:.1e}"[0] in "25" else "")  # minor ticks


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
        _ratio_bars(ax, result, cells)
        ax.set_title(title, fontsize=9)
    fig.suptitle(f"Calibration {spec.name}: cells before (grey) and after (method colours)")
    return fig


def _ratio_bars(ax, result: CalibrateResult, cells) -> None:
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
    ax.legend(fontsize=7, loc="upper left")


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
        _slice_lines(ax, result, path, trial[path])
        ax.plot(u.best, result.best_objective, "k*", ms=12, label="identified")
        _unknown_axis(ax, result, u, ys)
    for ax in axes.ravel()[k:]:
        ax.set_visible(False)
    axes[0, 0].legend(fontsize=7)
    fig.suptitle(
        f"Objective against each unknown ({len(done)} trials, the slices through the best "
        f"one; shaded: the spread; dotted: the near-best bound)",
        fontsize=10,
    )
    return fig


def _slice_lines(ax, result: CalibrateResult, path: str, at_trial: float) -> None:
    """Each pass's slice along `path`; the first one through the best trial's value."""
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
            cut = sorted(cut + [(at_trial, result.trial_objective)])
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


def _unknown_axis(ax, result: CalibrateResult, u, ys) -> None:
    """The base model's value, the near-best bound, the scales, limits and labels."""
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
    ax.set(xlabel=u.unknown.path, ylabel="objective")
    ax.set_title(u.status, fontsize=9)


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
