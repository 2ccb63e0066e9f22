"""The checks `run` makes along the reference before it simulates, and what it may claim
after: the TDE condition of Remark 5 for A5 and A5R (plant/tde_design.py), the reaching
condition of A1-A3 (docs/paper-notes.md, "A1 sampled"), and whether T_max (eq 44) applies
to the run just made. They return the lines to print; the command line prints them."""

from __future__ import annotations

import numpy as np

from ..errors import ScenarioError

TDE_METHODS = ("A5", "A5R")
SIGN_METHODS = {"A1": "eqs 45-46", "A2": "eqs 47-48", "A3": "eqs 49-51"}  # M0 sign(s)


def as_3g(values) -> str:
    """Numbers as the checks' lines show them: "1.5, 0.0123, 88" (3 significant digits)."""
    return ", ".join(f"{x:.3g}" for x in values)


def tde_gate(scenario, controller: str, params) -> list[str]:
    """The TDE condition along the reference for A5 and A5R: the lines to print, or an
    InputError (exit 2) short of the margin unless the scenario says tde_check = "warn".
    For A1-A3, the warning line of `reaching` where their reaching condition misses."""
    if controller in SIGN_METHODS and params is not None:
        return reaching(scenario, controller, params)
    if controller not in TDE_METHODS or params is None:
        return []
    from ..plant.tde_design import TDE_MARGIN, check_hbar, visited_dynamics

    check = check_hbar(visited_dynamics(scenario), params.per_joint("Hbar", scenario.num_joints))
    line = (
        f"TDE condition (Remark 5): worst ||I - H(q)^-1 Hbar||_2 = {check.worst:.4f} at "
        f"{check.where()} (margin: <= {TDE_MARGIN})"
    )
    if check.meets_margin:
        return [line]
    fix = (
        f"{controller}: the TDE condition of Remark 5 misses its margin: max ||I - "
        f"H(q)^-1 Hbar||_2 = {check.worst:.4f} > {TDE_MARGIN} at {check.where()}; fix: "
        f"Hbar from `fara-drake arm {scenario.arm.urdf}`, or the gearboxes' reflected "
        f'inertia as [arm] reflected_inertia (tde_check = "warn" runs anyway)'
    )
    if scenario.tde_check == "warn":
        return [line, f"warning: {fix}"]
    raise ScenarioError(fix)


def reaching(scenario, controller: str, params) -> list[str]:
    """The reaching condition c M0_i > rho_i of A1-A3 along the reference (the arm as
    specified, no payload; docs/paper-notes.md, "A1 sampled": each law's sdot is a positive
    factor times L - c M0 sign(s) - ..., with the same L on the reference, where e = edot
    = 0): one warning line naming the joints where it misses, else none. A warning, not a
    refusal: the condition is sufficient, not necessary, and scenarios that ran before
    (the shipped six-joint one) would be refused."""
    from ..config.arm_scenario import uncertainty
    from ..plant.arm_inspect import build_plant

    n = scenario.num_joints
    rho = uncertainty(scenario, build_plant(scenario.arm))
    held = scenario.model_uncertainty * params.per_joint("M0", n)
    short = [i for i in range(n) if held[i] <= rho[i]]
    if not short:
        return []
    return [
        f"warning: {controller}'s reaching condition c M0 > rho ({SIGN_METHODS[controller]}) "
        f"misses on joint(s) "
        f"{', '.join(str(i + 1) for i in short)}: c M0 = ({as_3g(held[short])}) against rho = "
        f"({as_3g(rho[short])}) rad/s^2 along the reference, so {controller} is not expected to "
        f"track (rho and A1's M0 and C0 sized to the arm: `fara-drake arm {scenario.arm.urdf} "
        f"--write-scenario FILE`)"
    ]


def bound_applies(scenario, controller: str, params, metrics, limits) -> str:
    """Why T_max (eq 44) does not apply to this run, or "" if its assumptions hold: the TDE
    condition with its margin, no torque clipped (effort or actuator limits) and no
    perturbation the proof leaves out (measurement noise, actuator or sensor dynamics)."""
    from ..plant.tde_design import check_hbar, visited_dynamics

    check = check_hbar(visited_dynamics(scenario), params.per_joint("Hbar", scenario.num_joints))
    if not check.meets_margin:
        return f"the TDE condition misses its margin ({check.worst:.4f})"
    if limits and any(limits["effort_limit_exceeded"]):
        return "the commanded torque exceeded the effort limit"
    caps = np.asarray(scenario.perturbations.torque_limit, dtype=float)
    if caps.size and np.any(np.asarray(metrics.max_abs_torque) > caps):
        return "the actuators clipped the commanded torque"
    if (
        scenario.perturbations.noisy
        or scenario.actuators != type(scenario.actuators)()
        or scenario.sensors != type(scenario.sensors)()
    ):
        return "measurement noise or actuator/sensor dynamics are on"
    return ""
