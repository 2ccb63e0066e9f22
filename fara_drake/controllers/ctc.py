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
    """PD gains of the outer loop: kp = 900, kd = 60 (critically damped at 30 rad/s), which
    keep the offset the 10 % model error and d(t) leave below 1e-2 rad (ki = 0)."""

    method = "CTC"
    kp: float | tuple = param(900.0)
    kd: float | tuple = param(60.0)
    ki: float | tuple = param(0.0, NON_NEGATIVE)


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
    # The reference is sampled too: Drake's PID keeps an integrator state (even at ki = 0)
    # whose derivative would otherwise pull the reference at every integrator stage.
    sampled = builder.AddNamedSystem("reference_sample", ZeroOrderHold(period, 3 * n))
    builder.Connect(desired_state.get_output_port(), idc.get_input_port_desired_state())
    builder.Connect(desired_acceleration.get_output_port(),
                    idc.get_input_port_desired_acceleration())
    builder.Connect(idc.get_output_port_control(), hold.get_input_port())
    builder.ExportInput(idc.get_input_port_estimated_state(), "state")
    builder.ExportInput(sampled.get_input_port(), "reference")
    builder.Connect(sampled.get_output_port(), desired_state.get_input_port())
    builder.Connect(sampled.get_output_port(), desired_acceleration.get_input_port())
    builder.ExportOutput(hold.get_output_port(), "torque")
    diagram = builder.Build()
    diagram.set_name("CTC")
    return diagram
