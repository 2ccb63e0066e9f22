"""A session's two sides in one process, in turn: the protocol of `plant` and `serve` without
the clock.

The simulated arm (`build_arm`, its driver systems and latch) and serve's loop
(`ControllerLoop`) share one in-process LCM (`memq://`). The arm starts as `run_arm` starts
it: held at q0, it publishes its status until the first command arrives, then its clock
runs. After that the two sides take turns: the arm advances one control period and
publishes its status; the loop receives it and answers at once; the arm goes on. So every
command is in time (age 0), and the session is the loop that `replay` runs with every age 0,
which is the in-process run with one period of sensor delay. The messages, their stamps,
Drake's `IiwaCommandReceiver` / `IiwaStatusSender` and both sides' code are those of a
two-process session; only the wall clock and the scheduler are left out. A difference from
the in-process run is therefore a difference in what the two sides compute, not in timing
(tests/hardware/test_lockstep.py; docs/hardware.md, "Stamps").

`lost` names samples whose status the loop never receives, as a loaded machine loses them
(the arm still publishes it): the loop answers the next one, and the arm holds the previous
command for a period. This reproduces serve's handling of a lost status deterministically.
"""

from __future__ import annotations

import time

from pydrake.lcm import DrakeLcm

from ..config.scenario import Scenario
from ..sim.simulator import initial_simulator
from .arm import ArmMonitor, build_arm
from .arm_record import arm_session
from .link import LinkSpec, sample_index
from .serve import build_controller_side
from .serve_loop import ControllerLoop
from .serve_record import serve_session


def lockstep(
    scenario: Scenario,
    controller: str,
    params=None,
    lost=(),
    lost_policy: str = "interpolate",
    messages: str = "iiwa",
):
    """(ArmSession, ServeSession) of the scenario's session run in turn (module docstring);
    `lost`: sample indices whose status the controller does not receive, filled by
    `lost_policy` (serve_loop.py); `messages`: "iiwa" or "panda"."""
    link = LinkSpec("memq://", messages=messages)
    lcm = DrakeLcm("memq://")
    arm = build_arm(scenario, link, watchdog=scenario.duration + 1.0, lcm=lcm)
    simulator = initial_simulator(scenario, arm)
    context = simulator.get_mutable_context()
    loop = ControllerLoop(
        build_controller_side(scenario, controller, params, link, lcm),
        scenario,
        link,
        lost_policy=lost_policy,
    )
    arm.status_publisher.ForcedPublish(arm.status_publisher.GetMyContextFromRoot(context))
    lcm.HandleSubscriptions(0)
    loop.answer(loop._fresh(loop.inbox.take(), -1)[0], first=True)
    lcm.HandleSubscriptions(0)  # the arm hears the first commands; its clock starts
    arm.latch.start(context, *arm.arrivals.first)
    simulator.set_monitor(ArmMonitor(arm, scenario))
    simulator.Initialize()
    period, lost = scenario.control_period, set(lost)
    for k in range(1, loop.steps + 2):
        simulator.AdvanceTo(k * period)
        lcm.HandleSubscriptions(0)
        for status in loop._fresh(loop.inbox.take(), loop.last_k):
            if sample_index(status[1], period) not in lost:
                loop.answer(status)
        lcm.HandleSubscriptions(0)
    return arm_session(arm, context, scenario, time.monotonic(), 1.0), serve_session(loop)
