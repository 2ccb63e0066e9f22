"""`fara-drake tune`'s files: DIR/best/<method>.toml (a scenario with the chosen gains),
DIR/SUMMARY.md, its numbers in DIR/summary.json, and DIR/figures/*.png, all computed from
the tuning just run."""

from __future__ import annotations

import hashlib
import json
import math
import re
from pathlib import Path

import numpy as np
from matplotlib.figure import Figure

from ...config.scenario import PAPER_CASES, apply_overrides, to_toml
from ...output.plotting import COLORS, save
from ...output.results import atomic_write_text, json_safe, safe_name
from ...runtime.progress import hide_password
from .constraint_report import constraint_section, failing_cell, fails, trial_records
from .run import TuneResult, TuneSpec, load_spec, run_tune


def tune_command(
    spec_path,
    out=None,
    trials=None,
    jobs=1,
    scheduler=None,
    storage=None,
    stream=None,
    timeout=None,
) -> Path:
    """Runs a tuning with progress on `stream` and writes its files; returns SUMMARY.md."""
    import optuna

    from ...runtime.progress import StudyProgress

    optuna.logging.set_verbosity(optuna.logging.WARNING)
    spec = load_spec(spec_path)
    out = Path(out or f"results/tune/{spec.name}")

    def header(event):
        return (
            f"{len(spec.methods)} methods x {event['total'] // len(spec.methods)} "
            f"trials, {event['done']} already done"
        )

    def describe(event):
        values = ", ".join(f"{k}={v:.4g}" for k, v in zip(spec.objectives, event["values"] or []))
        why = event["error"][:80] if event["status"] != "complete" else values
        return f"{event['method']} #{event['number']} {event['status']} {why}"

    progress = StudyProgress(f"tune {spec.name}", header, describe, stream, scheduler)
    result = run_tune(spec, out, trials, jobs, scheduler, storage, progress, timeout)
    progress.close()
    return write_outputs(result, out)


def write_outputs(result: TuneResult, out) -> Path:
    out = Path(out)
    spec = result.spec
    for m, r in result.methods.items():
        if r.chosen_trial is not None:
            atomic_write_text(best_file(out, m), best_toml(spec, r))
    figures = []
    if spec.multi:
        for m, r in result.methods.items():
            figure = out / "figures" / f"pareto_{method_file_name(m)}.png"
            figures.append(_save(pareto_figure(spec, r), figure, out))
    figures.append(_save(history_figure(result), out / "figures" / "history.png", out))
    atomic_write_text(
        out / "summary.json", json.dumps(json_safe(_record(result)), indent=1) + "\n"
    )
    # The storage as the user would type it from here (the default one is absolute).
    shown = hide_password(result.storage).replace(str(out.resolve()), str(out))
    return atomic_write_text(out / "SUMMARY.md", summary(result, figures, shown))


def _record(result: TuneResult) -> dict:
    """SUMMARY.md's numbers as data."""
    spec = result.spec
    return {
        "name": spec.name,
        "objectives": list(spec.objectives),
        "train": [s.name for s in spec.train],
        "validate": [s.name for s in spec.validate],
        "duration": spec.duration,
        "wall": result.wall,
        "trials_run": result.ran,
        "preset": spec.preset,
        "torque_constraint": spec.torque_constraint,
        "methods": {
            m: {
                "counts": r.counts,
                "table1_trial": r.table1_trial,
                "chosen_trial": r.chosen_trial,
                "improved": r.improved,
                "table1": r.table1,
                "chosen": r.chosen,
                "candidates": r.candidates,
                "train_objective": r.train_objective,
                "validate_objective": r.validate_objective,
                "train": r.train,
                "validate": r.validate,
                "train_constraint": r.train_constraint,
                "validate_constraint": r.validate_constraint,
                "trials": trial_records(r),
            }
            for m, r in result.methods.items()
        },
    }


# --- best/<method>.toml -----------------------------------------------------------------


def best_toml(spec: TuneSpec, r) -> str:
    """A scenario file `fara-drake run --case FILE --controller METHOD` accepts: the first
    train scenario (as `base = "<case>"` for a paper case) with the chosen gains."""
    scenario = spec.train[0]
    source = spec.sources[scenario.name]
    objective = ", ".join(
        f"{k} = {v:.6g}" for k, v in zip(spec.objectives, r.train_objective.get("tuned", []))
    )
    what = (
        f"trial {r.chosen_trial} of study {r.study_name!r}"
        if r.improved
        else "Table 1's gains: no trial beat them"
    )
    head = [
        f"# fara-drake tune, spec {spec.name!r}, method {r.method}: {what}.",
        f"# Faithful objectives on {scenario.name} (sum over joints): {objective}.",
    ]
    params = {k: _toml_number(v) for k, v in r.chosen.items()}
    if source in PAPER_CASES and not spec.preset:  # a preset's tables: the whole scenario
        lines = head + [
            f"base = {json.dumps(source)}",
            f"name = {json.dumps(f'{scenario.name}-{r.method}-tuned')}",
        ]
        if spec.duration is not None:
            lines.append(f"duration = {float(spec.duration)!r}")
        lines += ["", f"[params.{toml_key(r.method)}]"] + [
            f"{toml_key(k)} = {v}" for k, v in params.items()
        ]
        return "\n".join(lines) + "\n"
    tuned = apply_overrides(scenario, {f'params."{r.method}".{k}': v for k, v in r.chosen.items()})
    return "\n".join(head) + "\n" + to_toml(tuned)


