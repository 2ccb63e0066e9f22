"""A scenario for any fully actuated arm, sized to it (`fara-drake arm MODEL
--write-scenario FILE`), each choice written into the file as a comment.

- Reference: q_d = centre + A sin(t) per joint (the paper's Case 2 form, 1 rad/s). The
  centre is the middle of the joint-limit box (arm_inspect.box); A = min(0.2 rad, half the
  velocity limit / 1 rad/s, what keeps q_d and the initial error inside the limits with a
  margin of LIMIT_MARGIN of the range), alternating in sign joint by joint.
- Initial error: INITIAL_ERROR rad on every joint (q0 = q_d(0) - 0.05).
- Sizes per joint from J_i, the largest H_ii(q) over the visited configurations (the arm
  and its gearboxes' reflected inertia): d_i(t) = J_i (2 sin t + sin 2t), a peak of 3 rad/s^2
  on the joint's own inertia, and f_i = 2 J_i qdot + 0.01 J_i sign(qdot). On the FARA AT2
  (J = 1.3, 1.4, 0.49 kg m^2 in Case 2) the paper's d peaks at 2.3, 1.4, 2.0 J_i and its
  viscous 2 N m s/rad is 1.5-4 J_i: the same order, and on a 1e-3 kg m^2 wrist a
  disturbance of 3e-3 N m instead of the paper's 1 N m.
- Actuator limits: the model's effort limits, where it gives them all.
- Hbar of A5 and A5R: tde_design.design_hbar on this scenario, and its margin.
- A1's and CTC's gains where Table 1's (and CTC's defaults) do not fit the arm, from the
  uncertainty rho_i (rad/s^2, `uncertainty`): with Hhat = c H, eqs (45)-(46) in eq (1) give
  sdot = L - c M0 sign(s) - c M1 s with the lumped term
  L = (1 - c)(qddot_d + C0 edot) + H^-1 ((1 - c)(V qdot + g) + f - d); rho_i is the largest
  |L_i| along the reference (e = edot = 0). A1's reaching condition needs c M0 > rho_i:
  M0_i = max(10, 2 rho_i / c). Sampled every T, the sign term holds s only to a band: it
  moves s by c M0 T per sample, and inside that band the mean of s is free up to half of
  it, so e = s / (p + C0) settles anywhere within c M0 T / (2 C0) (docs/paper-notes.md, "A1
  sampled"). C0 is the designer's (eq 45 asks only C0 > 0): C0_i = max(6, c M0_i T /
  (2 A1_BAND)) puts that band at A1_BAND = 2.5e-4 rad, a quarter of the 1e-3 rad a run
  must track to, with C0 T at most A1_C0_STEP (beyond it the file says A1 is not expected
  to track). CTC's offset is about rho_i / kp: kp_i = max(900, rho_i / 2e-4), kd_i =
  2 sqrt(kp_i) (critically damped), kp at most 1e5 (kp T^2 = 0.1 at 1 ms). A4, A5 and A5R
  keep Table 1's gains.
"""

from __future__ import annotations

import math

import numpy as np

from ..errors import ScenarioError
from ..plant.arm_inspect import box, inspect_arm

INITIAL_ERROR = 0.05
MAX_AMPLITUDE = 0.2
LIMIT_MARGIN = 0.1
MIN_AMPLITUDE = 0.01
DURATION = 5.0
DISTURBANCE_SHAPE = (2.0, 1.0)
# The written file's first line starts so; `arm` replaces only a file that does.
WRITTEN_BY = "# Written by `fara-drake arm "
VISCOUS_RATE, COULOMB_RATE = 2.0, 0.01


