"""REPORT.md and tables/*.csv from the runs just made: measured beside published."""

from __future__ import annotations

import platform
from datetime import UTC, datetime

import numpy as np

from ..controllers import PAPER_METHODS
from ..paper.values import TABLE_NUMBERS
from ..plant.model import apply_arm_parameters, effort_limits, make_plant
from ..sim.simulation import resolve_params
from .tables import (
    a5_bounds,
    cases_of,
    convergence_rows,
    effort_rows,
    fmt,
    fmt_time,
    joints_of,
    labels_of,
    paper_values,
)
from .tables import write_tables as write_tables  # re-exported, as before

TITLES = {"rmse": "RMSE over 1.5 s <= t <= end (rad)", "iae": "IAE over the whole run (rad s)"}


def paper_table_md(results, key, case) -> list[str]:
    n = joints_of(results)
    number = TABLE_NUMBERS.get((key, case))
    lines = [
        f"### {f'Table {number}: ' if number else ''}{TITLES[key]}, {case} reference",
        "",
        "| method | " + " | ".join(f"joint {i + 1} | paper | ratio" for i in range(n)) + " |",
        "|---|" + "---|---|---|" * n,
    ]
    for label in labels_of(results, case):
        measured = getattr(results[f"{case}-{label}"].metrics, key)
        paper = paper_values(key, case, label, n)
        cells = []
        for i, m in enumerate(measured):
            p = paper[i] if paper else None
            cells += [fmt(m), fmt(p) if p else "-", f"{m / p:.3g}" if p else "-"]
        lines.append(f"| {label} | " + " | ".join(cells) + " |")
    return lines + [""]


def markdown(results, fig1, context) -> str:
    """The whole report; `context` has quick, wall, jobs, figures, recordings, versions."""
    model = context.get("model")
    out = [
        "# fara-drake: reproduction of the paper's evidence"
        + ("" if model is None else f", on the calibrated model {model.name!r}"),
        "",
    ]
    out += _header(results, context)
    if model is not None:
        out += model_section(model)
    out += [
        "## Tables 2-5: measured beside the paper",
        "",
        "Ratio = measured / paper. `A4-as-printed` runs A4's observer exactly as eq (52) is "
        "printed (docs/paper-notes.md, reading 7); the paper has no value for it.",
        "",
    ]
    for case in cases_of(results):
        for key in ("rmse", "iae"):
            out += paper_table_md(results, key, case)
    out += _bounds_section(results)
    out += _figure1_section(fig1)
    out += _effort_section(results)
    out += _agreement(results)
    out += _figures_section(context)
    return "\n".join(out) + "\n"


def _header(results, c) -> list[str]:
    scenario = next(iter(results.values())).trajectory.scenario
    lines = [
        f"Generated {datetime.now(UTC):%Y-%m-%d %H:%M} UTC by `fara-drake reproduce"
        f"{' --quick' if c['quick'] else ''}` in {c['wall']:.1f} s wall on {c['jobs']} "
        f"process(es), {platform.processor() or platform.machine()}, "
        f"{c['cpus']} cores. Versions: {c['versions']}.",
        "",
    ]
    if c["quick"]:
        lines += [
            f"**Quick run: every case is cut to {scenario.duration:g} s (RMSE over "
            f"1.5-{scenario.duration:g} s, IAE over 0-{scenario.duration:g} s), so the "
            "numbers are not comparable with the paper's 15 s tables.**",
            "",
        ]
    lines += ["## What was run", "", _cases_line(results, scenario), _plant_line(scenario)]
    lines += ["- Gains (Table 1 defaults):", ""]
    for method in PAPER_METHODS:
        params = resolve_params(scenario, method).as_dict()
        shown = ", ".join(f"{k} = {_value(v)}" for k, v in params.items())
        lines.append(f"  - {method}: {shown}")
    walls = ", ".join(f"{r.spec.name} {r.wall:.2f}" for r in results.values())
    return lines + ["", f"Wall time per run (s): {walls}.", ""]


def _cases_line(results, scenario) -> str:
    return (
        f"- Cases: {', '.join(cases_of(results))}, {scenario.duration:g} s each, "
        f"controller period {scenario.control_period * 1e3:g} ms (zero-order hold), "
        f"disturbance d(t) and friction f(qdot) = {scenario.friction.viscous:g} qdot + "
        f"{scenario.friction.coulomb:g} sign(qdot) (sign regularized below "
        f"{scenario.friction.coulomb_width:g} rad/s), model error Hhat = "
        f"{scenario.model_uncertainty:g} H for A1-A4."
    )


