"""`fara-drake study realworld`: A1-A5 and A5R on both paper cases under (a) torque limits,
(b) measurement noise, (c) encoder quantization and (d) the realistic preset, run with the
sweep machinery from scenarios/studies/realworld-*.toml; SUMMARY.md and its figures are
computed from the runs just made."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
from matplotlib.ticker import NullFormatter

from ..config.documents import read_table_file
from ..errors import SweepError
from ..output.markdown import table
from ..output.plotting import COLORS, save, styled, subplots
from ..output.results import atomic_write_text
from ..resources import scenarios_dir
from .plots import scalar, worst
from .sweep import run_sweep, spec_from_dict

STUDIES_DIR = scenarios_dir() / "studies"
PARTS = ("torque-limit", "noise", "encoder", "preset")
CASES = ("exponential", "sinusoidal")
TRACKS = 1e-3  # rad: a run "tracks" when its RMSE is below this on every joint
NOISE_POINT = (6e-6, 1e-3)  # the encoder-class noise: one 20-bit count, 1e-3 rad/s
MARKERS = {"A5R": "s"}
RUN_COLUMNS = (  # (head, metric) of the tables of single runs
    ("RMSE (rad)", "rmse"),
    ("chattering (N m)", "chattering"),
    ("peak command (N m)", "max_abs_torque"),
    ("convergence (s)", "convergence_time"),
)


def part_spec(part: str, case: str, duration=None, values_per_axis=None):
    """The sweep of one part on one case (the spec's base replaced by `case`; its preset,
    a SweepFile field, applied); `duration` and `values_per_axis` shrink it (CI-sized runs)."""
    path = STUDIES_DIR / f"realworld-{part}.toml"
    data = read_table_file(path, SweepError)
    data["base"] = case
    if duration is not None:
        data["duration"] = duration
    spec = spec_from_dict(data, path.parent, source=str(path))
    if values_per_axis:
        spec = dataclasses.replace(
            spec,
            axes=tuple(
                dataclasses.replace(a, values=_thin(a.values, values_per_axis)) for a in spec.axes
            ),
        )
    return spec


def _thin(values, k):
    if len(values) <= k:
        return values
    return tuple(
        values[i] for i in np.unique(np.linspace(0, len(values) - 1, k).round().astype(int))
    )


def run_realworld_study(
    out=None,
    jobs=None,
    scheduler=None,
    progress=None,
    *,
    duration=None,
    values_per_axis=None,
    cases=CASES,
    parts=PARTS,
    timeout=None,
    specs=None,
) -> Path:
    """Runs each part on each case into DIR/<part>/<case>/ and writes DIR/SUMMARY.md.
    `specs`: the part_spec of each part on each case, in this loop's order (parts, then
    cases), as on_case.study_specs loaded them; None loads them here."""
    from ..output.ownership import claim
    from .on_case import case_label, case_source

    out = claim(out or "results/studies/realworld", "study")
    results = {}
    loaded = iter(specs) if specs else None
    for part in parts:
        for case in cases:  # a paper case, or a scenario file (study --case)
            label = case_label(case)
            if loaded is not None:
                spec = next(loaded)
            else:
                spec = part_spec(part, case_source(case), duration, values_per_axis)
            if progress:
                progress(f"realworld {part}, {label}:")
            results[part, label] = (
                spec,
                run_sweep(spec, out / part / label, jobs, scheduler, progress, timeout=timeout),
            )
    lines = summarize(results, out)
    return atomic_write_text(out / "SUMMARY.md", "\n".join(lines) + "\n")


# ---- summary ---------------------------------------------------------------------------


def tracks(row) -> bool:
    return row.get("status") == "ok" and all(
        isinstance(row.get(f"rmse{j}"), (int, float)) and row[f"rmse{j}"] < TRACKS
        for j in _joints(row)
    )


def _joints(row):
    return sorted(int(k[4:]) for k in row if k.startswith("rmse") and k[4:].isdigit())


def _cell(row, key) -> str:
    if row.get("status") != "ok":
        return row.get("status", "-")
    values = [row[f"{key}{j}"] for j in _joints(row)]
    missing = "never" if key == "convergence_time" else "-"
    return " / ".join(f"{v:.2e}" if isinstance(v, (int, float)) else missing for v in values)


def _worst(row, key) -> float:
    return float(worst([row], key)[0])


def summarize(results, out: Path) -> list[str]:
    cases = sorted(
        {c for _, c in results},
        key=lambda c: (c not in CASES, CASES.index(c) if c in CASES else c),
    )
    n_runs = sum(len(rows) for _, rows in results.values())
    n_ok = sum(r["status"] == "ok" for _, rows in results.values() for r in rows)
    lines = [
        "# Study: realworld",
        "",
        f"{n_runs} closed-loop runs ({n_ok} completed, the rest diverged or failed) of "
        f"A1-A5 (Table 1's gains) and A5R (its documented defaults) on "
        f"{' and '.join(cases)}; specs `scenarios/studies/realworld-*.toml`, tables "
        '`<part>/<case>/results.csv`. "Tracks": RMSE (1.5 s to the end) below '
        f"{TRACKS:g} rad on every joint. Values per joint are joint 1 / 2 / ...; figures "
        "show the worst joint (x: diverged or failed). Torques are the controllers' "
        "commands (a limited actuator delivers at most its limit).",
        "",
    ]
    for part, writer in (
        ("torque-limit", _torque_limit),
        ("noise", _noise),
        ("encoder", _encoder),
        ("preset", _preset),
    ):
        present = {c: results[part, c] for c in cases if (part, c) in results}
        if present:
            lines += writer(present, out)
    return lines


def _methods(spec):
    return list(spec.methods)


def _by(rows, method, **values):
    return [
        r
        for r in rows
        if r["method"] == method and all(scalar(r[k]) == v for k, v in values.items())
    ]


def _torque_limit(present, out):
    axis = "perturbations.torque_limit"
    lines = ["## (a) Torque limit (the same on every joint)", ""]
    for case, (spec, rows) in present.items():
        lines += _value_table(
            case,
            spec,
            rows,
            axis,
            lambda v: f"{v:g}",
            lambda r: _short(r[0]) if r else "-",
            ("tracks from (N m)", _tracks_from),
        )
        lines += ["", "Cells: worst-joint RMSE (rad), or how the run ended.", ""]
    name = _figure(present, axis, "torque limit (N m)", out / "plots/torque_limit.png", logx=True)
    return lines + [f"![torque limit]({name})", ""]


def _tracks_from(by_value: dict) -> str:
    """The lowest value from which every larger one tracks, or "never"."""
    limits = list(by_value)
    ok = {v: any(tracks(r) for r in by_value[v]) for v in limits}
    above = [v for i, v in enumerate(limits) if all(ok[u] for u in limits[i:])]
    return f"{min(above):g}" if above else "never"


def _value_table(case, spec, rows, axis, title, cell, extra=None) -> list[str]:
    """### case, and a table with a row per method and a column per value of `axis`: the
    `title(value)` head, the `cell(rows of the method at that value)`; `extra` = (head,
    function of {value: rows}) adds a column after the method's name."""
    values = sorted({scalar(r[axis]) for r in rows})
    lead = [] if extra is None else [extra[0]]
    table_rows = []
    for m in _methods(spec):
        by_value = {v: _by(rows, m, **{axis: v}) for v in values}
        first = [] if extra is None else [extra[1](by_value)]
        table_rows.append([m, *first, *(cell(by_value[v]) for v in values)])
    return [f"### {case}", ""] + table(["method", *lead, *map(title, values)], table_rows)