def reference_of(joints) -> tuple[list[float], list[float], list[str]]:
    """(offset, amplitude, one note per joint) of the sinusoidal reference."""
    low, high = box(joints)
    offset, amplitude, notes = [], [], []
    for i, j in enumerate(joints):
        span = high[i] - low[i]
        room = 0.5 * span - LIMIT_MARGIN * span - INITIAL_ERROR
        by_speed = 0.5 * j.velocity if math.isfinite(j.velocity) else math.inf
        a = min(MAX_AMPLITUDE, by_speed, room)
        if a < MIN_AMPLITUDE:
            raise ScenarioError(
                f"joint {j.name!r}: its range [{j.lower:.3g}, {j.upper:.3g}] "
                f"and velocity limit {j.velocity:.3g} rad/s leave an amplitude "
                f"of {a:.3g} rad (< {MIN_AMPLITUDE:g}) for a reference"
            )
        offset.append(float(0.5 * (low[i] + high[i])))
        amplitude.append(float(a if i % 2 == 0 else -a))
        why = {
            MAX_AMPLITUDE: "the paper's 0.2 rad",
            by_speed: "half the velocity limit",
            room: "the range less its margin",
        }[a]
        notes.append(
            f"{j.name}: centre of [{low[i]:.3g}, {high[i]:.3g}], amplitude {a:.3g} rad ({why})"
        )
    return offset, amplitude, notes


def draft(arm, joints, sizes=None):
    """The scenario without forces (sizes None) or with them sized by J (`sizes`)."""
    from ..plant.forces import DisturbanceSpec, FrictionSpec
    from ..plant.references import ReferenceSpec
    from .scenario import Scenario

    offset, amplitude, _ = reference_of(joints)
    q0 = tuple(c - INITIAL_ERROR for c in offset)
    reference = ReferenceSpec("sinusoidal", tuple(offset), tuple(amplitude))
    if sizes is None:
        disturbance, friction = DisturbanceSpec(enabled=False), FrictionSpec(enabled=False)
    else:
        disturbance, friction = sized_forces(sizes)
    return Scenario(
        "arm",
        reference,
        q0,
        duration=DURATION,
        arm=arm,
        disturbance=disturbance,
        friction=friction,
    )


def sized_forces(J):
    """d(t) and f(qdot) sized by each joint's largest inertia J_i (module docstring)."""
    from ..plant.forces import DisturbanceSpec, FrictionSpec

    rows = tuple(tuple(float(J_i * a) for a in DISTURBANCE_SHAPE) for J_i in J)
    return (
        DisturbanceSpec(amplitudes=rows),
        FrictionSpec(
            viscous=tuple(float(VISCOUS_RATE * J_i) for J_i in J),
            coulomb=tuple(float(COULOMB_RATE * J_i) for J_i in J),
        ),
    )


A1_M0, A1_C0, A1_BAND, A1_C0_STEP = 10.0, 6.0, 2.5e-4, 0.5
CTC_KP, CTC_OFFSET, CTC_KP_MAX = 900.0, 2e-4, 1e5


def uncertainty(scenario, plant) -> np.ndarray:
    """rho_i of the module docstring, per joint (rad/s^2), on `plant` (the arm's)."""
    context = plant.CreateDefaultContext()
    c = scenario.model_uncertainty
    rho = np.zeros(scenario.num_joints)
    for t in np.linspace(0.0, scenario.duration, 201):
        q, v, a = scenario.reference.evaluate(t)
        plant.SetPositions(context, q)
        plant.SetVelocities(context, v)
        bias = plant.CalcBiasTerm(context) - plant.CalcGravityGeneralizedForces(context)
        d = scenario.disturbance.value(t) if scenario.disturbance.enabled else 0.0
        torque = (1 - c) * bias - d + scenario.friction.value(v)
        rho = np.maximum(
            rho, np.abs(np.linalg.solve(plant.CalcMassMatrix(context), torque) + (1 - c) * a)
        )
    return rho


def a1_band(M0, C0, c: float, period: float) -> np.ndarray:
    """c M0 T / (2 C0) (rad): how far the sampled sign term of eq (46) leaves e free."""
    return c * np.asarray(M0, dtype=float) * period / (2.0 * np.asarray(C0, dtype=float))


