"""The simulated arm behind an LCM driver: `fara-drake plant`'s diagram and run.

The scenario's plant, disturbance, friction, actuators and sensors (the same parts as
`run`'s diagram, fara_drake/sim/diagram.py), with Drake's driver systems in place of the
controller, as Drake's `examples/hardware_sim` builds a simulated station:

    IIWA_COMMAND -> LcmSubscriberSystem -> IiwaCommandReceiver (torque only)
        -> DriverLatch (latch, clamp, watchdog, range stop) -> actuators -> plant
    plant -> sensors -> IiwaStatusSender -> LcmPublisherSystem (every T) -> IIWA_STATUS

(or the Panda's: PandaCommandReceiver, PandaStatusSender, messages.py).

An `LcmInterfaceSystem` lets the Simulator receive messages between its steps; the
Simulator runs at real-time rate 1. Drake polls LCM at the start of each integration step
(after that instant's updates), so a command is latched at t_k+1 if it arrives before the
last step that starts before t_k+1: the deadline is T minus one integration step (0.75 ms
at 1 kHz with the default 0.25 ms step; docs/hardware.md).

Before the clock starts the arm is held (braked) at q0 and publishes its status every T
until the first command arrives, so the two processes may start in any order.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass

import numpy as np
from pydrake.systems.framework import DiagramBuilder, EventStatus, LeafSystem
from pydrake.systems.lcm import LcmInterfaceSystem
from pydrake.systems.primitives import Demultiplexer, LogVectorOutput

from ..config.scenario import Scenario
from ..plant.actuators import add_actuators
from ..plant.model import effort_limits
from ..plant.sensors import add_sensors
from ..sim.diagram import add_scenario_plant
from ..sim.guard import DivergenceGuard
from ..sim.simulator import initial_simulator
from .link import LinkError, LinkSpec, MessageHandler, open_lcm, sample_index
from .messages import (
    MESSAGES,
    MessageSet,
    add_command_receiver,
    add_publisher,
    add_status_sender,
)
from .safety import STOP_NONE, DriverLatch

DEFAULT_WATCHDOG = 0.1  # s without a new command before the driver stops
DEFAULT_WAIT = 30.0  # s for the first command
HOLD_AFTER = 0.2  # s of held status after the run


class CommandArrivals(MessageHandler):
    """The command channel's handler: the wall time at which each command stamp was first
    seen, and the first message with the wrong joint count."""

    kind = "a command"

    def __init__(
        self,
        n: int,
        channel: str,
        period: float,
        steps: int,
        messages: MessageSet = MESSAGES["iiwa"],
    ):
        super().__init__(messages.command_type(), messages.command_joints, n, channel)
        self.period = period
        self.wall = np.full(steps + 3, np.nan)
        self.count = 0
        self.first = None  # (torque, stamp in s) of the first command

    def accept(self, wall: float, message) -> None:
        self.count += 1
        k = sample_index(message.utime, self.period)
        if self.first is None:
            self.first = (list(message.joint_torque), k * self.period)
        if 0 <= k < len(self.wall) and math.isnan(self.wall[k]):
            self.wall[k] = wall


class WallClock(LeafSystem):
    """Records the wall time (time.monotonic) at which the Simulator reaches each sample
    t_k, as a publish event of the same instant as the status's: `wall[k]`."""

    def __init__(self, period: float, steps: int):
        super().__init__()
        self.period = period
        self.wall = np.full(steps + 3, np.nan)
        self.DeclarePeriodicPublishEvent(period, 0.0, self._tick)

    def _tick(self, context):
        k = round(context.get_time() / self.period)
        if k < len(self.wall):
            self.wall[k] = time.monotonic()


@dataclass
class ArmParts:
    diagram: object
    plant: object
    latch: DriverLatch
    status_publisher: object
    loggers: dict
    arrivals: CommandArrivals
    clock: WallClock
    lcm: object


