"""The objective along each unknown through the best point, on the trials' integration
(calibrate/run.py's docstring, "Slices")."""

from __future__ import annotations

import math

import numpy as np

from ..trials import run_all
from .spec import Unknown
from .spread import finite, near_best
from .trial import Task, evaluate


def slice_grid(unknown: Unknown, points: int) -> list[float]:
    """`points` values evenly spread over the range on the unknown's scale, ends included."""
    if points < 2:
        return []
    if unknown.log:
        return [float(x) for x in np.geomspace(unknown.low, unknown.high, points)]
    return [float(x) for x in np.linspace(unknown.low, unknown.high, points)]


def run_slices(state, done, pool, report=lambda event: None) -> list:
    """The objective along each unknown through the best point (the others at its values),
    on the trials' integration: the grid, then `slice_refine` bisections of each side's
    crossing of the near-best bound; again through a slice point that beat it, up to
    `slice_passes` passes. Each point is {"pass", "unknown", "value", "objective" (None:
    failed), "params"}. Kept in the study, so a resume with the same best trial does not
    run them again."""
    spec, study = state.spec, state.study
    number, value, center = min(done, key=lambda row: row[1])
    key = {
        "trial": number,
        "points": spec.slice_points,
        "refine": spec.slice_refine,
        "passes": spec.slice_passes,
    }
    stored = study.user_attrs.get("slices")
    if stored and all(stored.get(k) == v for k, v in key.items()):
        return stored["values"]
    out = []
    for k in range(1, spec.slice_passes + 1 if spec.slice_points else 1):
        out += _slice_pass(state, pool, k, center, value, report)
        top = min(
            (p for p in out if finite(p["objective"])), key=lambda p: p["objective"], default=None
        )
        if top is None or top["objective"] >= value:
            break
        center, value = top["params"], top["objective"]
    study.set_user_attr("slices", {**key, "values": out})
    return out


def _slice_pass(state, pool, k: int, center: dict, value: float, report) -> list:
    """Pass `k` through `center` (objective `value`): the grid, then the refinements."""
    spec = state.spec

    def run(points):
        return _run_points(state, pool, k, center, points, report)

    out = run([(u, x) for u in spec.unknowns for x in slice_grid(u, spec.slice_points)])
    for _ in range(spec.slice_refine):
        low = min([value, *(p["objective"] for p in out if finite(p["objective"]))])
        bound, _ = near_best([(None, low, None)], spec.near_best)
        cut = [(p["unknown"], p["value"], p["objective"]) for p in out]
        middles = [
            (u, mid)
            for u in spec.unknowns
            for mid in crossings(u, center[u.path], value, cut, bound)
        ]
        if not middles:
            break
        out += run(middles)
    return out


def _run_points(state, pool, k: int, center: dict, points, report) -> list:
    """The slice points [(unknown, value)] of pass `k`, each reported as it ends."""
    spec = state.spec

    def each(key, r):
        shown = f"objective {r['values'][0]:.4g}" if r["status"] == "complete" else r["error"][:60]
        report({"kind": "point", "message": f"pass {k}: {key[0]} = {key[1]:.4g}: {shown}"})

    tasks = {
        (u.path, x): Task(
            {**spec.fixed, **center, u.path: x},
            state.scenarios,
            state.methods,
            spec.fit,
            f"slice {u.path} = {x:g}",
        )
        for u, x in points
    }
    return [
        {
            "pass": k,
            "unknown": path,
            "value": x,
            "params": {**center, path: x},
            "objective": r["values"][0] if r["status"] == "complete" else None,
            "wall": round(r["wall"], 4),
        }
        for (path, x), r in run_all(pool, evaluate, tasks, each).items()
    ]


def crossings(unknown: Unknown, best: float, best_value: float, points, bound: float):
    """The middles (on the unknown's scale) of the brackets where its slice leaves the
    near-best bound, one per side: between the outermost point within it that is joined
    to the best, and the next one beyond."""
    f = math.log if unknown.log else (lambda x: x)
    g = math.exp if unknown.log else (lambda x: x)
    cut = sorted([(x, v) for path, x, v in points if path == unknown.path] + [(best, best_value)])
    inside = [v is not None and math.isfinite(v) and v <= bound for _, v in cut]
    at = cut.index((best, best_value))
    out = []
    for step in (-1, 1):
        i = at
        while 0 <= i + step < len(cut) and inside[i + step]:
            i += step
        if 0 <= i + step < len(cut):
            out.append(g(0.5 * (f(cut[i][0]) + f(cut[i + step][0]))))
    return out
