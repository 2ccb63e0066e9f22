"""Checks made before any simulation starts: values whose use would overflow, and the cost
of what was asked.

Every field of a scenario is checked for its type, sign and finiteness where it is loaded
(fara_drake.config.scenario). Some finite values still overflow once used (a disturbance scale of
1e308 times its amplitudes is inf; a payload of 1e308 kg makes Drake's inertia inf), and
the run would then be reported as diverged although nothing diverged: the input was bad.
`check_inputs` rejects those with the field, its value and the rule. Its bounds are far
beyond anything physical, and each says why it is there. `check_buildable` also runs the
control law's first sample, so a gain that overflows it (a = 1e308) is refused naming the
parameters that differ from the defaults.

`run_cost` estimates what a run costs (integration steps, CPU seconds, memory for its
logs); `check_cost` refuses work above `MAX_CPU_SECONDS` unless asked with --yes, and
work whose logs cannot fit in memory in any case.
"""

from __future__ import annotations

import dataclasses
import math
import os
from dataclasses import dataclass

import numpy as np

from ..errors import InputError, ParameterError, ScenarioError, SimulationDiverged, UsageError
from .diagram import build_diagram
from .guard import POSITION_LIMIT, VELOCITY_LIMIT
from .metrics import RMSE_START
from .simulator import initial_simulator

MAX_TORQUE = 1e6  # N m: about 700x the FARA AT2's effort limits
MAX_MODEL_FACTOR = 100.0  # the nominal model is the arm with every inertia times this
MAX_PAYLOAD = 1e4  # kg
MAX_NOISE_Q = 1.0  # rad (std)
MAX_NOISE_V = 100.0  # rad/s (std)
MAX_VISCOUS = 1e6  # N m s/rad
MIN_COULOMB_WIDTH = 1e-12  # rad/s: 1 / width is the gain of the smoothed sign
REFERENCE_SAMPLES = 2001

SECONDS_PER_STEP = 6e-5  # one integration step of the 3-joint arm with a Python controller
MAX_CPU_SECONDS = 6000.0  # about 1e8 steps: started without --yes up to this
BYTES_PER_LOGGED_VALUE = 8 * 4  # logs, their copy in a Trajectory, the CSV text


def _fail(field: str, value, rule: str):
    raise ScenarioError(f"{field} = {value:g}: {rule}")


def check_inputs(scenario, params=None) -> None:
    """Raises ScenarioError for a value that is finite but overflows once used."""
    _check_bound(
        "model_uncertainty",
        scenario.model_uncertainty,
        MAX_MODEL_FACTOR,
        "the nominal model is the arm with every inertia scaled by it (paper: 0.9)",
    )
    _check_disturbance(scenario)
    _check_friction(scenario.friction)
    p = scenario.perturbations
    _check_bound("perturbations.payload", p.payload, MAX_PAYLOAD, "kg")
    _check_bound(
        "perturbations.noise_q",
        p.noise_q,
        MAX_NOISE_Q,
        "rad; more is no measurement of a joint angle",
    )
    _check_bound("perturbations.noise_v", p.noise_v, MAX_NOISE_V, "rad/s")
    _check_tde_delays(scenario, params)
    _check_reference(scenario)


def _check_friction(f) -> None:
    _check_bound("friction.viscous", float(np.max(f.viscous)), MAX_VISCOUS, "N m s/rad")
    _check_bound("friction.coulomb", float(np.max(f.coulomb)), MAX_TORQUE, "N m")
    if 0 < f.coulomb_width < MIN_COULOMB_WIDTH:
        _fail(
            "friction.coulomb_width",
            f.coulomb_width,
            f"must be 0 (the exact sign) or >= {MIN_COULOMB_WIDTH:g} rad/s (its inverse is "
            f"the gain of the smoothed sign, which must stay finite)",
        )


def _check_tde_delays(scenario, params) -> None:
    """The TDE delay (the perturbation's, and a method's own j) fits in the run."""
    delays = [("perturbations.tde_delay", scenario.perturbations.tde_delay)]
    delay = dict(params.as_dict()).get("j") if params is not None else None
    if isinstance(delay, float):
        delays.append((f"params.{params.method}.j", delay))
    for field, value in delays:
        if value > scenario.duration:
            _fail(
                field,
                value,
                f"must not exceed duration = {scenario.duration:g} s (TDE would see no "
                f"delayed sample of this run)",
            )


