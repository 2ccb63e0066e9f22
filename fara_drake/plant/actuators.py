"""Actuators as scenario data: what turns the controller's torque command into the torque
the joints receive. Every effect is off by default, so the paper's cases are unchanged.

The chain, sampled at the control period T like the controllers:

    command -> limit -> slew-rate limit -> first-order lag -> plant

in the order a servo drive applies them: the drive clamps its current (torque) reference
to the configured limit (`perturbations.torque_limit`), the current can rise only so fast
(`actuators.slew_rate`), and the current loop follows its reference with a lag
(`actuators.lag`, the loop's time constant). Clamping first keeps the slew and lag states
inside the limits (no windup inside the actuator), so the plant never gets more than the
limit. The slew limit acts per control period: the torque over [t_k, t_k+1) differs from
the one over [t_k-1, t_k) by at most slew_rate T. The lag is the exact sampling of
tau' = (u - tau) / lag for a command held over each period, and the plant receives its
average over the period (so the impulse each period delivers is exact).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from pydrake.systems.framework import BasicVector, LeafSystem
from pydrake.systems.primitives import LinearSystem, Saturation

from ..errors import ScenarioError


class ActuatorError(ScenarioError):
    """A bad actuator field; the message names it, its value and the rule."""


def _positive_values(name: str, values) -> None:
    for i, value in enumerate(values):
        if (
            isinstance(value, bool)
            or not isinstance(value, (int, float))
            or not (math.isfinite(value) and value > 0)
        ):
            raise ActuatorError(f"{name}[{i}] = {value!r}: must be a positive number")


@dataclass(frozen=True)
class ActuatorSpec:
    """- slew_rate: largest rate of change of each joint's torque (N m/s), one value for
      all joints or one each; () for none;
    - lag: time constant (s) of each joint's first-order torque response; () for none.
    (The torque limit itself stays `perturbations.torque_limit`.)"""

    slew_rate: tuple[float, ...] = ()
    lag: tuple[float, ...] = ()

    def __post_init__(self):
        for name in ("slew_rate", "lag"):
            values = getattr(self, name)
            if not isinstance(values, tuple):
                raise ActuatorError(f"actuators.{name} = {values!r}: expected a list of numbers")
            _positive_values(f"actuators.{name}", values)

    @property
    def active(self) -> bool:
        return bool(self.slew_rate or self.lag)


def per_joint(name: str, values, n: int) -> np.ndarray:
    """1 or n values as an n-vector; anything else is an ActuatorError naming `name`."""
    if len(values) not in (1, n):
        raise ActuatorError(f"{name} has {len(values)} values; give 1 or {n} (one per joint)")
    return np.broadcast_to(np.asarray(values, dtype=float), (n,)).copy()


def add_actuators(builder, torque_port, spec: ActuatorSpec, torque_limit, n: int, period: float):
    """Adds the chain after `torque_port` (the controller's command); returns the port of
    the torque the plant receives (`torque_port` itself when nothing is on)."""
    port = torque_port
    limit = per_joint("perturbations.torque_limit", torque_limit, n) if len(torque_limit) else None
    if spec.slew_rate:
        rate = per_joint("actuators.slew_rate", spec.slew_rate, n)
        slew = builder.AddNamedSystem("actuator_slew", SlewRateLimiter(rate, period, limit))
        builder.Connect(port, slew.get_input_port())
        port = slew.get_output_port()
    elif limit is not None:
        clamp = builder.AddNamedSystem("actuator_limits", Saturation(-limit, limit))
        builder.Connect(port, clamp.get_input_port())
        port = clamp.get_output_port()
    if spec.lag:
        lag = builder.AddNamedSystem(
            "actuator_lag", sampled_lag(per_joint("actuators.lag", spec.lag, n), period)
        )
        builder.Connect(port, lag.get_input_port())
        port = lag.get_output_port()
    return port


def lag_coefficients(time_constant: np.ndarray, period: float):
    """(a, c): x_k+1 = a x_k + (1 - a) u_k samples tau' = (u - tau)/time_constant for u held
    over a period; the average over that period is c x_k + (1 - c) u_k."""
    a = np.exp(-period / time_constant)
    return a, time_constant / period * (1.0 - a)


def sampled_lag(time_constant: np.ndarray, period: float) -> LinearSystem:
    """The first-order lag as a native discrete LinearSystem: state = the torque at the
    last sample instant, output = its average over the current period (direct feedthrough,
    so the lag adds no sample of delay)."""
    a, c = lag_coefficients(time_constant, period)
    return LinearSystem(
        np.diag(a), np.diag(1.0 - a), np.diag(c), np.diag(1.0 - c), time_period=period
    )


class SlewRateLimiter(LeafSystem):
    """Input `command`, output `torque`: the command clamped to +/- `limit` (if given),
    then moved from the previous period's torque by at most rate T.

    State: the torque of the period that just ended, updated every period; the output is
    computed from it and the held command (cached: no work at integrator stages)."""

    def __init__(self, rate: np.ndarray, period: float, limit: np.ndarray | None = None):
        super().__init__()
        n = len(rate)
        self._step = (np.asarray(rate, dtype=float) * period).tolist()
        self._limit = None if limit is None else np.asarray(limit, dtype=float).tolist()
        self._command = self.DeclareVectorInputPort("command", n)
        self._held = self.DeclareDiscreteState(n)
        self.DeclareVectorOutputPort(
            "torque",
            n,
            self._calc_output,
            prerequisites_of_calc={
                self.input_port_ticket(self._command.get_index()),
                self.discrete_state_ticket(self._held),
            },
        )
        self.DeclarePeriodicDiscreteUpdateEvent(period, 0.0, self._update)

    def limited(self, command, previous):
        """The torque for one period, as lists of floats."""
        if self._limit is not None:
            command = [min(max(u, -L), L) for u, L in zip(command, self._limit)]
        return [p + min(max(u - p, -d), d) for u, p, d in zip(command, previous, self._step)]

    def _torque(self, context):
        return self.limited(
            self._command.Eval(context).tolist(),
            context.get_discrete_state(self._held).get_value().tolist(),
        )

    def _calc_output(self, context, output: BasicVector):
        output.SetFromVector(self._torque(context))

    def _update(self, context, discrete_state):
        discrete_state.get_mutable_vector(self._held).SetFromVector(self._torque(context))
