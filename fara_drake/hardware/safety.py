"""The arm driver's safety, as a sampled system: command latch, clamping, watchdog, range stop.

`DriverLatch` samples every control period T (the rate at which a real driver takes a
new command, e.g. a 1 kHz servo loop) and holds its torque over [t_k, t_k+1):

- latch: the torque of the newest command received (Drake's `IiwaCommandReceiver` gives it
  and its time stamp). The command's stamp says for which t it was computed
  (fara_drake/hardware/link.py); its age (t_k - stamp) / T is 0 when it arrived in time
  and >= 1 when the driver holds an older command (a deadline miss). A command stamped for
  a later sample is not due yet: the latch holds what it held. That happens only at the
  start, where `serve` answers the first status with the commands for t_0 and t_1 at once
  and both can arrive before the first latch; `start` sets the held command to the first
  one received, so the arm applies the command for t_0 over [t_0, t_1), as the in-process
  run does (docs/hardware.md, "The start");
- clamping: each joint's torque is clamped to its effort limit (the URDF's);
- watchdog: when no new command has arrived for `watchdog` seconds, the torque is zero
  from that sample on and the driver stops (`STOP_WATCHDOG`, the time recorded);
- range stop: when a joint's measured position leaves its range [lower, upper] (the
  URDF's limits), the torque is zero from that sample on and the driver stops
  (`STOP_RANGE`, the time and joint recorded).

A stop is final: the torque stays zero (`fara-drake plant` then ends the run, as a real
arm's brakes hold it where it is).
"""

from __future__ import annotations

import math

import numpy as np
from pydrake.systems.framework import LeafSystem

from ..errors import InputError

STOP_NONE, STOP_WATCHDOG, STOP_RANGE = 0, 1, 2
# The `watch` state: [stamp of the newest command, time it was first latched, stop kind,
# stop time, stop joint (1-based), periods with a clamped torque, periods with a miss].
WATCH_SIZE = 7


class DriverLatch(LeafSystem):
    """Inputs `torque` (n, the newest command's torque), `command_time` (1, its stamp, s),
    `state` ([q; qdot] of the arm, for the range check). Outputs `torque` (n, held over the
    period), `command_age` (1, periods) and `watch` (WATCH_SIZE, see above): all state
    outputs, so nothing is computed at the integrator's stages."""

    def __init__(self, n: int, period: float, effort_limit, lower, upper, watchdog: float):
        super().__init__()
        if not (math.isfinite(watchdog) and watchdog >= period):
            raise InputError(
                f"watchdog = {watchdog!r}: must be at least one control period ({period:g} s)"
            )
        self.n, self.period, self.watchdog = n, period, watchdog
        self._limit = np.asarray(effort_limit, dtype=float).tolist()
        self._lower = np.asarray(lower, dtype=float).tolist()
        self._upper = np.asarray(upper, dtype=float).tolist()
        self._torque_in = self.DeclareVectorInputPort("torque", n)
        self._time_in = self.DeclareVectorInputPort("command_time", 1)
        self._state_in = self.DeclareVectorInputPort("state", 2 * n)
        self._tau = self.DeclareDiscreteState(n)
        self._age = self.DeclareDiscreteState(1)
        self._watch = self.DeclareDiscreteState(np.array([-1.0, 0.0, 0, 0, 0, 0, 0]))
        self.DeclareStateOutputPort("torque", self._tau)
        self.DeclareStateOutputPort("command_age", self._age)
        self.DeclareStateOutputPort("watch", self._watch)
        self.DeclarePeriodicDiscreteUpdateEvent(period, 0.0, self._update)

    def step(self, t: float, torque, command_time: float, q, watch, previous=None):
        """(torque, age, watch) for the sample at t; lists of floats. `previous`: the
        torque held over the last period (zeros when not given)."""
        stamp, fresh_at, kind, when, joint, clamped, missed = watch
        if kind == STOP_NONE:
            if command_time > t + 0.5 * self.period:  # for a later sample: not due yet
                torque, command_time = previous or [0.0] * self.n, stamp
            if command_time != stamp:
                stamp, fresh_at = command_time, t
            out = [
                i
                for i, (a, lo, hi) in enumerate(zip(q, self._lower, self._upper))
                if not lo <= a <= hi
            ]
            if out:
                kind, when, joint = STOP_RANGE, t, out[0] + 1
            elif t - fresh_at >= self.watchdog - 1e-9 * self.period:
                kind, when = STOP_WATCHDOG, t
        if kind != STOP_NONE:
            return [0.0] * self.n, [0.0], [stamp, fresh_at, kind, when, joint, clamped, missed]
        held = [min(max(u, -L), L) for u, L in zip(torque, self._limit)]
        clamped += held != list(torque)
        age = round((t - stamp) / self.period)
        missed += age >= 1
        return held, [float(age)], [stamp, fresh_at, kind, when, joint, clamped, missed]

    def _update(self, context, discrete_state):
        watch = context.get_discrete_state(self._watch).get_value().tolist()
        q = self._state_in.Eval(context).tolist()[: self.n]
        tau, age, watch = self.step(
            context.get_time(),
            self._torque_in.Eval(context).tolist(),
            float(self._time_in.Eval(context)[0]),
            q,
            watch,
            context.get_discrete_state(self._tau).get_value().tolist(),
        )
        discrete_state.get_mutable_vector(self._tau).SetFromVector(tau)
        discrete_state.get_mutable_vector(self._age).SetFromVector(age)
        discrete_state.get_mutable_vector(self._watch).SetFromVector(watch)

    def start(self, root_context, torque, command_time: float) -> None:
        """Before the first latch: the held command is the first one received (`torque`,
        stamped `command_time`), latched at the start."""
        own = self.GetMyMutableContextFromRoot(root_context)
        own.SetDiscreteState(int(self._tau), np.asarray(torque, dtype=float))
        watch = own.get_discrete_state(self._watch).get_value().copy()
        watch[0], watch[1] = command_time, root_context.get_time()
        own.SetDiscreteState(int(self._watch), watch)

    def watch(self, root_context) -> list:
        """The `watch` state in a root context of the diagram this system is in."""
        own = self.GetMyContextFromRoot(root_context)
        return own.get_discrete_state(self._watch).get_value().tolist()