def _short(row) -> str:
    if row.get("status") != "ok":
        return row.get("status", "-")
    return f"{_worst(row, 'rmse'):.1e}"


def _noise(present, out):
    q_axis, v_axis = "perturbations.noise_q", "perturbations.noise_v"
    nq, nv = NOISE_POINT
    lines = ["## (b) Measurement noise (Gaussian, seed 1)", ""]
    for case, (spec, rows) in present.items():
        pairs = {(scalar(r[q_axis]), scalar(r[v_axis])) for r in rows}
        if (nq, nv) not in pairs:  # a shrunk sweep: its largest noise instead
            nq, nv = max(pairs)
        at_point = [r for r in rows if scalar(r[q_axis]) == nq and scalar(r[v_axis]) == nv]
        title = f"{case}: noise_q = {nq:g} rad, noise_v = {nv:g} rad/s"
        lines += _runs_table(title, spec, at_point, RUN_COLUMNS[:3]) + [""]
    figures = _noise_figures(present, out)
    return lines + [f"![noise]({f})" for f in figures] + [""]


def _noise_figures(present, out) -> list[str]:
    """RMSE and chattering against each noise, the other one at NOISE_POINT."""
    q_axis, v_axis = "perturbations.noise_q", "perturbations.noise_v"
    figures, (nq, nv) = [], NOISE_POINT
    for axis, fixed, label, name in (
        (q_axis, (v_axis, nv), "noise on q (rad)", "noise_q"),
        (v_axis, (q_axis, nq), "noise on qdot (rad/s)", "noise_v"),
    ):
        sub = {
            c: (s, [r for r in rows if scalar(r[fixed[0]]) == fixed[1]])
            for c, (s, rows) in present.items()
        }
        if any(rows for _, rows in sub.values()):
            figures.append(
                _figure(
                    sub,
                    axis,
                    f"{label}, {fixed[0].split('.')[1]} = {fixed[1]:g}",
                    out / f"plots/{name}.png",
                    logx=True,
                )
            )
    return figures