def check_window(scenario) -> None:
    """The metrics' window t >= RMSE_START (sim/metrics.py) must hold two control samples
    (the chattering index is a mean of sample-to-sample differences): refused before the
    run, naming duration and control_period, rather than after it."""
    period, start = scenario.control_period, RMSE_START
    if scenario.duration <= start:
        raise UsageError(
            f"duration = {scenario.duration:g}: the RMSE window starts at "
            f"{start:g} s, so a run must be longer"
        )
    first = math.ceil((start - 1e-12) / period - 1e-9)  # the samples are t = k period
    count = math.floor(scenario.duration / period + 1e-9) - first + 1
    if count < 2:
        raise UsageError(
            f"duration = {scenario.duration:g} with control_period = {period:g}: the "
            f"metrics' window t >= {start:g} s holds {max(count, 0)} control sample(s) and "
            f"the chattering index needs 2; run at least {(first + 1) * period:g} s"
        )


def check_fits(scenario, params) -> None:
    """A built-in method's parameters fit the scenario as its controller reads them, found
    without building it: each parameter given per joint has one value per joint of the arm
    (`ControllerParams.per_joint`), and A5's (A5R's) TDE delay j is a whole number of
    control periods (eqs 33-34, `delay_samples`). Raises ParameterError, the controller's
    own message."""
    from ..controllers.a5_mf_nfxtsmc import delay_samples

    if params is None:
        return
    for f in dataclasses.fields(params):
        if f.metadata.get("rule") is not None and np.ndim(getattr(params, f.name)) == 1:
            params.per_joint(f.name, scenario.num_joints)
    if {"j", "P"} <= set(params.as_dict()):
        delay_samples(params.method, params.j, scenario.control_period)


def check_buildable(scenario, controller: str, params=None) -> None:
    """Composes the closed loop and runs it over half a control period (its first sample,
    about a millisecond), so a URDF that does not load, a missing link, a parameter a
    controller refuses or one that overflows its law is found before a run starts. Raises
    InputError (or ControllerFailure for a user's factory that fails)."""
    check_inputs(scenario, params)
    parts = build_diagram(scenario, controller, params)
    from ..plant.limits import JointLimits, check_start

    check_start(scenario, JointLimits.of_plant(parts.plant), VELOCITY_LIMIT)
    _check_first_sample(scenario, parts, params)


def _check_first_sample(scenario, parts, params) -> None:
    """A finite gain can still overflow the control law (a = 1e308): its first torque,
    at t = 0 and the initial state, is not finite. That is bad input, refused here, not a
    run that 'diverged' at t = 0. (A finite torque, however large, is the run's to report:
    the actuators and Drake's effort limits clip what reaches the joints.)"""
    from ..controllers.base import SampledController

    if not isinstance(parts.controller, SampledController):
        return
    simulator = initial_simulator(scenario, parts)
    simulator.set_target_realtime_rate(0.0)  # a check, never held back to wall-clock time
    try:
        simulator.AdvanceTo(0.5 * scenario.control_period)
    except SimulationDiverged as err:
        if err.time > 0:
            return
        changed = _changed_params(params)
        error = ParameterError if changed else ScenarioError
        cause = (
            f"with {changed}"
            if changed
            else "with its default parameters, from this initial state"
        )
        raise error(
            f"{parts.controller_name}: its first torque (t = 0) on joint {err.joint} is "
            f"not finite, {cause}: the parameters must keep the control law finite (a "
            f"finite value can still overflow it)"
        ) from None
    except Exception:  # anything else is the run's to report, as it reports it
        return


def _changed_params(params) -> str:
    """'a = 1e+308 (default 6)' for each parameter that differs from its default."""
    if params is None:
        return ""
    from ..controllers.params import show_value

    return ", ".join(
        f"{k} = {show_value(v)} (default {show_value(d)})"
        for k, (v, d) in params.changed().items()
    )


def _check_bound(field, value, bound, why):
    if not abs(value) <= bound:
        _fail(field, value, f"must be at most {bound:g} ({why})")


def _check_disturbance(scenario) -> None:
    d = scenario.disturbance
    if not d.enabled:
        return
    with np.errstate(all="ignore"):
        peak = abs(d.scale) * np.abs(np.asarray(d.amplitudes, dtype=float)).sum(axis=1)
    if not np.all(peak <= MAX_TORQUE):
        joint = int(np.argmax(~(peak <= MAX_TORQUE)))
        _fail(
            "disturbance.scale",
            d.scale,
            f"d(t) on joint {joint + 1} would reach {float(peak[joint]):.3g} N m; at most "
            f"{MAX_TORQUE:g} N m is simulated (beyond, only floating-point overflow is measured)",
        )


UNUSED_REFERENCE_FIELDS = {"exponential": ("frequency", "phase"), "sinusoidal": ("rate",)}


