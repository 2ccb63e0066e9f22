"""Stops a run that diverges, saying when and which joint."""

from __future__ import annotations

import numpy as np
from pydrake.systems.framework import EventStatus, LeafSystem

from .errors import SimulationDiverged

# Beyond these (rad, rad/s) a run is declared diverged; the paper's motions stay far below.
POSITION_LIMIT = 100.0
VELOCITY_LIMIT = 1000.0


class DivergenceGuard(LeafSystem):
    """Samples the plant state [q; qdot] every `period` and raises SimulationDiverged
    on a non-finite value or one beyond the limits. (A1-A5 also stop on a non-finite
    torque at every sample; the guard covers any controller, every few samples.)"""

    def __init__(self, num_joints: int, period: float):
        super().__init__()
        n = num_joints
        self._limits = np.r_[np.full(n, POSITION_LIMIT), np.full(n, VELOCITY_LIMIT)]
        self._state = self.DeclareVectorInputPort("state", 2 * n)
        self.DeclarePeriodicPublishEvent(period, 0.0, self._check)

    def _check(self, context):
        x = self._state.Eval(context)
        bad = ~(np.abs(x) <= self._limits)  # also catches NaN
        if bad.any():
            i = int(np.flatnonzero(bad)[0])
            n = len(x) // 2
            what = "position" if i < n else "velocity"
            raise SimulationDiverged(context.get_time(), i % n + 1,
                                     f"{what} {x[i]:.4g} beyond the limit "
                                     f"{self._limits[i]:g}")
        return EventStatus.Succeeded()