def build_arm(
    scenario: Scenario, link: LinkSpec, watchdog: float = DEFAULT_WATCHDOG, lcm=None
) -> ArmParts:
    """The simulated arm and its driver (module docstring) on `link`."""
    lcm = lcm if lcm is not None else open_lcm(link)
    n, period = scenario.num_joints, scenario.control_period
    steps = int(round(scenario.duration / period))
    builder = DiagramBuilder()
    plant, _ = add_scenario_plant(builder, scenario)
    builder.AddNamedSystem("lcm", LcmInterfaceSystem(lcm))
    latch = _add_driver(builder, plant, link, lcm, n, period, watchdog)
    p = scenario.perturbations
    applied = add_actuators(
        builder, latch.GetOutputPort("torque"), scenario.actuators, p.torque_limit, n, period
    )
    builder.Connect(applied, plant.get_actuation_input_port())
    measured = add_sensors(
        builder, plant.get_state_output_port(), scenario.sensors, p.noise_q, p.noise_v, n, period
    )
    publisher = _add_status(builder, measured, latch, applied, n, period, link, lcm)
    loggers = {
        "state": LogVectorOutput(plant.get_state_output_port(), builder, period),
        "torque": LogVectorOutput(latch.GetOutputPort("torque"), builder, period),
        "applied_torque": LogVectorOutput(applied, builder, period),
        "command_age": LogVectorOutput(latch.GetOutputPort("command_age"), builder, period),
    }
    clock = builder.AddNamedSystem("wall_clock", WallClock(period, steps))
    diagram = builder.Build()
    diagram.set_name(f"{scenario.name}-arm")
    arrivals = CommandArrivals(n, link.command_channel, period, steps, link.message_set)
    lcm.Subscribe(link.command_channel, arrivals)
    return ArmParts(diagram, plant, latch, publisher, loggers, arrivals, clock, lcm)


def _add_driver(builder, plant, link, lcm, n, period, watchdog):
    """The command receiver (reading the arm's true q) -> the DriverLatch (module
    docstring), which also watches the arm's state for its range stop."""
    true_q = builder.AddNamedSystem("true_state", Demultiplexer([n, n]))
    builder.Connect(plant.get_state_output_port(), true_q.get_input_port())
    torque, command_time = add_command_receiver(
        builder, link.message_set, n, lcm, link.command_channel, true_q.get_output_port(0)
    )
    lower, upper = plant.GetPositionLowerLimits(), plant.GetPositionUpperLimits()
    latch = builder.AddNamedSystem(
        "driver", DriverLatch(n, period, effort_limits(plant), lower, upper, watchdog)
    )
    builder.Connect(torque, latch.GetInputPort("torque"))
    builder.Connect(command_time, latch.GetInputPort("command_time"))
    builder.Connect(plant.get_state_output_port(), latch.GetInputPort("state"))
    return latch


def _add_status(builder, measured, latch, applied, n, period, link, lcm):
    """measured [q; qdot], the latched and the applied torque -> the status sender ->
    a publisher every period."""
    split = builder.AddNamedSystem("measured_state", Demultiplexer([n, n]))
    builder.Connect(measured, split.get_input_port())
    sender = add_status_sender(
        builder,
        link.message_set,
        n,
        split.get_output_port(0),
        split.get_output_port(1),
        latch.GetOutputPort("torque"),
        applied,
    )
    status_type = link.message_set.status_type()
    return add_publisher(
        builder,
        "status_publisher",
        sender,
        link.status_channel,
        status_type,
        lcm,
        publish_period=period,
    )


class ArmMonitor:
    """The Simulator's monitor: the divergence guard, then a stop of the driver or a bad
    command ends the run (ReachedTermination: AdvanceTo returns, the caller says why)."""

    def __init__(self, parts: ArmParts, scenario: Scenario):
        self._parts = parts
        self.guard = DivergenceGuard(parts.plant, scenario.num_joints, scenario.control_period)
        self._done = EventStatus.ReachedTermination(parts.diagram, "driver stopped")
        self.stopped = False

    def __call__(self, root_context):
        status = self.guard(root_context)
        if self.guard.diverged is not None:
            return status
        if (
            self._parts.arrivals.bad is not None
            or self._parts.latch.watch(root_context)[2] != STOP_NONE
        ):
            self.stopped = True
            return self._done
        return status


