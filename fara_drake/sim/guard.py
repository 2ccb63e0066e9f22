"""Stops a run that diverges, saying when and which joint: a Simulator monitor that checks
the plant state after every integration step, whatever the control period. Where the arm
has joint limits, they set the bounds (plant/limits.py): a joint beyond its range by
more than the scenario's margin stops the run as `JointLeftRange`."""

from __future__ import annotations

import numpy as np
from pydrake.systems.framework import EventStatus

from ..errors import JointLeftRange, SimulationDiverged

# Beyond these (rad, rad/s) a run is declared diverged; the paper's motions stay far below.
POSITION_LIMIT = 100.0
VELOCITY_LIMIT = 1000.0


class DivergenceGuard:
    """`simulator.set_monitor(guard)`: the Simulator calls it after every step; at every
    control sample (and every step once `period` is 0) a non-finite plant state or one
    beyond the limits stops the run. `diverged` then holds the SimulationDiverged to raise
    (the Simulator itself reports a monitor's failure as a RuntimeError)."""

    def __init__(self, plant, num_joints: int, period: float = 0.0, limits=None, spec=None):
        """`limits` (limits.JointLimits) and `spec` (limits.LimitSpec): the arm's own
        bounds; without them, +-POSITION_LIMIT and VELOCITY_LIMIT on every joint."""
        from ..plant.limits import JointLimits, LimitSpec, guard_bounds

        self._plant = plant
        n = num_joints
        infinite = np.full(n, np.inf)
        self._arm = limits or JointLimits(-infinite, infinite, infinite)
        self._spec = spec or LimitSpec()
        lower, upper, speed = guard_bounds(self._arm, self._spec, POSITION_LIMIT, VELOCITY_LIMIT)
        self._low, self._high = np.r_[lower, -speed], np.r_[upper, speed]
        self._limits = np.maximum(np.abs(self._low), self._high)
        self._period = period
        self._next = -np.inf
        self._ok = EventStatus.Succeeded()
        self._cached = (None, None)  # (root context, plant context): looked up once
        self.diverged: SimulationDiverged | None = None

    def __call__(self, root_context):
        t = root_context.get_time()
        if t < self._next:  # between two samples: checked at the next one
            return self._ok
        self._next = t + self._period * (1.0 - 1e-9)
        x = self._state(root_context)
        bad = ~((x >= self._low) & (x <= self._high))  # also catches NaN
        if not bad.any():
            return self._ok
        self.diverged = self._failure(t, x, int(np.flatnonzero(bad)[0]))
        return EventStatus.Failed(self._plant, str(self.diverged))

    def _failure(self, t: float, x: np.ndarray, i: int) -> SimulationDiverged:
        """What state x[i] beyond its bound is: a joint that left the arm's range, a speed
        beyond the arm's velocity limits, or a divergence beyond the fixed bounds."""
        n, arm = len(x) // 2, self._arm
        j = i % n
        if (
            i < n
            and np.isfinite(x[i])
            and self._spec.stop
            and np.isfinite(arm.lower[j])
            and np.isfinite(arm.upper[j])
        ):
            return JointLeftRange(t, j + 1, float(arm.lower[j]), float(arm.upper[j]), float(x[i]))
        what = "position" if i < n else "velocity"
        bound = self._limits[i]
        if i >= n and np.isfinite(arm.velocity[j]) and bound < VELOCITY_LIMIT:
            text = (
                f"{bound:g} rad/s, {self._spec.velocity_factor:g} x the joint's velocity "
                f"limit {arm.velocity[j]:g}"
            )
        else:
            text = f"{bound:g}"
        return SimulationDiverged(t, j + 1, f"{what} {x[i]:.4g} beyond the limit {text}")

    def _state(self, root_context) -> np.ndarray:
        if self._cached[0] is not root_context:
            self._cached = (root_context, self._plant.GetMyContextFromRoot(root_context))
        return self._cached[1].get_continuous_state_vector().CopyToVector()

    def explain(self, err: RuntimeError, root_context) -> SimulationDiverged:
        """An integrator failure as a divergence, on the joint whose state is worst."""
        x = self._state(root_context)
        n = len(x) // 2
        bad = np.flatnonzero(~np.isfinite(x))
        index = int(bad[0]) if bad.size else int(np.argmax(np.abs(x) / self._limits))
        return SimulationDiverged(
            root_context.get_time(),
            index % n + 1,
            f"the integrator failed ({str(err).splitlines()[0]})",
        )