def sized_gains(rho, c: float, period: float) -> dict:
    """{method: {gain: per-joint values}} for A1 and CTC (module docstring)."""
    M0 = np.maximum(A1_M0, 2.0 * rho / c)
    C0 = np.clip(np.maximum(A1_C0, c * M0 * period / (2.0 * A1_BAND)), None, A1_C0_STEP / period)
    kp = np.clip(np.maximum(CTC_KP, rho / CTC_OFFSET), None, CTC_KP_MAX)
    return {
        "A1": {"M0": M0, "C0": C0},
        "CTC": {"kp": kp, "kd": 2.0 * np.sqrt(kp)},
    }


class ArmScenario:
    """The report, the sized scenario, the TDE design and its explanation, computed once."""

    def __init__(self, arm):
        from ..plant.tde_design import design_hbar, explain_shortfall, visited_dynamics

        self.report = inspect_arm(arm)
        if not self.report.fully_actuated:
            raise ScenarioError(
                f"arm.urdf = {arm.urdf!r}: joint {self.report.unactuated[0]!r} "
                f"has no actuator ({len(self.report.unactuated)} of "
                f"{len(self.report.joints)} joints unactuated); no scenario "
                f"for the methods, which need every joint actuated"
            )
        joints = self.report.joints
        dynamics = visited_dynamics(draft(arm, joints))
        self.inertia = np.max(np.diagonal(dynamics.H, axis1=1, axis2=2), axis=0)
        self.scenario = draft(arm, joints, self.inertia)
        from ..plant.arm_inspect import build_plant

        self.rho = uncertainty(self.scenario, build_plant(arm))
        self.gains = sized_gains(
            self.rho, self.scenario.model_uncertainty, self.scenario.control_period
        )
        self.design = design_hbar(dynamics)
        self.shortfall = None
        if not self.design.check.meets_margin:
            reflected = [j.rotor_inertia * j.gear_ratio**2 for j in joints]
            self.shortfall = explain_shortfall(dynamics, reflected)
        self.notes = reference_of(joints)[2]

    def toml(self) -> str:
        """The scenario file, with every choice as a comment."""
        return "\n".join(_toml_lines(self)) + "\n"


def _fmt(values) -> str:
    return "[" + ", ".join(repr(float(f"{x:.6g}")) for x in values) + "]"


