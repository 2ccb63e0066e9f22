"""Stops a run that diverges, saying when and which joint: a Simulator monitor that checks
the plant state after every integration step, whatever the control period."""

from __future__ import annotations

import numpy as np
from pydrake.systems.framework import EventStatus

from ..errors import SimulationDiverged

# Beyond these (rad, rad/s) a run is declared diverged; the paper's motions stay far below.
POSITION_LIMIT = 100.0
VELOCITY_LIMIT = 1000.0


class DivergenceGuard:
    """`simulator.set_monitor(guard)`: the Simulator calls it after every step; at every
    control sample (and every step once `period` is 0) a non-finite plant state or one
    beyond the limits stops the run. `diverged` then holds the SimulationDiverged to raise
    (the Simulator itself reports a monitor's failure as a RuntimeError)."""

    def __init__(self, plant, num_joints: int, period: float = 0.0):
        self._plant = plant
        n = num_joints
        self._limits = np.r_[np.full(n, POSITION_LIMIT), np.full(n, VELOCITY_LIMIT)]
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
        bad = ~(np.abs(x) <= self._limits)  # also catches NaN
        if not bad.any():
            return self._ok
        i = int(np.flatnonzero(bad)[0])
        n = len(x) // 2
        what = "position" if i < n else "velocity"
        self.diverged = SimulationDiverged(root_context.get_time(), i % n + 1,
                                           f"{what} {x[i]:.4g} beyond the limit "
                                           f"{self._limits[i]:g}")
        return EventStatus.Failed(self._plant, str(self.diverged))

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
        return SimulationDiverged(root_context.get_time(), index % n + 1,
                                  f"the integrator failed ({str(err).splitlines()[0]})")
