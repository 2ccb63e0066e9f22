"""The controller side of an LCM session: `fara-drake serve`'s diagram and loop.

Any controller of fara_drake.controllers (built-in, plugin or `module:factory`) runs
unchanged in a Drake diagram with its reference, and its torque goes out through Drake's
`IiwaCommandSender` (torque only; `PandaCommandSender` with the Panda's messages) and an
`LcmPublisherSystem`:

    status (decoded) -> [q; qdot] -> controller <- reference
    controller torque -> IiwaCommandSender -> LcmPublisherSystem (forced) -> IIWA_COMMAND

The loop is driven by the arm's status, as Drake's `LcmDrivenLoop` drives one: it waits
for a status, then advances the controller's Simulator to the time the answer is for and
publishes. The status measured at t_k is answered with the command for t_k+1 = t_k + T
(the arm applies it over [t_k+1, t_k+2), fara_drake/hardware/link.py), so the controller
samples at t_k+1 a measurement one period old: the in-process run with
`sensors.delay = 1` is the same loop. The controller is built for the scenario with its
sensor delay plus this one period (A5R's delay compensation reads it); the first status
is also answered with the command for t_0 itself, so the arm starts with a torque.

The controller sees only what arrives, and every status that arrives: when several came
while it was busy, it takes them in order (its memory, a TDE's history or an observer,
sees each measurement) and publishes only the answer to the newest; the others are
counted as skipped. No new status for `stale_periods` periods is stale status:
the loop sends one zero-torque command, stops and says when (policy: zero torque; the
arm's own watchdog then takes over).
"""

from __future__ import annotations

from dataclasses import dataclass, replace

from pydrake.systems.framework import DiagramBuilder, TriggerType

from ..config.scenario import Scenario
from ..controllers import make_controller
from ..plant.references import ReferenceSource
from .link import LinkSpec, MessageHandler, open_lcm
from .messages import MESSAGES, MessageSet, add_command_sender, add_publisher

LOOP_DELAY = 1  # control periods between a status and the arm applying its answer
DEFAULT_STALE_PERIODS = 100
DEFAULT_WAIT = 30.0  # s for the first status


class StatusInbox(MessageHandler):
    """The status channel's handler: queues each status that arrives (wall time of
    arrival, time stamp, q, qdot, measured torque) and holds the first message with the
    wrong joint count."""

    kind = "a status"

    def __init__(self, n: int, channel: str, messages: MessageSet = MESSAGES["iiwa"]):
        super().__init__(messages.status_type(), messages.status_joints, n, channel)
        self.messages = messages
        self.queue = []

    def accept(self, wall: float, m) -> None:
        self.queue.append((wall, *self.messages.status(m)))

    def take(self) -> list:
        """The statuses that arrived since the last call, oldest first."""
        taken, self.queue = self.queue, []
        return taken


@dataclass
class ControllerParts:
    diagram: object
    controller: object
    publisher: object
    lcm: object
    name: str


def controller_scenario(scenario: Scenario) -> Scenario:
    """The scenario the controller is built for: the loop adds LOOP_DELAY periods to the
    sensors' delay (the measurement it samples is that much older)."""
    return scenario.replace(
        sensors=replace(scenario.sensors, delay=scenario.sensors.delay + LOOP_DELAY)
    )


def build_controller_side(
    scenario: Scenario, controller: str, params, link: LinkSpec, lcm=None
) -> ControllerParts:
    """The controller, its reference and the command sender (module docstring); inputs
    `state` ([q; qdot]), `command_time` (iiwa) and, if the controller reads it,
    `applied_torque` (the status's measured torque) are fixed by the loop."""
    lcm = lcm if lcm is not None else open_lcm(link)
    n = scenario.num_joints
    builder = DiagramBuilder()
    ctrl = builder.AddNamedSystem(
        "controller", make_controller(controller, params, scenario=controller_scenario(scenario))
    )
    reference = builder.AddNamedSystem("reference", ReferenceSource(scenario.reference))
    builder.Connect(reference.get_output_port(), ctrl.GetInputPort("reference"))
    builder.ExportInput(ctrl.GetInputPort("state"), "state")
    if ctrl.HasInputPort("applied_torque"):
        builder.ExportInput(ctrl.GetInputPort("applied_torque"), "applied_torque")
    sender, time_port = add_command_sender(builder, link.message_set, n)
    builder.Connect(ctrl.GetOutputPort("torque"), sender.GetInputPort("torque"))
    if time_port is not None:  # the Panda's sender stamps with its context's time
        builder.ExportInput(time_port, "command_time")
    builder.ExportOutput(ctrl.GetOutputPort("torque"), "torque")
    command_type = link.message_set.command_type()
    publisher = add_publisher(
        builder,
        "command_publisher",
        sender,
        link.command_channel,
        command_type,
        lcm,
        publish_triggers={TriggerType.kForced},
        publish_period=0.0,
    )
    diagram = builder.Build()
    diagram.set_name(f"{scenario.name}-{controller}-serve")
    return ControllerParts(diagram, ctrl, publisher, lcm, controller)