def _check_reference(scenario) -> None:
    """A field the reference's kind does not use keeps its default (never silently
    ignored); q_d, qdot_d, qddot_d stay finite over the run, and q_d and qdot_d inside
    the limits of the divergence guard (a reference beyond them is a run that must
    'diverge')."""
    ref = scenario.reference
    defaults = {f.name: f.default for f in dataclasses.fields(ref)}
    for name in UNUSED_REFERENCE_FIELDS.get(ref.kind, ()):
        if getattr(ref, name) != defaults[name]:
            _fail(
                f"reference.{name}",
                getattr(ref, name),
                f"a {ref.kind} reference does not use it (leave it at {defaults[name]:g})",
            )
    t = np.linspace(0.0, scenario.duration, REFERENCE_SAMPLES)[:, None]
    with np.errstate(all="ignore"):
        values = scenario.reference.evaluate(t)
    names = ("q_d", "qdot_d", "qddot_d")
    limits = (POSITION_LIMIT, VELOCITY_LIMIT, math.inf)
    for name, value, limit in zip(names, values, limits):
        value = np.broadcast_to(value, (len(t), scenario.num_joints))
        bad = ~(np.abs(value) <= limit) | ~np.isfinite(value)
        if bad.any():
            k, j = np.argwhere(bad)[0]
            rule = (
                "is not finite"
                if not np.isfinite(value[k, j])
                else f"is beyond the divergence guard's limit {limit:g}"
            )
            raise ScenarioError(
                f"reference: {name} on joint {j + 1} = {value[k, j]:.3g} at "
                f"t = {float(t[k, 0]):.3g} s {rule} (reference.kind = "
                f"{scenario.reference.kind!r}; check its amplitude, offset, "
                f"rate or frequency)"
            )


# ---------------------------------------------------------------------------- the cost


@dataclass(frozen=True)
class Cost:
    steps: float  # integration steps
    seconds: float  # CPU seconds (or wall seconds held back by a real-time rate)
    bytes: float  # memory for one run's logs


def run_cost(scenario) -> Cost:
    """Integration steps = duration / min(simulator.max_step_size, control_period) (an
    error-controlled run takes at least these), at SECONDS_PER_STEP each; a
    simulator.target_realtime_rate holds a run back to duration / rate seconds."""
    step = min(scenario.simulator.max_step_size, scenario.control_period)
    steps = scenario.duration / step
    seconds = steps * SECONDS_PER_STEP
    rate = scenario.simulator.target_realtime_rate
    if rate > 0:
        seconds = max(seconds, scenario.duration / rate)
    samples = scenario.duration / scenario.control_period + 2
    return Cost(steps, seconds, samples * 7 * scenario.num_joints * BYTES_PER_LOGGED_VALUE)


def describe(scenario) -> str:
    s = scenario.simulator
    text = (
        f"duration = {scenario.duration:g} s, simulator.max_step_size = {s.max_step_size:g} s, "
        f"control_period = {scenario.control_period:g} s"
    )
    if s.target_realtime_rate > 0:
        text += f", simulator.target_realtime_rate = {s.target_realtime_rate:g}"
    return text


def physical_memory() -> float:
    try:
        return float(os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_PHYS_PAGES"))
    except (ValueError, OSError, AttributeError):
        return 16e9


def check_cost(cost: Cost, what: str, yes: bool = False) -> None:
    """Raises InputError if `cost` is more than fara-drake starts without asking (unless
    `yes`), or more memory than the machine has (in any case). `what` names the work and
    the fields that set its size."""
    memory = physical_memory()
    if not cost.bytes <= 0.5 * memory:
        raise InputError(
            f"{what}: one run would log about {_size(cost.bytes)}, more than half "
            f"of this machine's {_size(memory)} of memory; shorten the run or "
            f"lengthen control_period"
        )
    if yes or cost.seconds <= MAX_CPU_SECONDS:
        return
    raise InputError(
        f"{what}: about {cost.steps:.3g} integration steps, roughly "
        f"{_duration(cost.seconds)} of computing; fara-drake asks before starting "
        f"more than {_duration(MAX_CPU_SECONDS)}: pass --yes to run it anyway"
    )


def _duration(seconds: float) -> str:
    if seconds < 120:
        return f"{seconds:.0f} s"
    if seconds < 7200:
        return f"{seconds / 60:.0f} min"
    if seconds < 86400 * 365 * 100:
        return f"{seconds / 3600:.3g} h"
    return f"{seconds / (86400 * 365):.3g} years"


def _size(n: float) -> str:
    return f"{n / 1e9:.3g} GB" if n >= 1e9 else f"{n / 1e6:.3g} MB"


__all__ = [
    "check_inputs",
    "check_buildable",
    "run_cost",
    "check_cost",
    "Cost",
    "describe",
    "InputError",
]
