"""Running one scenario: integrator set-up, divergence guard, and the sampled record."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..config.scenario import Scenario, apply_overrides
from ..controllers.params import ControllerParams
from ..errors import (
    INTERRUPTIONS,
    ControllerExit,
    ControllerFailure,
    SimulationDiverged,
)
from ..plant.limits import JointLimits
from .diagram import build_diagram
from .guard import DivergenceGuard
from .preflight import check_inputs
from .simulator import initial_simulator


@dataclass
class Trajectory:
    """The run sampled every control period. Row k is time t_k = k T; tau[k] is the torque
    the controller computed at t_k and held over [t_k, t_k+1)."""

    scenario: Scenario
    controller: str
    t: np.ndarray
    q: np.ndarray
    v: np.ndarray
    q_d: np.ndarray
    v_d: np.ndarray
    a_d: np.ndarray
    tau: np.ndarray
    s: np.ndarray | None
    tau_applied: np.ndarray | None = None  # what the actuators delivered, if they change tau

    @property
    def e(self) -> np.ndarray:
        return self.q_d - self.q


def simulate(
    scenario: Scenario, controller, params: ControllerParams | None = None, *, meshcat=None
) -> Trajectory:
    """Simulates `scenario` under `controller` (a method name or a System, see
    `build_diagram`); raises SimulationDiverged on blow-up, ControllerFailure on a bug in
    a control law. With `meshcat`, the arm is drawn live (fara_drake.output.recording saves
    playbacks)."""
    *_, trajectory = simulate_stages(scenario, controller, params, meshcat=meshcat)
    return trajectory


def simulate_stages(
    scenario: Scenario,
    controller,
    params: ControllerParams | None = None,
    horizons=(),
    *,
    meshcat=None,
):
    """Like `simulate`, but pauses at each of `horizons` (s, before the end) to yield the
    trajectory so far, and yields the whole run last; a caller that stops iterating stops
    the run there (tuning prunes trials this way). Pauses fall on control samples, where
    the simulator stops anyway, so a paused run equals an unpaused one."""
    if params is None and isinstance(controller, str):
        params = resolve_params(scenario, controller)
    check_inputs(scenario, params)
    parts = build_diagram(scenario, controller, params, meshcat=meshcat)
    simulator = initial_simulator(scenario, parts)
    context = simulator.get_mutable_context()
    guard = DivergenceGuard(
        parts.plant,
        scenario.num_joints,
        scenario.control_period,
        JointLimits.of_plant(parts.plant),
        scenario.limits,
    )
    simulator.set_monitor(guard)
    period = scenario.control_period
    steps = int(round(scenario.duration / period))
    stops = sorted({int(round(h / period)) for h in horizons if 0 < round(h / period) < steps})
    _guarded(simulator.Initialize, guard, parts, context)
    for k in stops + [steps]:
        # One period past the stop, so the torque computed at t_k is in the log too.
        _guarded(lambda k=k: simulator.AdvanceTo((k + 1) * period), guard, parts, context)
        so_far = scenario if k == steps else scenario.replace(duration=k * period)
        yield _record(parts, context, so_far, parts.controller_name, k)


def _guarded(step, guard, parts, context) -> None:
    """Runs `step` (the simulator's Initialize or AdvanceTo), saying every failure as what
    it is."""
    try:
        step()
    except (SimulationDiverged, ControllerFailure, *INTERRUPTIONS):
        raise
    except SystemExit as err:  # a controller that tries to end the process
        from ..controllers import exit_call

        raise ControllerExit(
            parts.controller_name, exit_call(err), f"its law ran at t = {context.get_time():.4f} s"
        ) from None
    except RuntimeError as err:
        if guard.diverged is not None:
            raise guard.diverged from None
        if _raised_in_python(err):  # by a Python system, not by Drake's integrator
            raise ControllerFailure(parts.controller_name, context.get_time(), err) from err
        raise guard.explain(err, context) from None
    except BaseException as err:  # raised by a Python system: a user's controller has a bug
        raise ControllerFailure(parts.controller_name, context.get_time(), err) from err


def _raised_in_python(err: BaseException) -> bool:
    """Whether `err` came out of Python code the simulator called (a control law's
    update), not out of Drake's own C++ (the integrator): its traceback then goes on past
    the step's frames in this file, into that code."""
    tb = err.__traceback__
    while tb is not None:
        if tb.tb_frame.f_code.co_filename != __file__:
            return True
        tb = tb.tb_next
    return False


def resolve_params(scenario: Scenario, method: str, overrides: dict | None = None):
    """A method's parameters for a scenario: its [params.METHOD] (Table 1's defaults for
    the rest), `overrides` ({name: value}), then the TDE-delay perturbation (A5: j, and
    P >= 2 j). Raises ParameterError naming a bad one."""
    if overrides:
        scenario = apply_overrides(
            scenario, {f'params."{method}".{k}': v for k, v in overrides.items()}
        )
    params = scenario.params_for(method)
    delay = scenario.perturbations.tde_delay
    if delay > 0 and params is not None and {"j", "P"} <= set(params.as_dict()):
        params = params.with_overrides({"j": delay, "P": max(params.P, 2.0 * delay)})
    return params


def _record(parts, context, scenario, controller, steps) -> Trajectory:
    n = scenario.num_joints
    logs = {k: v.FindLog(context) for k, v in parts.loggers.items()}
    # Copies: the logs' buffers are reused while a paused run goes on.
    t = logs["state"].sample_times()[: steps + 1].copy()
    x = logs["state"].data()[:, : steps + 1].T.copy()
    r = logs["reference"].data()[:, : steps + 1].T.copy()
    # A logger at t_k sees the state before that instant's update: shift by one sample.
    tau = logs["torque"].data()[:, 1 : steps + 2].T.copy()
    s = (
        logs["sliding_surface"].data()[:, 1 : steps + 2].T.copy()
        if "sliding_surface" in logs
        else None
    )
    applied = (
        logs["applied_torque"].data()[:, 1 : steps + 2].T.copy()
        if "applied_torque" in logs
        else None
    )
    return Trajectory(
        scenario,
        controller,
        t,
        x[:, :n],
        x[:, n:],
        r[:, :n],
        r[:, n : 2 * n],
        r[:, 2 * n :],
        tau,
        s,
        applied,
    )