# Long: the written file in order, each value beside its comment (a template, one piece).
def _toml_lines(s: ArmScenario) -> list[str]:
    from ..plant.tde_design import TDE_MARGIN

    sc, joints, d = s.scenario, s.report.joints, s.design
    effort = [j.effort for j in joints]
    lines = [
        f"{WRITTEN_BY}{s.report.source}`",
        "# (fara_drake/config/arm_scenario.py).",
        f'name = "{_name(s.report.source)}"',
        f"duration = {DURATION}",
        f"# q0 = q_d(0) - {INITIAL_ERROR} rad on every joint: the initial error.",
        f"q0 = {_fmt(sc.q0)}",
        "",
        "[arm]",
        f"urdf = {_quote(sc.arm.urdf if '://' in sc.arm.urdf else sc.arm.path)}",
    ]
    if sc.arm.base_link:
        lines.append(f"base_link = {_quote(sc.arm.base_link)}")
    if sc.arm.hold:
        lines.append("hold = [" + ", ".join(_quote(h) for h in sc.arm.hold) + "]")
    if sc.arm.packages:
        lines.append("packages = [" + ", ".join(_quote(p) for p in sc.arm.packages) + "]")
    lines += ["", "# q_d = offset + amplitude sin(t), per joint:"]
    lines += [f"#   {note}" for note in s.notes]
    lines += [
        "[reference]",
        'kind = "sinusoidal"',
        f"offset = {_fmt(sc.reference.offset)}",
        f"amplitude = {_fmt(sc.reference.amplitude)}",
        "frequency = 1.0",
        "",
        f"# J = largest H_ii over the visited q: {_fmt(s.inertia)} kg m^2.",
        "# d_i(t) = J_i (2 sin t + sin 2t): a peak of 3 rad/s^2 on each joint's inertia.",
        "[disturbance]",
        "amplitudes = [" + ", ".join(_fmt(row) for row in sc.disturbance.amplitudes) + "]",
        "",
        "# f_i = 2 J_i qdot + 0.01 J_i sign(qdot), added to the model's own damping.",
        "[friction]",
        f"viscous = {_fmt(sc.friction.viscous)}",
        f"coulomb = {_fmt(sc.friction.coulomb)}",
        "",
    ]
    if all(math.isfinite(e) and e > 0 for e in effort):
        lines += [
            "# The model's effort limits (N m) as actuator limits.",
            "[perturbations]",
            f"torque_limit = {_fmt(effort)}",
            "",
        ]
    else:
        lines += ["# The model gives no effort limit on some joint: no actuator limits.", ""]
    lines += [
        "# Hbar: the diagonal that minimises max ||I - H(q)^-1 Hbar||_2 over the visited "
        "q (Remark 5):",
        f"# worst {d.check.worst:.4f} at {d.check.where()}; the margin "
        f"asks <= {TDE_MARGIN} ({'met' if d.check.meets_margin else 'NOT met'}).",
    ]
    if s.shortfall is not None:
        lines += [
            f"# Why: {s.shortfall.text()}.",
            "# `fara-drake run` refuses A5 and A5R on this file until that is fixed.",
        ]
    for method in ("A5", "A5R"):
        lines += [f"[params.{method}]", f"Hbar = {_fmt(d.hbar)}"]
    lines += [
        "",
        f"# Uncertainty rho = {_fmt(s.rho)} rad/s^2 along the reference (what Hhat = "
        f"{sc.model_uncertainty:g} H leaves, with d and f).",
        *_a1_lines(s),
        "# CTC: offset rho_i / kp_i <= 2e-4 rad, kp >= 900 and <= 1e5, kd = 2 sqrt(kp).",
        "[params.CTC]",
        f"kp = {_fmt(s.gains['CTC']['kp'])}",
        f"kd = {_fmt(s.gains['CTC']['kd'])}",
    ]
    return lines


def _a1_lines(s: ArmScenario) -> list[str]:
    """[params.A1] with where each number comes from (module docstring)."""
    sc, gains = s.scenario, s.gains["A1"]
    c, period = sc.model_uncertainty, sc.control_period
    band = a1_band(gains["M0"], gains["C0"], c, period)
    lines = [
        "# A1: M0_i = max(10, 2 rho_i / c), its reaching condition c M0 > rho_i with a factor 2.",
        f"# C0_i = max(6, c M0_i T / (2 x {A1_BAND:g})): sampled every T = {period:g} s, the "
        "sign term leaves",
        f"# e free within c M0 T / (2 C0) = {_fmt(band)} rad (C0 T <= {A1_C0_STEP:g}).",
    ]
    if np.any(band > A1_BAND * (1 + 1e-9)):
        worst = int(np.argmax(band))
        lines.append(
            f"# A1 is not expected to track here: joint {worst + 1}'s band {band[worst]:.3g} "
            f"rad needs C0 T > {A1_C0_STEP:g} (a shorter control_period, or a smaller rho)."
        )
    return [
        *lines,
        "[params.A1]",
        f"M0 = {_fmt(gains['M0'])}",
        f"C0 = {_fmt(gains['C0'])}",
    ]


def _quote(text: str) -> str:
    return '"' + str(text).replace("\\", "\\\\").replace('"', '\\"') + '"'


def _name(source: str) -> str:
    from pathlib import Path

    stem = Path(str(source).split("://")[-1]).stem
    return "".join(c if c.isalnum() or c in "-_" else "-" for c in stem) or "arm"
