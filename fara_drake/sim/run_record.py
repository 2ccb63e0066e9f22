"""What a run's metrics.json holds beside its metrics, computed from the run and its arm:
the effort limits and whether the commanded torque went beyond them, the joint-limit
excursions, and A5's guaranteed convergence times (eqs 25, 43) and T_max (eq 44)."""

from __future__ import annotations


def effort_check(scenario, m) -> dict:
    """The arm's effort limits and, per joint, whether the commanded torque went beyond
    them (Drake clamps the actuation to the limits, so the arm got less than commanded)."""
    from ..plant.model import effort_limits, make_plant

    limits = effort_limits(make_plant(scenario.arm))
    exceeded = [bool(peak > limit) for peak, limit in zip(m.max_abs_torque, limits)]
    return {"effort_limit": [float(x) for x in limits], "effort_limit_exceeded": exceeded}


def joint_limits(trajectory) -> dict:
    """metrics.json's `joint_limits`: the arm's limits and the run's excursions beyond them."""
    from ..plant.limits import JointLimits, limits_record
    from ..plant.model import make_plant

    scenario = trajectory.scenario
    return limits_record(
        trajectory, JointLimits.of_plant(make_plant(scenario.arm)), scenario.limits
    )


def settling_bounds(controller: str, params, n: int):
    """A5's guaranteed convergence time per joint (eqs 25, 43) and T_max (eq 44) on `n`
    joints; None for any other controller."""
    if controller != "A5":
        return None
    from ..paper.fixed_time import a5_settling_bounds

    b = a5_settling_bounds(params, n)
    return {
        "sliding": list(map(float, b.sliding)),
        "reaching": list(map(float, b.reaching)),
        "total": list(map(float, b.total)),
        "t_max": float(b.t_max),
    }