def _plant_line(scenario) -> str:
    plant = make_plant(scenario.arm)
    arm_context = plant.CreateDefaultContext()
    apply_arm_parameters(plant, arm_context, scenario.arm)
    masses = [
        plant.get_joint_actuator(a).joint().child_body().get_mass(arm_context)
        for a in plant.GetJointActuatorIndices()
    ]
    limits = scenario.perturbations.torque_limit
    return (
        f"- Plant: `{scenario.arm.urdf.split('/')[-1]}` (models/README.md), link masses "
        f"{', '.join(f'{m:g}' for m in masses)} kg, effort limits "
        f"{', '.join(f'{x:g}' for x in effort_limits(plant))} N m; continuous "
        f"MultibodyPlant, integrator {scenario.simulator.integration_scheme} "
        + (
            f"fixed step {scenario.simulator.max_step_size:g} s"
            if not scenario.simulator.use_error_control
            else f"accuracy {scenario.simulator.accuracy:g}"
        )
        + " (docs/integration.md)."
        + (f" Actuator limits {', '.join(f'{x:g}' for x in limits)} N m." if limits else "")
    )


def model_section(model) -> list[str]:
    """What the calibrated model changes, and how its values were identified."""
    info = model.info
    lines = [
        "## The calibrated model",
        "",
        f"These runs are not on the representative model of models/README.md: every case "
        f"runs with the values below, identified by `fara-drake calibrate` from "
        f"{model.info.get('targets', 'tables of measured metrics')} (model file "
        f"`{model.path}`). No controller gain is changed.",
        "",
    ]
    if info:
        lines += [
            f"- Identified by calibration {info.get('spec', '?')!r} (study "
            f"{info.get('study', '?')!r}, trial {info.get('trial', '?')} of "
            f"{info.get('trials', '?')}): fitted {info.get('fit', '?')}; held out "
            f"{info.get('validate', '?')}.",
            f"- Objective: {info.get('objective', '?')}; at the identified values "
            f"{_number(info.get('fit_objective'))} on the fitted cells and "
            f"{_number(info.get('validate_objective'))} on the held-out cells.",
            f"- Spread: the range over the near-best {info.get('near_best', '?')}.",
        ]
        lines += [f"- Note: {info['note']}", ""] if info.get("note") else [""]
    lines += ["| value | identified | spread | says |", "|---|---|---|---|"]
    for path, value in model.values.items():
        spread = model.spread.get(path)
        shown = f"[{spread[0]:.4g}, {spread[1]:.4g}]" if spread else "fixed setting"
        lines.append(
            f"| `{path}` | {_value(value) if not isinstance(value, float) else f'{value:.4g}'}"
            f" | {shown} | {model.status.get(path, '')} |"
        )
    lines += [
        "",
        "The fitted cells agree with the paper by construction; the held-out cells "
        "are the test of the values.",
        "",
    ]
    return lines


def _number(x) -> str:
    return f"{x:.4g}" if isinstance(x, (int, float)) else "n/a"


def _value(v):
    if isinstance(v, tuple):
        return "(" + ", ".join(f"{x:g}" for x in v) + ")"
    return f"{v:g}" if isinstance(v, float) else str(v)


def _bounds_section(results) -> list[str]:
    b, n = a5_bounds(results), joints_of(results)
    lines = [
        "## Settling-time bounds and measured convergence",
        "",
        "A5's guaranteed convergence per joint is T_s (eq 25) + T_r (eq 43); T_max is eq (44). "
        "Measured: first time after which |e| stays below 1e-3 rad.",
        "",
        "| joint | T_s eq 25 (s) | T_r eq 43 (s) | T_c (s) |",
        "|---|---|---|---|",
    ]
    lines += [
        f"| {i + 1} | {b.sliding[i]:.4f} | {b.reaching[i]:.4f} | {b.total[i]:.4f} |"
        for i in range(n)
    ]
    lines += ["", f"T_max (eq 44) = {b.t_max:.4f} s.", ""]
    for case in cases_of(results):
        lines += [
            f"Measured convergence time (s), {case}:",
            "",
            "| method | "
            + " | ".join(f"joint {i + 1}" for i in range(n))
            + " | below A5's T_max |",
            "|---|" + "---|" * (n + 1),
        ]
        for row in convergence_rows(results, case):
            below = all(np.isfinite(x) and x < b.t_max for x in row[1:])
            lines.append(
                f"| {row[0]} | "
                + " | ".join(fmt_time(x) for x in row[1:])
                + f" | {'yes' if below else 'no'} |"
            )
        lines.append("")
    return lines


