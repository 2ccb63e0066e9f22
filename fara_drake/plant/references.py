"""Reference trajectories with analytic derivatives (paper section 4.3).

Case 1 (exponential): q_d = offset + amplitude exp(-rate t).
Case 2 (sinusoidal):  q_d = offset + amplitude sin(frequency t + phase).
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import numpy as np
from pydrake.systems.framework import BasicVector, LeafSystem

from ..errors import ScenarioError

KINDS = ("exponential", "sinusoidal")


@dataclass(frozen=True)
class ReferenceSpec:
    """One reference family.

    `rate` is used by "exponential", `frequency` and `phase` by "sinusoidal"."""

    kind: str
    offset: tuple[float, ...]
    amplitude: tuple[float, ...]
    rate: float = 1.0
    frequency: float = 1.0
    phase: float = 0.0

    def __post_init__(self):
        if self.kind not in KINDS:
            raise ScenarioError(
                f"reference.kind = {self.kind!r}: must be one of {', '.join(KINDS)}"
            )
        if len(self.offset) != len(self.amplitude):
            raise ScenarioError(
                f"reference.offset has {len(self.offset)} values and "
                f"reference.amplitude {len(self.amplitude)}: they must match"
            )

    @property
    def num_joints(self) -> int:
        return len(self.offset)

    @cached_property
    def _arrays(self):
        return np.asarray(self.offset, dtype=float), np.asarray(self.amplitude, dtype=float)

    def evaluate(self, t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(q_d, qdot_d, qddot_d) at time t."""
        c, A = self._arrays
        if self.kind == "exponential":
            x = A * np.exp(-self.rate * t)
            return c + x, -self.rate * x, self.rate**2 * x
        w = self.frequency
        angle = w * t + self.phase
        return c + A * np.sin(angle), A * w * np.cos(angle), -A * w * w * np.sin(angle)


EXPONENTIAL_CASE = ReferenceSpec("exponential", (0.2, 0.25, -0.3), (-0.2, -0.15, 0.2), rate=1.0)
SINUSOIDAL_CASE = ReferenceSpec("sinusoidal", (0.0, 0.1, -0.1), (0.2, 0.15, -0.2), frequency=1.0)


class ReferenceSource(LeafSystem):
    """Output port `reference` = [q_d; qdot_d; qddot_d], evaluated only when sampled."""

    def __init__(self, spec: ReferenceSpec):
        super().__init__()
        self.spec = spec
        self.DeclareVectorOutputPort("reference", 3 * spec.num_joints, self._calc)

    def _calc(self, context, output: BasicVector):
        output.SetFromVector(np.concatenate(self.spec.evaluate(context.get_time())))