def run_arm(
    scenario: Scenario,
    link: LinkSpec,
    watchdog: float = DEFAULT_WATCHDOG,
    wait: float = DEFAULT_WAIT,
    lcm=None,
):
    """Runs the simulated arm at real-time rate 1 for the scenario's duration (module
    docstring); returns an ArmSession (fara_drake/hardware/arm_record.py). Raises
    LinkError (a bad command, no command within `wait` s) or SimulationDiverged; a driver
    stop ends the session early and is said in its `stop`."""
    from .arm_record import arm_session

    parts = build_arm(scenario, link, watchdog, lcm)
    simulator = initial_simulator(scenario, parts)
    context = simulator.get_mutable_context()
    wait_for_command(parts, context, link, wait)
    monitor = ArmMonitor(parts, scenario)
    simulator.set_monitor(monitor)
    simulator.set_target_realtime_rate(1.0)
    epoch = time.monotonic()
    period = scenario.control_period
    end = (int(round(scenario.duration / period)) + 1) * period
    try:
        simulator.Initialize()
        lost = advance_paced(simulator, end, period, monitor)
    except RuntimeError as err:
        if monitor.guard.diverged is not None:
            raise monitor.guard.diverged from None
        raise monitor.guard.explain(err, context) from None
    if parts.arrivals.bad is not None:
        raise parts.arrivals.bad
    publish_held(parts, context, HOLD_AFTER)
    session = arm_session(parts, context, scenario, epoch, watchdog)
    session.timing["time_lost_s"] = lost
    return session


def advance_paced(simulator, end: float, period: float, monitor) -> float:
    """Advances to `end` one period at a time at real-time rate 1. When the process falls
    more than a period behind the wall clock (descheduled on a loaded machine), the pacing
    restarts from now instead of racing to catch up: a simulated arm that ran faster than
    real time would send statuses faster than a real one does. Returns the wall time so
    lost (s): the session's clock is then that much behind the wall clock."""
    context = simulator.get_context()
    origin = (time.monotonic(), context.get_time())
    lost = 0.0
    last = int(round(end / period))
    k = int(round(context.get_time() / period))
    while k < last and not monitor.stopped:
        k += 1
        simulator.AdvanceTo(k * period)  # the samples' own times, as Drake computes them
        behind = time.monotonic() - origin[0] - (context.get_time() - origin[1])
        if behind > period:
            simulator.ResetStatistics()  # the real-time pacing starts again from here
            origin = (time.monotonic(), context.get_time())
            lost += behind
    return lost


def publish_held(parts: ArmParts, context, seconds: float) -> None:
    """After the run the arm is held (braked) and, as a real driver does, goes on
    publishing its last status every period for `seconds`: a controller whose socket
    dropped the last statuses while it lagged behind still gets the final one."""
    publisher = parts.status_publisher.GetMyContextFromRoot(context)
    for _ in range(int(round(seconds / parts.clock.period))):
        parts.status_publisher.ForcedPublish(publisher)
        time.sleep(parts.clock.period)


def wait_for_command(parts: ArmParts, context, link: LinkSpec, wait: float) -> None:
    """Publishes the held arm's status every period until the first command arrives."""
    publisher = parts.status_publisher.GetMyContextFromRoot(context)
    period_ms = max(1, int(round(1e3 * parts.clock.period)))
    deadline = time.monotonic() + wait
    while parts.arrivals.count == 0:
        if parts.arrivals.bad is not None:
            raise parts.arrivals.bad
        if time.monotonic() > deadline:
            raise LinkError(
                f"no command on {link.command_channel} at {link.url} within "
                f"{wait:g} s (is `fara-drake serve` running with the same --lcm "
                f"and channels?)"
            )
        parts.status_publisher.ForcedPublish(publisher)
        parts.lcm.HandleSubscriptions(period_ms)
    parts.latch.start(context, *parts.arrivals.first)
