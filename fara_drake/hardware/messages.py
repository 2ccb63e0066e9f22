"""The two message sets of Drake's arm drivers that `serve` and `plant` speak, and the Drake
driver systems of each.

- "iiwa": `lcmt_iiwa_status` / `lcmt_iiwa_command` on IIWA_STATUS / IIWA_COMMAND, with
  `IiwaCommandSender`, `IiwaCommandReceiver` (`IiwaControlMode.kTorqueOnly`: no
  positions, `num_torques` torques) and `IiwaStatusSender`;
- "panda": `lcmt_panda_status` / `lcmt_panda_command` on PANDA_STATUS / PANDA_COMMAND,
  with `PandaCommandSender`, `PandaCommandReceiver` (`PandaControlMode.kTorque`:
  `num_joint_torque` torques, `control_mode_expected` = kTorque) and `PandaStatusSender`.

Both carry any number of joints. Their stamps are the arm's clock (link.py). The Panda's
command sender stamps a command with its context's time and its receiver gives no time
output, so the arm reads a Panda command's stamp from a second subscriber of the same
channel (`PandaCommandStamp`).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.systems.framework import LeafSystem


@dataclass(frozen=True)
class MessageSet:
    """One driver's messages: their names, default channels and the fields `serve` and
    `plant` read (the joint counts checked, the status's q, qdot and torque)."""

    name: str
    status_channel: str
    command_channel: str
    status_joints: str
    command_joints: str
    position: str
    velocity: str
    torque: str

    def status_type(self):
        import drake

        return getattr(drake, f"lcmt_{self.name}_status")

    def command_type(self):
        import drake

        return getattr(drake, f"lcmt_{self.name}_command")

    def status(self, message) -> tuple:
        """(utime, q, qdot, measured torque) of a decoded status."""
        return (
            message.utime,
            getattr(message, self.position),
            getattr(message, self.velocity),
            getattr(message, self.torque),
        )

    def zero_command(self, n: int, utime: int):
        """A torque-only command of zero torque, stamped `utime`."""
        message = self.command_type()()
        message.utime = utime
        if self.name == "iiwa":
            message.num_joints, message.joint_position = 0, []
            message.num_torques, message.joint_torque = n, [0.0] * n
            return message
        from pydrake.manipulation import PandaControlMode

        message.num_joint_position, message.joint_position = 0, []
        message.num_joint_velocity, message.joint_velocity = 0, []
        message.num_joint_torque, message.joint_torque = n, [0.0] * n
        message.control_mode_expected = PandaControlMode.kTorque
        return message


MESSAGES = {
    "iiwa": MessageSet(
        "iiwa",
        "IIWA_STATUS",
        "IIWA_COMMAND",
        "num_joints",
        "num_torques",
        "joint_position_measured",
        "joint_velocity_estimated",
        "joint_torque_measured",
    ),
    "panda": MessageSet(
        "panda",
        "PANDA_STATUS",
        "PANDA_COMMAND",
        "num_joints",
        "num_joint_torque",
        "joint_position",
        "joint_velocity",
        "joint_torque",
    ),
}


def add_publisher(builder, name: str, sender, channel: str, message_type, lcm, **when):
    """`sender`'s message published on `channel` (`when`: Drake's publish_period and
    publish_triggers)."""
    from pydrake.systems.lcm import LcmPublisherSystem

    publisher = builder.AddNamedSystem(
        name,
        LcmPublisherSystem.Make(channel, message_type, lcm, use_cpp_serializer=True, **when),
    )
    builder.Connect(sender.get_output_port(), publisher.get_input_port())
    return publisher


def add_command_sender(builder, messages: MessageSet, n: int):
    """The controller side's sender: (system, its `time` input port or None)."""
    from pydrake.manipulation import (
        IiwaCommandSender,
        IiwaControlMode,
        PandaCommandSender,
        PandaControlMode,
    )

    if messages.name == "iiwa":
        sender = IiwaCommandSender(n, IiwaControlMode.kTorqueOnly)
        sender = builder.AddNamedSystem("command_sender", sender)
        return sender, sender.GetInputPort("time")
    sender = builder.AddNamedSystem(
        "command_sender", PandaCommandSender(n, PandaControlMode.kTorque)
    )
    return sender, None


class PandaCommandStamp(LeafSystem):
    """Input `message` (a Python-decoded lcmt_panda_command), output `time` (its utime, s)."""

    def __init__(self, message_type):
        super().__init__()
        self._message = self.DeclareAbstractInputPort(
            "message", AbstractValue.Make(message_type())
        )
        self.DeclareVectorOutputPort("time", 1, self._calc)

    def _calc(self, context, output):
        output.SetFromVector([self._message.Eval(context).utime * 1e-6])


def add_command_receiver(builder, messages: MessageSet, n: int, lcm, channel: str, position):
    """The arm side's receiver on `channel`, fed `position` (the true q): (torque port, the
    command's stamp port)."""
    from pydrake.manipulation import (
        IiwaCommandReceiver,
        IiwaControlMode,
        PandaCommandReceiver,
        PandaControlMode,
    )
    from pydrake.systems.lcm import LcmSubscriberSystem

    kind = messages.command_type()
    sub = builder.AddNamedSystem(
        "command_subscriber", LcmSubscriberSystem.Make(channel, kind, lcm, use_cpp_serializer=True)
    )
    if messages.name == "iiwa":
        receiver = IiwaCommandReceiver(n, IiwaControlMode.kTorqueOnly)
        stamp = None
    else:
        receiver = PandaCommandReceiver(n, PandaControlMode.kTorque)
        raw = builder.AddNamedSystem(
            "command_stamp_subscriber", LcmSubscriberSystem.Make(channel, kind, lcm)
        )
        stamp = builder.AddNamedSystem("command_stamp", PandaCommandStamp(kind))
        builder.Connect(raw.get_output_port(), stamp.get_input_port())
    receiver = builder.AddNamedSystem("command_receiver", receiver)
    builder.Connect(sub.get_output_port(), receiver.GetInputPort(f"lcmt_{messages.name}_command"))
    builder.Connect(position, receiver.GetInputPort("position_measured"))
    time = receiver.GetOutputPort("time") if stamp is None else stamp.get_output_port()
    return receiver.GetOutputPort("torque"), time


def add_status_sender(builder, messages: MessageSet, n: int, q, v, commanded, measured):
    """The arm side's status sender fed the measured q and qdot, the latched and the applied
    torque (no external torque, nothing commanded but torque); returns the system."""
    from pydrake.manipulation import IiwaStatusSender, PandaStatusSender
    from pydrake.systems.primitives import ConstantVectorSource

    zero = builder.AddNamedSystem("no_external_torque", ConstantVectorSource(np.zeros(n)))
    wiring = {
        "position_commanded": q,
        "position_measured": q,
        "torque_commanded": commanded,
        "torque_measured": measured,
    }
    if messages.name == "iiwa":
        sender = builder.AddNamedSystem("status_sender", IiwaStatusSender(n))
        wiring["velocity_estimated"] = v
    else:
        sender = builder.AddNamedSystem("status_sender", PandaStatusSender(n))
        wiring.update(
            velocity_commanded=v,
            velocity_measured=v,
            acceleration_commanded=zero.get_output_port(),
        )
    for name, port in wiring.items():
        builder.Connect(port, sender.GetInputPort(name))
    builder.Connect(zero.get_output_port(), sender.GetInputPort("torque_external"))
    return sender
