"""Plots of a sweep's table: each metric against each axis, per method, and box plots of
the metrics over the random samples. The largest value over the joints is plotted."""

from __future__ import annotations

import numpy as np

from ..output.plotting import COLORS, save, styled, subplots

PLOTTED = (
    ("rmse", "RMSE (rad)"),
    ("convergence_time", "convergence time (s)"),
    ("chattering", "chattering (N m)"),
)


def worst(rows, key):
    """Per row, the largest metric over the joints; NaN where the run failed or, for the
    convergence time, where any joint never converged (stored as null / empty)."""
    out = []
    for r in rows:
        values = [r[k] for k in r if k.startswith(key) and k[len(key) :].isdigit()]
        values = [v if isinstance(v, (int, float)) else np.nan for v in values]
        ok = values and r.get("status") == "ok"
        out.append(float(np.max(values)) if ok else np.nan)
    return np.array(out, dtype=float)


def scalar(value) -> float:
    """An axis value as a number (a one-element list, such as a torque limit, too)."""
    if isinstance(value, (list, tuple)):
        return float(value[0]) if value else np.nan
    return float(value)


@styled
def write_plots(spec, rows, folder) -> list[str]:
    """PNG files under folder/plots; returns their paths relative to folder."""
    made = []
    for axis in spec.axes:
        try:
            x = np.array([scalar(r.get(axis.name, np.nan)) for r in rows], dtype=float)
        except (TypeError, ValueError):
            continue  # a non-numeric axis (an integrator's name, say) has no x scale
        name = f"plots/{_slug(axis.name)}.png"
        save(_against_axis(spec, rows, axis, x), folder / name)
        made.append(name)
    if any(a.random for a in spec.axes):
        save(_boxes(spec, rows), folder / "plots/boxes.png")
        made.append("plots/boxes.png")
    return made


def _against_axis(spec, rows, axis, x):
    """Each metric against the axis's values `x`, a line (or dots, if random) per method."""
    fig, axes = subplots(1, len(PLOTTED), figsize=(5 * len(PLOTTED), 4))
    for ax, (key, label) in zip(axes, PLOTTED):
        y = worst(rows, key)
        for method in spec.methods:
            mask = np.array([r["method"] == method for r in rows])
            order = np.argsort(x[mask])
            style = "o" if axis.random else "o-"
            ax.plot(
                x[mask][order],
                y[mask][order],
                style,
                ms=3,
                color=COLORS.get(method),
                label=method,
            )
        ax.set(xlabel=axis.name, ylabel=f"max over joints: {label}")
        if key != "convergence_time":
            ax.set_yscale("log")
    axes[0].legend()
    fig.suptitle(f"{spec.name}: metrics against {axis.name}")
    return fig


def _boxes(spec, rows):
    """Box plots of each metric per method over the random samples."""
    fig, axes = subplots(1, len(PLOTTED), figsize=(5 * len(PLOTTED), 4))
    for ax, (key, label) in zip(axes, PLOTTED):
        y = worst(rows, key)
        data = [y[[r["method"] == m for r in rows]] for m in spec.methods]
        ax.boxplot([d[np.isfinite(d)] for d in data], tick_labels=list(spec.methods))
        ax.set(ylabel=f"max over joints: {label}")
        if key != "convergence_time":
            ax.set_yscale("log")
    fig.suptitle(f"{spec.name}: over {spec.samples} random samples")
    return fig


def _slug(text: str) -> str:
    return "".join(c if c.isalnum() else "_" for c in text).strip("_")
