"""`fara-drake tune`'s figures: the Pareto front of each method and the optimisation
history, from the trials' own values."""

from __future__ import annotations

from pathlib import Path

import numpy as np
from matplotlib.figure import Figure

from ...output.plotting import COLORS, save
from .run import TuneResult, TuneSpec


def _color(method: str, methods) -> str:
    return COLORS.get(method, f"C{list(methods).index(method) % 10}")


def save_figure(fig: Figure, path: Path, out: Path) -> str:
    save(fig, path)
    return str(path.relative_to(out))


def pareto_figure(spec: TuneSpec, r) -> Figure:
    """Objective 1 against objective 2 of every completed trial, the Pareto front, Table 1
    and the chosen point (trial values, i.e. at the trials' integration setting)."""
    fig = Figure(figsize=(6.5, 4.8), layout="constrained")
    ax = fig.subplots()
    done = {n: v for n, kind, v, _ in r.trials if kind == "complete"}
    _trials_and_front(ax, r, done, _color(r.method, spec.methods))
    if r.table1_trial in done:
        ax.plot(*done[r.table1_trial][:2], "k*", ms=14, label="Table 1")
    if r.improved and r.chosen_trial in done:
        ax.plot(
            *done[r.chosen_trial][:2],
            "o",
            ms=12,
            mfc="none",
            mec="k",
            mew=1.5,
            label=f"chosen (trial {r.chosen_trial})",
        )
    _log_axes(ax, done)
    ax.set(
        xlabel=f"{spec.objectives[0]} (sum over joints)",
        ylabel=f"{spec.objectives[1]} (sum over joints)",
        title=f"{r.method}: {len(done)} completed trials on "
        f"{', '.join(s.name for s in spec.train)}",
    )
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=8)
    return fig


def _trials_and_front(ax, r, done: dict, color) -> None:
    """The infeasible trials crossed, the feasible ones grey, the Pareto front joined."""
    bad = {n: v for n, v in done.items() if not r.feasible(n)}
    if bad:
        xy = np.array(list(bad.values()))[:, :2]
        ax.scatter(
            xy[:, 0],
            xy[:, 1],
            s=12,
            marker="x",
            color="tab:red",
            lw=0.8,
            label=f"infeasible: command beyond the limit ({len(bad)})",
        )
    if len(done) > len(bad):
        xy = np.array([v for n, v in done.items() if n not in bad])[:, :2]
        ax.scatter(xy[:, 0], xy[:, 1], s=10, color="0.6", label=f"trials ({len(xy)})")
        front = np.array(sorted(done[n][:2] for n in r.pareto if n in done))
        if len(front):
            ax.plot(front[:, 0], front[:, 1], "o-", ms=4, color=color, label="Pareto front")


def _log_axes(ax, done):
    values = np.array(list(done.values())) if done else np.ones((1, 2))
    if np.all(values[:, 0] > 0):
        ax.set_xscale("log")
    if values.shape[1] > 1 and np.all(values[:, 1] > 0):
        ax.set_yscale("log")


def history_figure(result: TuneResult) -> Figure:
    """Per objective: every trial's value relative to Table 1's, and the best so far."""
    spec = result.spec
    k = len(spec.objectives)
    fig = Figure(figsize=(7.5, 3.2 * k), layout="constrained")
    axes = np.atleast_1d(fig.subplots(k, 1, sharex=True))
    for m, r in result.methods.items():
        base = next((v for n, s, v, _ in r.trials if n == r.table1_trial), None)
        done = [(n, v) for n, kind, v, _ in r.trials if kind == "complete"]
        if base is None or not done:
            continue
        color = _color(m, spec.methods)
        for i, ax in enumerate(axes):
            x = np.arange(len(done))
            y = np.array([v[i] / base[i] if base[i] else np.nan for _, v in done])
            ax.scatter(x, y, s=6, color=color, alpha=0.35)
            ax.plot(x, np.fmin.accumulate(y), color=color, lw=1.5, label=m)
    for i, ax in enumerate(axes):
        ax.axhline(1.0, color="k", lw=0.8, ls="--")
        ax.set_yscale("log")
        ax.set_ylabel(f"{spec.objectives[i]} / Table 1's")
        ax.grid(True, alpha=0.3)
    axes[0].legend(fontsize=8, ncol=len(spec.methods))
    axes[0].set_title(
        "Optimisation history: each completed trial (dots) and the best so far (line)", fontsize=9
    )
    axes[-1].set_xlabel("completed trial")
    return fig
