"""`fara-drake calibrate`'s files: DIR/calibrated.toml (the identified values as scenario
overrides), DIR/SUMMARY.md, its numbers in DIR/summary.json and DIR/figures/*.png, all
computed from the calibration just run."""

from __future__ import annotations

import json
from pathlib import Path

from ...output.plotting import save
from ...output.results import atomic_write_text, json_safe
from ...runtime.progress import hide_password
from ...sim.preflight import Cost, run_cost
from ..tune.trial import fast
from .cells import TARGETS, describe_cells, other_cells, ratio
from .figures import history_figure, ratio_figure, unknowns_figure
from .model import model_toml
from .run import CalibrateResult
from .spec import CalibrateSpec
from .summary import summary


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


# --- summary.json -------------------------------------------------------------------------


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
        "unknowns": _unknowns_record(result),
        "objective": {
            kind: {label: result.objective(label, cells[kind]) for label in ("before", "after")}
            for kind in ("fit", "validate")
        },
        "cells": {kind: _cells_record(result, cs) for kind, cs in cells.items()},
        "counts": result.counts,
        "trials_run": result.ran,
        "wall": result.wall,
        "failures": result.failures,
    }


def _unknowns_record(result: CalibrateResult) -> dict:
    return {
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
    }


def _cells_record(result: CalibrateResult, cells) -> list[dict]:
    return [
        {
            "cell": c.key,
            "target": c.target,
            "weight": c.weight,
            "before": ratio(c, result.faithful.get("before")),
            "after": ratio(c, result.faithful.get("after")),
        }
        for c in cells
    ]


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
