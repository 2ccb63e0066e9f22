"""The torque constraint of `fara-drake tune` (spec field `torque_constraint = true`).

A real actuator delivers at most its limit L_j (N m). Gains are usable only if the torque
they command is the torque the joints receive, so the constraint of a trial is, per joint,

    c_j = max_k |u_j(t_k)| / L_j - 1        (feasible: c_j <= 0 on every joint)

with u the controller's command at every control sample of every train scenario (the
maximum over them) and L the limits `tune._torque_limit` gives (the arm's effort limits,
or the scenario's smaller `perturbations.torque_limit`, e.g. the realistic preset's
65 / 65 / 18 N m, or the spec's `torque_limit`). It is the command, not what the actuators
deliver: a limited actuator clips, so the delivered torque is within L by construction and
would constrain nothing; a command beyond L is a torque the gains ask for and never get.

The run goes on when a command exceeds L (under the preset the actuators clip it, as they
would on the arm), and its objectives are the measured ones: the trial is infeasible, not
penalised. Optuna's samplers rank it by constrained domination (NSGA-II: feasible before
infeasible, infeasible ones by their summed violation; TPE likewise), through
`optuna.trial.Trial.set_constraint` (keys "torque_j1", ...), the API that replaces the
samplers' `constraints_func` (deprecated in Optuna 5.0). A run that diverges or fails stays
a failed trial (objectives inf) with every c_j = inf. Only feasible gains can be chosen,
and gains infeasible on a held-out scenario are reported as failing it."""

from __future__ import annotations

import math

import numpy as np

KEY = "torque_j"  # Optuna constraint keys: torque_j1, torque_j2, ...


def torque_constraint(parts, limits) -> dict:
    """{"values": [c_j per joint], "peak": N m, "joint", "t", "scenario"} of the worst
    c_j: `parts` are the runs (Trajectory) of one set of gains, `limits` their limits."""
    values, worst = None, None
    for part, limit in zip(parts, limits):
        limit = np.broadcast_to(np.asarray(limit, dtype=float), (part.tau.shape[1],))
        peak = np.max(np.abs(part.tau), axis=0)
        c = peak / limit - 1.0
        values = c if values is None else np.maximum(values, c)
        j = int(np.argmax(c))
        if worst is None or c[j] > worst[0]:
            k = int(np.argmax(np.abs(part.tau[:, j])))
            worst = (
                float(c[j]),
                float(peak[j]),
                float(limit[j]),
                j + 1,
                float(part.t[k]),
                part.scenario.name,
            )
    _, peak, limit, joint, t, scenario = worst
    return {
        "values": [float(v) for v in values],
        "peak": peak,
        "limit": limit,
        "joint": joint,
        "t": t,
        "scenario": scenario,
    }


def failed_constraint(n: int) -> dict:
    """The constraint of a run that diverged or failed: unknown, so infinitely violated."""
    return {"values": [math.inf] * n}


def is_feasible(constraint) -> bool:
    """True when every c_j <= 0 (None: a run without the constraint, always feasible)."""
    return constraint is None or all(c <= 0.0 for c in constraint["values"])


def tell_constraint(trial, constraint) -> None:
    """Stores a trial's constraint in the study: Optuna's constraint values (read by the
    samplers) and the user attribute "constraint" (the worst joint, for the report)."""
    for j, c in enumerate(constraint["values"]):
        trial.set_constraint(f"{KEY}{j + 1}", c)
    trial.set_user_attr("constraint", constraint)


def stored_constraint(trial):
    """A stored trial's constraint (tell_constraint's), or None if it had none."""
    return trial.user_attrs.get("constraint")


def describe(constraint) -> str:
    """One cell: `feasible` or how the command breaks the limit."""
    if constraint is None:
        return "n/a"
    worst = max(constraint["values"])
    if not math.isfinite(worst):
        return "failed run"
    ratio = worst + 1.0
    if worst <= 0.0:
        return f"feasible ({ratio:.3g} x limit)"
    return (
        f"**{ratio:.3g} x limit**: {constraint['peak']:.4g} > {constraint['limit']:g} N m, "
        f"joint {constraint['joint']}, t = {constraint['t']:.3f} s"
    )


def feasible_points(points: dict, constraints: dict) -> dict:
    """`points` (key -> objective values or None) without the infeasible keys."""
    return {k: v for k, v in points.items() if is_feasible(constraints.get(k))}
