"""The controller's compute time per step in `serve`'s loop, without a second process: the
loop answers statuses made here (the reference's own state, 1 mrad off) on an in-process
LCM (`memq://`), through the same code path as a session (ControllerLoop.answer)."""

from __future__ import annotations

import time

from ..config.scenario import Scenario
from .link import LinkSpec, stamp
from .serve import build_controller_side
from .serve_loop import ControllerLoop


def step_compute_times(scenario: Scenario, controller: str, steps: int, params=None):
    """Compute time (s) of each of `steps` controller steps, as the loop measures it."""
    link = LinkSpec("memq://")
    scenario = scenario.replace(
        duration=max(scenario.duration, (steps + 1) * scenario.control_period)
    )
    loop = ControllerLoop(
        build_controller_side(scenario, controller, params, link), scenario, link
    )
    period, n = scenario.control_period, scenario.num_joints
    for k in range(steps):
        q_d, v_d, _ = scenario.reference.evaluate(k * period)
        status = (
            time.monotonic(),
            stamp(k * period),
            (q_d + 1e-3).tolist(),
            v_d.tolist(),
            [0.0] * n,
        )
        loop.answer(status, first=k == 0)
    return loop.compute[:steps].copy()
