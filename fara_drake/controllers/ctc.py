"""CTC: computed-torque control with Drake's native InverseDynamicsController on the
nominal (uncertain) model, sampled and held every control period like A1-A5.

tau = Hhat (qddot_d + kp e + kd edot + ki int e) + Vhat qdot + ghat."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from pydrake.systems.controllers import InverseDynamicsController
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import MatrixGain, ZeroOrderHold

from .params import ControllerParams, Rule, param

NON_NEGATIVE = Rule(low=0.0, low_closed=True)


@dataclass(frozen=True)
class CTCParams(ControllerParams):
    """PID gains of the outer loop: kp = 400, kd = 40 (critically damped at 20 rad/s) and
    ki = 1000 1/s^3, which removes the offset the 10 % model error and d(t) leave."""

    method = "CTC"
    kp: float | tuple = param(400.0)
    kd: float | tuple = param(40.0)
    ki: float | tuple = param(1000.0, NON_NEGATIVE)


def make_ctc(params: CTCParams, nominal, period: float):
    """A Diagram with input ports `state`, `reference` and output port `torque`."""
    n = nominal.num_joints
    builder = DiagramBuilder()
    idc = builder.AddNamedSystem("inverse_dynamics", InverseDynamicsController(
        nominal.plant, params.per_joint("kp", n), params.per_joint("ki", n),
        params.per_joint("kd", n), True, nominal.context))
    eye = np.eye(n)
    zero = np.zeros((n, n))
    desired_state = builder.AddNamedSystem("desired_state", MatrixGain(np.block([
        [eye, zero, zero], [zero, eye, zero]])))
    desired_acceleration = builder.AddNamedSystem(
        "desired_acceleration", MatrixGain(np.hstack([zero, zero, eye])))
    hold = builder.AddNamedSystem("zero_order_hold", ZeroOrderHold(period, n))
    builder.Connect(desired_state.get_output_port(), idc.get_input_port_desired_state())
    builder.Connect(desired_acceleration.get_output_port(),
                    idc.get_input_port_desired_acceleration())
    builder.Connect(idc.get_output_port_control(), hold.get_input_port())
    builder.ExportInput(idc.get_input_port_estimated_state(), "state")
    reference = builder.ExportInput(desired_state.get_input_port(), "reference")
    builder.ConnectInput(reference, desired_acceleration.get_input_port())
    builder.ExportOutput(hold.get_output_port(), "torque")
    diagram = builder.Build()
    diagram.set_name("CTC")
    return diagram