def _encoder(present, out):
    axis = "sensors.encoder_counts"
    lines = ["## (c) Encoder quantization (velocity = backward difference of the counts)", ""]
    for case, (spec, rows) in present.items():
        lines += _value_table(
            case, spec, rows, axis, lambda c: f"{int(np.log2(c))} bit", _encoder_cell
        )
        lines += ["", "Cells: worst-joint RMSE (rad), worst-joint chattering.", ""]
    name = _figure(
        present,
        axis,
        "encoder resolution (bits per revolution)",
        out / "plots/encoder.png",
        x_of=lambda c: np.log2(c),
    )
    return lines + [f"![encoder]({name})", ""]


def _encoder_cell(r) -> str:
    if r and r[0]["status"] == "ok":
        return f"{_short(r[0])}, {_worst(r[0], 'chattering'):.1e} N m"
    return _short(r[0]) if r else "-"


def _preset(present, out):
    lines = ["## (d) The realistic preset (`scenarios/realistic.toml`, models/README.md)", ""]
    for case, (spec, rows) in present.items():
        lines += _runs_table(case, spec, rows, RUN_COLUMNS)
        lines += (
            [""]
            + _winner(rows, "rmse", "worst-joint RMSE")
            + _winner(rows, "chattering", "worst-joint chattering")
            + [""]
        )
    return lines


def _runs_table(title: str, spec, rows, columns) -> list[str]:
    """### title, and a row per run of each method: its per-joint values of `columns`."""
    cells = [
        [m] + [_cell(r, key) for _, key in columns]
        for m in _methods(spec)
        for r in rows
        if r["method"] == m
    ]
    return [f"### {title}", ""] + table(["method"] + [head for head, _ in columns], cells)


def _winner(rows, key, label) -> list[str]:
    scored = sorted(
        (_worst(r, key), r["method"])
        for r in rows
        if r["status"] == "ok" and np.isfinite(_worst(r, key))
    )
    if len(scored) < 2:
        return [f"- {label}: fewer than two methods completed."]
    (best, m1), (second, m2) = scored[:2]
    return [
        f"- Lowest {label}: **{m1}** ({best:.2e}), {second / best:.1f} x below the "
        f"runner-up {m2} ({second:.2e})."
    ]


@styled
def _figure(present, axis, xlabel, path: Path, logx=False, x_of=None) -> str:
    """RMSE and chattering (worst joint, log scales) against `axis`, one row per case."""
    cases = list(present)
    fig, axes = subplots(len(cases), 2, figsize=(11, 3.6 * len(cases)), squeeze=False)
    for row_axes, case in zip(axes, cases):
        spec, rows = present[case]
        for ax, (key, label) in zip(
            row_axes, (("rmse", "RMSE (rad)"), ("chattering", "chattering (N m)"))
        ):
            _plot_metric(ax, spec, rows, axis, key, x_of)
            ax.set(xlabel=xlabel, ylabel=f"worst joint: {label}", title=case, yscale="log")
            if logx:
                positive = [scalar(r[axis]) for r in rows if scalar(r[axis]) > 0]
                if positive and any(scalar(r[axis]) == 0 for r in rows):
                    ax.set_xscale("symlog", linthresh=min(positive))
                    ax.set_xlim(left=0.0)
                else:
                    ticks = sorted(set(positive))
                    ax.set_xscale("log")
                    ax.xaxis.set_minor_formatter(NullFormatter())
                    ax.set_xticks(ticks, [f"{v:g}" for v in ticks])
            if key == "rmse":
                ax.axhline(TRACKS, color="k", lw=0.6, ls=":")
        row_axes[0].legend(fontsize=7, ncol=2)
    save(fig, path)
    return str(path.relative_to(path.parent.parent))


def _plot_metric(ax, spec, rows, axis, key, x_of):
    x_of = x_of or (lambda v: v)
    finite = [_worst(r, key) for r in rows if np.isfinite(_worst(r, key))]
    ceiling = 3.0 * max(finite) if finite else 1.0
    for m in spec.methods:
        mine = sorted((x_of(scalar(r[axis])), _worst(r, key)) for r in rows if r["method"] == m)
        if not mine:
            continue
        x, y = np.array(mine).T
        style = dict(color=COLORS.get(m, "k"), marker=MARKERS.get(m, "o"), ms=4)
        ax.plot(x, np.where(np.isfinite(y), y, np.nan), "-", label=m, **style)
        bad = ~np.isfinite(y)
        if bad.any():
            ax.plot(x[bad], np.full(bad.sum(), ceiling), "x", color=style["color"], ms=7)
