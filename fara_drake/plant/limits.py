"""Joint limits as part of a run's result: the arm's own position and velocity limits, how
far a run went beyond them, and when a run is stopped for leaving its range.

The rule (docs/paper-notes.md, "Joint limits"):
- A joint's limits are its URDF's (`<limit lower upper velocity>`, read by Drake). A
  continuous joint, or a joint without them, has none (+-inf) and only the divergence
  guard's fixed bounds apply to it (sim.guard.POSITION_LIMIT, VELOCITY_LIMIT).
- Drake's continuous plant does not enforce position or velocity limits, so a run can go
  beyond them; every run reports, per joint, its largest excursion beyond the position
  range and beyond the velocity limit, from its 1 ms samples (0 when inside).
- A run that leaves a joint's range by more than `[limits] position_margin` (0.1 rad) stops
  with exit 1 (`JointLeftRange`). One that goes faster than `velocity_factor` (10) times a
  joint's velocity limit stops as diverged. `stop = false` only reports.
- The margin lets a transient overshoot of a limit be reported rather than stopped; it is
  far beyond tracking errors (the paper's are below 1e-3 rad) and below a joint's range.
  The ten paper runs stay inside every range (the closest, joint 3 at q0 = -1.2 rad, is
  1.4 rad from its limit) and below 2.7 times the 5 rad/s velocity limits (A5, Case 2,
  joint 3: 13.3 rad/s in its first 0.3 s, reported as an excursion), so they are unchanged.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..errors import ScenarioError

POSITION_MARGIN = 0.1  # rad beyond a joint's range at which a run stops
VELOCITY_FACTOR = 10.0  # times a joint's velocity limit at which a run stops as diverged


@dataclass(frozen=True)
class LimitSpec:
    """A scenario's [limits]: `position_margin` (rad, >= 0), `velocity_factor` (>= 1),
    `stop` (false: excursions are reported, never stopped at)."""

    position_margin: float = POSITION_MARGIN
    velocity_factor: float = VELOCITY_FACTOR
    stop: bool = True

    def __post_init__(self):
        m, f = self.position_margin, self.velocity_factor
        if (
            isinstance(m, bool)
            or not isinstance(m, (int, float))
            or not (math.isfinite(m) and m >= 0)
        ):
            raise ScenarioError(f"limits.position_margin = {m!r}: must be a number >= 0 (rad)")
        if (
            isinstance(f, bool)
            or not isinstance(f, (int, float))
            or not (math.isfinite(f) and f >= 1)
        ):
            raise ScenarioError(f"limits.velocity_factor = {f!r}: must be a number >= 1")
        if not isinstance(self.stop, bool):
            raise ScenarioError(f"limits.stop = {self.stop!r}: expected true or false")


@dataclass(frozen=True)
class JointLimits:
    """Per joint, in control order: position range [lower, upper] (rad) and velocity
    limit (rad/s); +-inf where the arm gives none."""

    lower: np.ndarray
    upper: np.ndarray
    velocity: np.ndarray

    @classmethod
    def of_plant(cls, plant) -> JointLimits:
        """The limits of a finalized plant of the arm (positions = velocities = joints)."""
        return cls(
            np.asarray(plant.GetPositionLowerLimits(), float),
            np.asarray(plant.GetPositionUpperLimits(), float),
            np.asarray(plant.GetVelocityUpperLimits(), float),
        )

    def range_text(self, i: int) -> str:
        return range_text(self.lower[i], self.upper[i])


def range_text(lower: float, upper: float) -> str:
    """A joint's range as the refusals name it: `[-2.90, 2.90]` (rad)."""
    return f"[{lower:.2f}, {upper:.2f}]"


def excursions(q: np.ndarray, v: np.ndarray, limits: JointLimits) -> dict:
    """Per joint, the largest distance (rad) of q below `lower` or above `upper`, and the
    largest amount (rad/s) by which |v| exceeds the velocity limit; 0 when inside.
    `q`, `v`: one row per sample."""
    q, v = np.asarray(q, float), np.asarray(v, float)
    with np.errstate(invalid="ignore"):
        below = np.max(limits.lower - q, axis=0)
        above = np.max(q - limits.upper, axis=0)
        faster = np.max(np.abs(v) - limits.velocity, axis=0)
    position = np.maximum(0.0, np.maximum(below, above))
    velocity = np.maximum(0.0, faster)
    return {
        "position": np.nan_to_num(position, nan=0.0),
        "velocity": np.nan_to_num(velocity, nan=0.0),
    }


def limits_record(trajectory, limits: JointLimits, spec: LimitSpec) -> dict:
    """metrics.json's `joint_limits`: the limits (null where none), each joint's largest
    excursion beyond them over the run, and the stop rule it ran under."""
    over = excursions(trajectory.q, trajectory.v, limits)
    return {
        "lower": limits.lower.tolist(),
        "upper": limits.upper.tolist(),
        "velocity": limits.velocity.tolist(),
        "position_excursion": over["position"].tolist(),
        "velocity_excursion": over["velocity"].tolist(),
        "position_margin": spec.position_margin,
        "velocity_factor": spec.velocity_factor,
        "stop": spec.stop,
    }


def guard_bounds(limits: JointLimits, spec: LimitSpec, position: float, velocity: float):
    """(lower, upper, speed) at which the divergence guard stops: the range widened by the
    margin and velocity_factor x the velocity limit where the arm has them (and `stop`),
    else -+`position` and `velocity`; never wider than those."""
    n = len(limits.lower)
    if not spec.stop:
        return np.full(n, -position), np.full(n, position), np.full(n, velocity)
    with np.errstate(over="ignore"):  # a URDF's 1e308 times the factor is inf: no bound
        lower = np.maximum(limits.lower - spec.position_margin, -position)
        upper = np.minimum(limits.upper + spec.position_margin, position)
        speed = np.minimum(limits.velocity * spec.velocity_factor, velocity)
    return lower, upper, speed


def check_start(scenario, limits: JointLimits, velocity: float) -> None:
    """q0 must lie inside each joint's range widened by the margin (when runs stop at it),
    and v0 inside the divergence guard's speed bound (guard_bounds, with `velocity` its
    fixed limit): a run that would stop at t = 0 is bad input, refused naming the joint."""
    spec = scenario.limits
    _, _, speed = guard_bounds(limits, spec, math.inf, velocity)
    for i, v in enumerate(scenario.v0):
        if not abs(v) <= speed[i]:
            rule = f"the divergence guard's limit {speed[i]:g} rad/s"
            if speed[i] < velocity:
                rule += (
                    f" (limits.velocity_factor = {spec.velocity_factor:g} x its velocity "
                    f"limit {limits.velocity[i]:g} rad/s)"
                )
            raise ScenarioError(
                f"v0[{i}] = {v:g}: joint {i + 1}'s speed is beyond {rule} (the run would "
                f"stop at once)"
            )
    if not spec.stop:
        return
    m = spec.position_margin
    for i, x in enumerate(scenario.q0):
        if not limits.lower[i] - m <= x <= limits.upper[i] + m:
            raise ScenarioError(
                f"q0[{i}] = {x:g}: outside joint {i + 1}'s range {limits.range_text(i)} by "
                f"more than limits.position_margin = {m:g} rad (the run would stop at once)"
            )
