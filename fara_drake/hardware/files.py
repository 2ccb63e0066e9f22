"""A session's folder: metrics.json (as `run` writes it, plus `timing`), timeseries.csv
(the run's columns plus the wall clock and the timing of each sample) and timing.png.
The folder is replaced as a whole (fara_drake/output/results.py), so a session that fails
before it is written leaves nothing half written."""

from __future__ import annotations

import json

import numpy as np

from ..output.plotting import png_bytes, subplots
from ..output.results import metrics_record, replace_folder, timeseries_csv

SESSION_FILES = ("metrics.json", "timeseries.csv", "timing.png")


def session_csv(trajectory, columns: dict) -> str:
    """timeseries.csv of `run` (t, q, v, qd, tau[, tau_applied]) with `columns` ({name:
    one value per row}) after them."""
    lines = timeseries_csv(trajectory).rstrip("\n").split("\n")
    extra = np.column_stack([np.asarray(v, dtype=float) for v in columns.values()])
    rows = [lines[0] + "," + ",".join(columns)]
    rows += [
        line + "," + ",".join(f"{x:.15g}" for x in values)
        for line, values in zip(lines[1:], extra.tolist())
    ]
    return "\n".join(rows) + "\n"


def write_session(out, trajectory, metrics, extra: dict, columns: dict, figure) -> dict:
    """Writes the session's folder; `metrics` may be None (a session stopped before the
    RMSE window), and then metrics.json holds no tracking metrics."""
    if metrics is not None:
        record = metrics_record(trajectory, metrics, extra)
    else:
        from ..output.results import json_safe

        scenario = trajectory.scenario
        record = json_safe(
            {
                "case": scenario.name,
                "controller": trajectory.controller,
                "duration": scenario.duration,
                "control_period": scenario.control_period,
                **extra,
            }
        )
    replace_folder(
        out,
        {
            "metrics.json": (json.dumps(record, indent=2) + "\n").encode(),
            "timeseries.csv": session_csv(trajectory, columns).encode(),
            "timing.png": png_bytes(figure),
        },
    )
    return record


def timing_figure(title: str, panels: dict, budget_ms: float):
    """Histograms of timing samples ({label: values in ms}), the control period marked."""
    fig, axes = subplots(1, len(panels), figsize=(4.0 * len(panels), 3.2), squeeze=False)
    for ax, (label, values) in zip(axes[0], panels.items()):
        x = np.asarray(values, dtype=float)
        x = x[np.isfinite(x)]
        if x.size:
            ax.hist(x, bins=60, color="#1f77b4")
            ax.set_yscale("log")
        ax.axvline(budget_ms, color="#d62728", lw=1, label=f"period {budget_ms:g} ms")
        ax.set_xlabel(f"{label} (ms)")
        ax.set_ylabel("samples")
        ax.legend()
    fig.suptitle(title)
    return fig
