"""`fara-drake tune`'s SUMMARY.md: the trials, the ranking of the methods, the gains and
the metrics of the faithful re-runs, every number from the tuning just run."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from ...output.markdown import table
from .constraint_report import constraint_section, failing_cell, fails
from .run import TuneResult


def summary(result: TuneResult, figures, storage: str) -> str:
    spec = result.spec
    lines = _intro(result, storage)
    lines += _trials_table(result)
    if spec.torque_constraint:
        lines += constraint_section(result)
    lines += _answer(result)
    lines += _gains(result)
    for kind, scenarios in (("train", spec.train), ("validate", spec.validate)):
        for s in scenarios:
            lines += _metrics_table(result, kind, s.name)
    lines += _figures_section(spec, figures)
    lines += [
        "## Inspecting the studies",
        "",
        "```python",
        "import optuna",
        f'study = optuna.load_study(study_name="{spec.name}-A5", storage="{storage}")',
        "print(study.trials_dataframe())",
        "```",
        "",
        "Trial attributes: `overrides` (the gains run), `failure` (why a run failed), "
        "`invalid` (a sample that broke a parameter rule; not counted), `table1`.",
        "",
    ]
    return "\n".join(lines) + "\n"


def _intro(result, storage: str) -> list[str]:
    spec = result.spec
    train = ", ".join(s.name for s in spec.train)
    validate = ", ".join(s.name for s in spec.validate) or "none"
    return [
        f"# Tuning: {spec.name}",
        "",
        f"{len(spec.methods)} methods, {_budget(result)} counted trials each "
        f"({spec.sampler}, seed {spec.seed}, pruner {spec.pruner}); objectives "
        f"{', '.join(spec.objectives)}, each the sum over joints, averaged over the train "
        f"scenarios; train {train}, validate (held out) {validate}; horizon "
        + (f"{spec.duration:g} s." if spec.duration else "each scenario's own.")
        + (
            f" Every train and validate run has the {spec.preset} preset's actuators and sensors."
            if spec.preset
            else ""
        )
        + (
            " The torque limit is a constraint (`torque_constraint`): see below."
            if spec.torque_constraint
            else ""
        ),
        "",
        (
            "Trials ran on RK5 at one fixed step per control period (`fast_trials`); every "
            "number below comes from a faithful re-run on each scenario's own integrator."
            if spec.fast_trials
            else "Trials ran on each scenario's own integrator."
        ),
        "",
        f"Storage `{storage}` (studies `{spec.name}-<method>`). This invocation "
        f"ran {result.ran} trials in {result.wall:.1f} s; all trials so far took "
        f"{sum(r.counts['worker_time'] for r in result.methods.values()):.0f} s of "
        f"worker time.",
        "",
    ]


def _figures_section(spec, figures) -> list[str]:
    return (
        [
            "## Figures",
            "",
            "The figures show the trials' own values"
            + (" (at the trials' cheaper integration setting)." if spec.fast_trials else ".")
            + (
                " Pareto fronts: one per method, Table 1 starred, the chosen point ringed."
                if spec.multi
                else " One objective: no Pareto front; the history shows the search."
            ),
            "",
        ]
        + [f"![{Path(f).stem}]({f})" for f in figures]
        + [""]
    )


def _budget(result) -> str:
    counts = {r.counts["counted"] for r in result.methods.values()}
    return "/".join(str(c) for c in sorted(counts))


def _trials_table(result) -> list[str]:
    rows = []
    for m, r in result.methods.items():
        c = r.counts
        chosen = (
            f"trial {r.chosen_trial}"
            if r.improved
            else "Table 1 (no trial beat it)"
            if r.chosen_trial is not None
            else "none"
        )
        counts = [c[k] for k in ("counted", "complete", "pruned", "failed", "invalid")]
        rows.append([m, *map(str, counts), chosen])
    head = ["method", "counted", "complete", "pruned", "failed runs"]
    head += ["invalid samples (not counted)", "chosen"]
    return ["## Trials", ""] + table(head, rows) + [""]


def _answer(result) -> list[str]:
    spec = result.spec
    kind = "validate" if spec.validate else "train"
    rows = [
        (m, _objectives(r, kind, "tuned"), _objectives(r, kind, "table1"))
        for m, r in result.methods.items()
    ]
    ranked = sorted(rows, key=lambda row: _key(row[1]))
    base_rank = _ranks({m: base for m, _, base in rows})
    train_rank = _ranks({m: _objectives(r, "train", "tuned") for m, r in result.methods.items()})
    lines = _answer_head(spec)
    for i, (m, tuned, base) in enumerate(ranked):
        r = result.methods[m]
        lines.append(
            f"| {i + 1} | {m} | "
            + _cells(r, kind, "tuned", tuned, spec)
            + " | "
            + _cells(r, kind, "table1", base, spec)
            + f" | {base_rank[m]} |"
            + (f" {train_rank[m]} |" if spec.validate else "")
        )
    if spec.validate:
        lines += _carry_over(result)
    return lines + [""]


def _answer_head(spec) -> list[str]:
    where = ", ".join(s.name for s in (spec.validate or spec.train))
    return [
        f"## The answer: ranking on {'the held-out' if spec.validate else 'the train'} "
        f"scenario{'s' if ',' in where else ''} {where}",
        "",
        f"Every method had the same budget; ranked by {spec.objectives[0]} with the chosen "
        f"gains, beside the rank the same methods get with Table 1's gains"
        + (" and the tuned gains' rank on train" if spec.validate else "")
        + ". Tuned gains that fail on a scenario (diverge, or exceed the torque limit) "
        "rank last"
        + (
            "; gains that break the torque constraint show their measured objectives in brackets"
            if spec.torque_constraint
            else ""
        )
        + ".",
        "",
        "| rank | method | "
        + " | ".join(f"{o} tuned" for o in spec.objectives)
        + " | "
        + " | ".join(f"{o} Table 1" for o in spec.objectives)
        + " | rank with Table 1 |"
        + (" rank on train, tuned |" if spec.validate else ""),
        "|---" * (3 + 2 * len(spec.objectives) + bool(spec.validate)) + "|",
    ]


def _carry_over(result) -> list[str]:
    """Tuned / Table 1 per objective, on train and held out."""
    spec = result.spec
    lines = [
        "",
        "Carry-over to the held-out scenarios: tuned / Table 1 per objective, on "
        "train and held out (below 1: better than Table 1).",
        "",
        "| method | " + " | ".join(f"{o} train | {o} held out" for o in spec.objectives) + " |",
        "|---" * (1 + 2 * len(spec.objectives)) + "|",
    ]
    for m, r in result.methods.items():
        cells = []
        for i in range(len(spec.objectives)):
            cells += [_ratio(r, "train", i), _ratio(r, "validate", i)]
        lines.append(f"| {m} | " + " | ".join(cells) + " |")
    return lines


def _ranks(values: dict) -> dict:
    order = sorted(values, key=lambda m: _key(values[m]))
    return {
        m: (i + 1 if values[m] is not None else f"{i + 1} (failed)") for i, m in enumerate(order)
    }


def _cells(r, kind, label, values, spec) -> str:
    if values is not None:
        return " | ".join(_fmt(x) for x in values)
    runs = (r.train if kind == "train" else r.validate).get(label, {})
    why = runs.get("failed") if isinstance(runs, dict) else None
    text = failing_cell(r, kind, label)
    if text is not None:  # it ran: its measured objectives, in brackets
        measured = (r.train_objective if kind == "train" else r.validate_objective)[label]
        return " | ".join(
            f"{text}; ({_fmt(x)})" if i == 0 else f"({_fmt(x)})" for i, x in enumerate(measured)
        )
    text = f"failed: {why.split(':')[0]}" if why else "n/a"
    return " | ".join([text] + ["n/a"] * (len(spec.objectives) - 1))


def _objectives(r, kind, label):
    """The faithful objectives there, or None where the gains failed (or broke the
    torque constraint)."""
    if fails(r, kind, label):
        return None
    return (r.train_objective if kind == "train" else r.validate_objective).get(label)


def _key(values):
    return values[0] if values is not None else math.inf


def _ratio(r, kind, i) -> str:
    tuned, base = _objectives(r, kind, "tuned"), _objectives(r, kind, "table1")
    if tuned is None and base is not None:
        return "failed"
    if tuned is None or base is None or not base[i]:
        return "n/a"
    return f"{tuned[i] / base[i]:.3g}"


def _gains(result) -> list[str]:
    lines = ["## Gains: Table 1 beside the tuned ones", ""]
    for m, r in result.methods.items():
        ranges = {d.name: d for d in r.space.dimensions}
        lines += [
            f"### {m}" + ("" if r.improved else " (Table 1 kept)"),
            "",
            "| parameter | Table 1 | tuned | searched |",
            "|---|---|---|---|",
        ]
        for key, value in r.table1.items():
            searched = _searched(key, value, ranges, r.space.fixed)
            lines.append(
                f"| {key} | {_show(value)} | {_show(r.chosen.get(key, value))} | {searched} |"
            )
        lines.append("")
    return lines


def _searched(key, value, ranges, fixed) -> str:
    names = [key] if not isinstance(value, list) else [f"{key}[{i}]" for i in range(len(value))]
    parts = []
    for name in names:
        d = ranges.get(name)
        if d is not None:
            parts.append(f"[{d.low:.3g}, {d.high:.3g}]{' log' if d.log else ''}")
        elif name in fixed or key in fixed:
            parts.append("fixed")
        else:
            parts.append("not tuned")
    return "; ".join(dict.fromkeys(parts)) if len(set(parts)) == 1 else "; ".join(parts)


def _show(value) -> str:
    if isinstance(value, (list, tuple)):
        return "(" + ", ".join(f"{float(v):.4g}" for v in value) + ")"
    return f"{float(value):.4g}"


def _fmt(x) -> str:
    return "n/a" if x is None or not np.isfinite(x) else f"{x:.4g}"


def _metrics_table(result, kind, name) -> list[str]:
    keys = ("rmse", "iae", "chattering", "convergence_time", "max_abs_torque")
    lines = [
        f"## Metrics on {name} ({'train' if kind == 'train' else 'held out'}), faithful",
        "",
        "Per joint (1 / 2 / 3 ...); the objectives are the sums.",
        "",
        "| method | gains | " + " | ".join(keys) + " |",
        "|---|---|" + "---|" * len(keys),
    ]
    for m, r in result.methods.items():
        runs = r.train if kind == "train" else r.validate
        for label in ("table1", "tuned"):
            if label == "tuned" and not r.improved:
                continue
            metrics = runs.get(label, {}).get(name)
            gains = "Table 1" if label == "table1" else "tuned"
            if not isinstance(metrics, dict):
                why = runs.get(label, {}).get("failed", "not run")
                lines.append(f"| {m} | {gains} | " + f"failed: {why} |" + " |" * (len(keys) - 1))
                continue
            lines.append(
                f"| {m} | {gains} | "
                + " | ".join(" / ".join(_fmt(x) for x in metrics[k]) for k in keys)
                + " |"
            )
    return lines + [""]
