"""`fara-drake calibrate`'s SUMMARY.md: the identified values and their spread, the
objective before and after, every cell, and what stays unexplained; every number from the
calibration just run."""

from __future__ import annotations

import math
from pathlib import Path

from ...output.markdown import table
from .cells import BAND, TARGETS, describe_cells, other_cells, ratio, rms_log, within
from .run import CalibrateResult
from .trial import cell_value


def fmt(x, digits=4) -> str:
    if x is None or (isinstance(x, float) and not math.isfinite(x)):
        return "n/a"
    return f"{x:.{digits}g}" if isinstance(x, (int, float)) else str(x)


def summary(result: CalibrateResult, figures, storage: str) -> str:
    spec = result.spec
    lines = _intro(result, storage)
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


def _intro(result: CalibrateResult, storage: str) -> list[str]:
    spec = result.spec
    c = result.counts
    return [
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
    rows = []
    for c in cells:
        b = cell_value(c, before) if before else None
        a = cell_value(c, after) if after else None
        flag = "" if a is None or BAND[0] <= a / c.target <= BAND[1] else " **out**"
        rows.append(
            [c.key, f"{c.target:.4e}", fmt(b), fmt(ratio(c, before), 3), fmt(a)]
            + [fmt(ratio(c, after), 3) + flag]
        )
    head = ["cell", "target", "before", "ratio", "after", "ratio"]
    return [f"## {title}", ""] + table(head, rows) + [""]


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
    return lines + _doubts(result) + [""]


def _doubts(result) -> list[str]:
    """What says the identified values may not be the whole story."""
    lines = []
    held_b, held_a = (
        result.objective(label, result.spec.validate) for label in ("before", "after")
    )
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
    return lines
