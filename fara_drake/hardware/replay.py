"""A two-process session's loop inside one Simulator, with the session's measured timing.

In a session the status of t_k is answered with the command for t_k+1, and the arm's
driver latches at t_k the newest command it has: the one for t_k, or an older one when
the answer came late (its age a_k, in periods, is in the arm's timeseries). The same loop
in one process: the controller samples a measurement one period old (`sensors.delay` + 1,
as `serve` builds it), and `ReplayLatch` applies over [t_k, t_k+1) the controller's torque
of t_k - a_k T. With every a_k = 0 this is the in-process run with one period of sensor
delay; with a session's ages it is the loop that session ran, minus what a loaded machine
does to the controller side (statuses it skipped). Its RMSE is the reference for the
session's tracking (tests/hardware/test_hardware.py).
"""

from __future__ import annotations

import numpy as np
from pydrake.systems.framework import BasicVector, DiagramBuilder, LeafSystem
from pydrake.systems.primitives import LogVectorOutput

from ..config.scenario import Scenario
from ..controllers import make_controller
from ..errors import InputError
from ..plant.actuators import add_actuators
from ..plant.references import ReferenceSource
from ..plant.sensors import add_sensors
from ..sim.diagram import add_scenario_plant
from ..sim.simulation import Trajectory, resolve_params
from ..sim.simulator import initial_simulator
from .serve import controller_scenario


class ReplayLatch(LeafSystem):
    """Input `command` (the controller's torque), output `torque`: over [t_k, t_k+1) the
    command of t_k - ages[k] T. State: the last max(ages) + 1 commands, newest first, each
    stored at the sample after its own (when its value is the held one)."""

    def __init__(self, n: int, period: float, ages):
        super().__init__()
        self.n, self.period = n, period
        self.ages = np.asarray(ages, dtype=int)
        if self.ages.size and self.ages.min() < 0:
            k = int(np.argmax(self.ages < 0))
            raise InputError(
                f"ages[{k}] = {self.ages[k]}: a latched command is never for a later sample "
                f"(ages >= 0)"
            )
        self._depth = int(self.ages.max(initial=0)) + 1
        self._command = self.DeclareVectorInputPort("command", n)
        self._past = self.DeclareDiscreteState(n * self._depth)
        # The age of the period under way, set at its sample: at t_k+1 before that
        # instant's update (an integrator stage ends the period there) it is still a_k.
        self._current = self.DeclareDiscreteState(np.array([float(self.ages[0])]))
        self.DeclareVectorOutputPort(
            "torque",
            n,
            self._calc,
            prerequisites_of_calc={
                self.input_port_ticket(self._command.get_index()),
                self.discrete_state_ticket(self._past),
                self.discrete_state_ticket(self._current),
            },
        )
        self.DeclarePeriodicDiscreteUpdateEvent(period, 0.0, self._update)

    def _calc(self, context, output: BasicVector):
        age = int(context.get_discrete_state(self._current).get_value()[0])
        if age == 0:
            output.SetFromVector(self._command.Eval(context))
            return
        past = context.get_discrete_state(self._past).get_value()
        output.SetFromVector(past[(age - 1) * self.n : age * self.n])

    def _update(self, context, discrete_state):
        past = context.get_discrete_state(self._past).get_value()
        held = self._command.Eval(context)  # the command of the sample before this one
        discrete_state.get_mutable_vector(self._past).SetFromVector(
            np.concatenate([held, past[: -self.n]])
        )
        k = min(round(context.get_time() / self.period), len(self.ages) - 1)
        discrete_state.get_mutable_vector(self._current).SetFromVector([float(self.ages[k])])


def replay(scenario: Scenario, controller: str, ages, params=None) -> Trajectory:
    """The loop of a session with command ages `ages` (one per sample, 0 = in time), run
    for the scenario's duration in one Simulator (module docstring)."""
    builder = DiagramBuilder()
    plant, _ = add_scenario_plant(builder, scenario)
    n, period, p = scenario.num_joints, scenario.control_period, scenario.perturbations
    sensed = controller_scenario(scenario)
    params = params if params is not None else resolve_params(scenario, controller)
    ctrl = builder.AddNamedSystem(
        "controller", make_controller(controller, params, scenario=sensed)
    )
    reference = builder.AddNamedSystem("reference", ReferenceSource(scenario.reference))
    measured = add_sensors(
        builder, plant.get_state_output_port(), sensed.sensors, p.noise_q, p.noise_v, n, period
    )
    builder.Connect(measured, ctrl.GetInputPort("state"))
    builder.Connect(reference.get_output_port(), ctrl.GetInputPort("reference"))
    latch = builder.AddNamedSystem("latch", ReplayLatch(n, period, ages))
    builder.Connect(ctrl.GetOutputPort("torque"), latch.get_input_port())
    applied = add_actuators(
        builder, latch.get_output_port(), scenario.actuators, p.torque_limit, n, period
    )
    builder.Connect(applied, plant.get_actuation_input_port())
    state = LogVectorOutput(plant.get_state_output_port(), builder, period)
    torque = LogVectorOutput(latch.get_output_port(), builder, period)
    diagram = builder.Build()
    parts = type("Parts", (), {"diagram": diagram, "plant": plant})
    simulator = initial_simulator(scenario, parts)
    steps = int(round(scenario.duration / period))
    simulator.AdvanceTo((steps + 1) * period)
    context = simulator.get_context()
    x = state.FindLog(context).data()[:, : steps + 1].T
    t = state.FindLog(context).sample_times()[: steps + 1]
    tau = torque.FindLog(context).data()[:, : steps + 1].T
    q_d, v_d, a_d = scenario.reference.evaluate(t[:, None])
    return Trajectory(scenario, controller, t, x[:, :n], x[:, n:], q_d, v_d, a_d, tau, None)