def best_file(out, method: str) -> Path:
    """DIR/best/<method>.toml, the method's name made one file name inside best/: a
    plugin's `/abs/ctl.py:make` is `ctl.py_make-<hash of the whole name>.toml`."""
    return Path(out) / "best" / f"{method_file_name(method)}.toml"


def method_file_name(method: str) -> str:
    """A method's name as one file name (results.safe_name); a plugin named by a path
    keeps its file and factory, and a hash of the whole name tells two such apart."""
    module, sep, factory = method.rpartition(":")
    if not (sep and module.endswith(".py")):
        return safe_name(method)
    digest = hashlib.sha1(method.encode()).hexdigest()[:8]
    return safe_name(f"{Path(module).name}:{factory}"[:60] + f"-{digest}")


def toml_key(key: str) -> str:
    """A TOML key: bare if TOML allows it bare, else a quoted string (JSON's escapes are
    TOML's)."""
    return key if re.fullmatch(r"[A-Za-z0-9_-]+", key) else json.dumps(key)


def _toml_number(value) -> str:
    if isinstance(value, (list, tuple)):
        return "[" + ", ".join(repr(float(v)) for v in value) + "]"
    return repr(float(value))


# --- figures ----------------------------------------------------------------------------


def _color(method: str, methods) -> str:
    return COLORS.get(method, f"C{list(methods).index(method) % 10}")


def _save(fig: Figure, path: Path, out: Path) -> str:
    save(fig, path)
    return str(path.relative_to(out))


def pareto_figure(spec: TuneSpec, r) -> Figure:
    """Objective 1 against objective 2 of every completed trial, the Pareto front, Table 1
    and the chosen point (trial values, i.e. at the trials' integration setting)."""
    fig = Figure(figsize=(6.5, 4.8), layout="constrained")
    ax = fig.subplots()
    done = {n: v for n, kind, v, _ in r.trials if kind == "complete"}
    color = _color(r.method, spec.methods)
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


# --- SUMMARY.md -------------------------------------------------------------------------


def summary(result: TuneResult, figures, storage: str) -> str:
    spec = result.spec
    train = ", ".join(s.name for s in spec.train)
    validate = ", ".join(s.name for s in spec.validate) or "none"
    lines = [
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
    lines += _trials_table(result)
    if spec.torque_constraint:
        lines += constraint_section(result)
    lines += _answer(result)
    lines += _gains(result)
    for kind, scenarios in (("train", spec.train), ("validate", spec.validate)):
        for s in scenarios:
            lines += _metrics_table(result, kind, s.name)
    lines += (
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


def _budget(result) -> str:
    counts = {r.counts["counted"] for r in result.methods.values()}
    return "/".join(str(c) for c in sorted(counts))


def _trials_table(result) -> list[str]:
    lines = [
        "## Trials",
        "",
        "| method | counted | complete | pruned | failed runs | "
        "invalid samples (not counted) | chosen |",
        "|---|---|---|---|---|---|---|",
    ]
    for m, r in result.methods.items():
        c = r.counts
        chosen = (
            f"trial {r.chosen_trial}"
            if r.improved
            else "Table 1 (no trial beat it)"
            if r.chosen_trial is not None
            else "none"
        )
        lines.append(
            f"| {m} | {c['counted']} | {c['complete']} | {c['pruned']} | "
            f"{c['failed']} | {c['invalid']} | {chosen} |"
        )
    return lines + [""]


def _answer(result) -> list[str]:
    spec = result.spec
    kind = "validate" if spec.validate else "train"
    where = ", ".join(s.name for s in (spec.validate or spec.train))
    rows = [
        (m, _objectives(r, kind, "tuned"), _objectives(r, kind, "table1"))
        for m, r in result.methods.items()
    ]
    ranked = sorted(rows, key=lambda row: _key(row[1]))
    base_rank = _ranks({m: base for m, _, base in rows})
    train_rank = _ranks({m: _objectives(r, "train", "tuned") for m, r in result.methods.items()})
    lines = [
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
        lines += [
            "",
            "Carry-over to the held-out scenarios: tuned / Table 1 per objective, on "
            "train and held out (below 1: better than Table 1).",
            "",
            "| method | "
            + " | ".join(f"{o} train | {o} held out" for o in spec.objectives)
            + " |",
            "|---" * (1 + 2 * len(spec.objectives)) + "|",
        ]
        for m, r in result.methods.items():
            cells = []
            for i in range(len(spec.objectives)):
                cells += [_ratio(r, "train", i), _ratio(r, "validate", i)]
            lines.append(f"| {m} | " + " | ".join(cells) + " |")
    return lines + [""]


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