def _figure1_section(fig1) -> list[str]:
    kinds = list(fig1)
    lines = [
        "## Figure 1: fixed-time systems (Remark 3)",
        "",
        "Settling time = first time |r| <= 1e-8, simulated with Drake (error-controlled RK3).",
        "",
        "| r(0) | " + " | ".join(f"{k} (s)" for k in kinds) + " | first |",
        "|---|" + "---|" * (len(kinds) + 1),
    ]
    for r0 in next(iter(fig1.values()))["runs"]:
        times = {k: fig1[k]["runs"][r0].settling_time for k in kinds}
        lines.append(
            f"| {r0:g} | "
            + " | ".join(f"{times[k]:.4f}" for k in kinds)
            + f" | {min(times, key=times.get)} |"
        )
    lines.append("| bound | " + " | ".join(f"{fig1[k]['bound']:.4f}" for k in kinds) + " | |")
    return lines + [""]


def _effort_section(results) -> list[str]:
    n = joints_of(results)
    lines = [
        "## Chattering and peak torque",
        "",
        "Chattering index: mean |tau_k - tau_(k-1)| over the 1 ms samples after 1.5 s (N m). "
        "Peak: max |tau| over the run (N m), at the time shown (s).",
        "",
    ]
    for case in cases_of(results):
        joints = " | ".join(str(i) for i in range(2, n + 1))
        head = [
            f"{k} 1" + (f" | {joints}" if joints else "")
            for k in ("chattering", "peak", "peak time")
        ]
        lines += [
            f"{case}:",
            "",
            "| method | " + " | ".join(head) + " |",
            "|---|" + "---|" * (3 * n),
        ]
        for row in effort_rows(results, case):
            lines.append(
                f"| {row[0]} | "
                + " | ".join(fmt(x) for x in row[1 : n + 1])
                + " | "
                + " | ".join(f"{x:.1f}" for x in row[n + 1 : 2 * n + 1])
                + " | "
                + " | ".join(f"{x:.3f}" for x in row[2 * n + 1 :])
                + " |"
            )
        lines.append("")
    return lines


def _agreement(results) -> list[str]:
    """Where this model agrees with the paper and where not, from the numbers above."""
    lines = ["## Where this model agrees with the paper, and where not", ""]
    n = joints_of(results)
    for case in cases_of(results):
        for key in ("rmse", "iae"):
            paper = {m: paper_values(key, case, m, n) for m in PAPER_METHODS}
            if any(p is None for p in paper.values()):
                lines.append(f"- {case}, {key.upper()}: the paper has no values for {n} joints.")
                continue
            table = {
                m: np.array(getattr(results[f"{case}-{m}"].metrics, key)) for m in PAPER_METHODS
            }
            best = [min(PAPER_METHODS, key=lambda m: table[m][i]) for i in range(n)]
            paper_best = [min(PAPER_METHODS, key=lambda m: paper[m][i]) for i in range(n)]
            order = [sorted(PAPER_METHODS, key=lambda m: table[m][i]) for i in range(n)]
            paper_order = [sorted(PAPER_METHODS, key=lambda m: paper[m][i]) for i in range(n)]
            same = sum(o == p for o, p in zip(order, paper_order))
            ratios = {m: table[m] / np.array(paper[m]) for m in PAPER_METHODS}
            spread = ", ".join(f"{m} {r.min():.2g}-{r.max():.2g}" for m, r in ratios.items())
            lines.append(
                f"- {case}, {key.upper()}: best method per joint here {best}, in the paper "
                f"{paper_best}; the full ranking of A1-A5 matches the paper "
                f"on {same} of {n} joints "
                f"(here: {[' < '.join(o) for o in order]}). Measured/paper ratios: {spread}."
            )
    lines += [
        "",
        "Context (from docs/integration.md and models/README.md, not computed in this run). "
        "Why the numbers differ: the paper's CAD inertias are not public, so this arm's "
        "masses, lengths and rotor inertias are representative values (models/README.md); the "
        "disturbance, friction, model error, references, gains and 1 ms sampling are the "
        "paper's. A1-A3 errors scale with the unmodelled part of the dynamics and so with "
        "the inertias; A4's and A5's sub-micro-radian errors are set by the 1 ms sampling of "
        "the observer and of TDE and change by about 1 % under any perturbation "
        "(docs/integration.md), so ratios within a factor of a few are agreement in kind.",
        "",
    ]
    return lines


def _figures_section(c) -> list[str]:
    lines = ["## Figures", ""]
    for title, path in c["figures"]:
        lines += [f"### {title}", "", f"![{title}]({path})", ""]
    if c["recordings"]:
        lines += [
            "## Meshcat recordings",
            "",
            "Self-contained HTML files that play back offline in a browser (the arm solid, "
            "the reference as a ghost arm):",
            "",
        ]
        lines += [f"- [{p}]({p})" for p in c["recordings"]]
        lines.append("")
    return lines
