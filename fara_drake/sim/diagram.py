"""One scenario as one Drake Diagram: plant, force sources, reference, controller, loggers."""

from __future__ import annotations

from dataclasses import dataclass

from pydrake.multibody.plant import AddMultibodyPlantSceneGraph, MultibodyPlant
from pydrake.multibody.tree import ModelInstanceIndex
from pydrake.systems.framework import Diagram, DiagramBuilder, System
from pydrake.systems.primitives import LogVectorOutput, VectorLogSink

from ..config.scenario import Scenario
from ..controllers import make_controller
from ..controllers.params import ControllerParams
from ..errors import InputError, ScenarioError
from ..plant.actuators import add_actuators
from ..plant.forces import add_applied_forces, set_viscous_friction
from ..plant.model import add_arm, add_payload, check_fully_actuated
from ..plant.references import ReferenceSource
from ..plant.sensors import add_sensors


@dataclass
class ScenarioDiagram:
    diagram: Diagram
    plant: MultibodyPlant
    controller: object
    loggers: dict[str, VectorLogSink]
    scene_graph: object
    controller_name: str


def build_diagram(
    scenario: Scenario,
    controller: str | System,
    params: ControllerParams | None = None,
    *,
    meshcat=None,
) -> ScenarioDiagram:
    """The closed loop of `scenario` under `controller`: a name (A1-A5, CTC, a registered
    plugin or `module.path:factory`, see fara_drake.controllers), or a user's own System
    with an output port `torque` (or a single output port) and, if it uses them, input
    ports `state` ([q; qdot]) and `reference` ([q_d; qdot_d; qddot_d]).

    With `meshcat`, a MeshcatVisualizer draws the arm live."""
    builder = DiagramBuilder()
    plant, scene_graph = add_scenario_plant(builder, scenario, meshcat)
    n = plant.num_positions()
    reference = builder.AddNamedSystem("reference", ReferenceSource(scenario.reference))
    ctrl, name = _controller_system(controller, params, scenario)
    ctrl = builder.AddNamedSystem("controller", ctrl)
    measured = _add_measurement(builder, plant.get_state_output_port(), scenario)
    for port, source in (("state", measured), ("reference", reference.get_output_port())):
        if ctrl.HasInputPort(port):
            builder.Connect(source, ctrl.GetInputPort(port))
    command = (
        ctrl.GetOutputPort("torque") if ctrl.HasOutputPort("torque") else ctrl.get_output_port()
    )
    torque = _add_actuators(builder, command, scenario, n)
    builder.Connect(torque, plant.get_actuation_input_port())
    if ctrl.HasInputPort("applied_torque"):  # a controller that reads what reached the joints
        builder.Connect(torque, ctrl.GetInputPort("applied_torque"))

    loggers = _add_loggers(builder, scenario, plant, reference, ctrl, command, torque)
    if meshcat is not None:
        from pydrake.geometry import MeshcatVisualizer

        MeshcatVisualizer.AddToBuilder(builder, scene_graph, meshcat)
    diagram = builder.Build()
    diagram.set_name(f"{scenario.name}-{name}")
    return ScenarioDiagram(diagram, plant, ctrl, loggers, scene_graph, name)


def _controller_system(controller, params, scenario: Scenario) -> tuple[System, str]:
    """(the controller's System, its name): made from a name, or the user's own System."""
    if isinstance(controller, str):
        return make_controller(controller, params, scenario=scenario), controller
    if isinstance(controller, System):
        return controller, controller.get_name()
    raise InputError(f"controller = {controller!r}: expected a name or a Drake System")


def _add_loggers(builder, scenario, plant, reference, ctrl, command, torque) -> dict:
    """A VectorLogSink per signal a run records, sampled at the control period: state,
    reference, the command, what reached the joints (where actuators change it) and the
    controller's sliding surface (where it has one)."""
    period = scenario.control_period
    loggers = {
        "state": LogVectorOutput(plant.get_state_output_port(), builder, period),
        "reference": LogVectorOutput(reference.get_output_port(), builder, period),
        "torque": LogVectorOutput(command, builder, period),
    }
    if torque is not command:
        loggers["applied_torque"] = LogVectorOutput(torque, builder, period)
    if ctrl.HasOutputPort("sliding_surface"):
        loggers["sliding_surface"] = LogVectorOutput(
            ctrl.GetOutputPort("sliding_surface"), builder, period
        )
    return loggers


def add_scenario_plant(builder, scenario: Scenario, meshcat=None):
    """(plant, scene_graph): the scenario's arm (payload, friction) and its applied forces
    d(t), f(qdot), in `builder`; the arm's joint count checked against the scenario's.
    With `meshcat` (drawn live), a link without visuals is drawn as a capsule."""
    plant, scene_graph = AddMultibodyPlantSceneGraph(builder, time_step=0.0)
    plant.set_name("plant")
    add_arm(plant, scenario.arm)
    add_payload(plant, scenario.arm, scenario.perturbations.payload)
    set_viscous_friction(plant, scenario.friction)
    if meshcat is not None:  # drawn live: a link without visuals is drawn as a capsule
        from ..output.capsules import add_link_capsules

        for instance in range(1, plant.num_model_instances()):
            add_link_capsules(plant, ModelInstanceIndex(instance))
    plant.Finalize()
    check_fully_actuated(plant, scenario.arm)
    n = plant.num_positions()
    if n != scenario.num_joints:
        raise ScenarioError(
            f"reference: the scenario {scenario.name!r} has "
            f"{scenario.num_joints} joints; the arm ({scenario.arm.urdf}) has {n}"
        )
    add_applied_forces(builder, plant, scenario.disturbance, scenario.friction)
    return plant, scene_graph


def _add_measurement(builder, state, scenario: Scenario):
    """The state the controller samples: the plant's through the scenario's sensors
    (noise, quantization, velocity source, delay; fara_drake/plant/sensors.py)."""
    p = scenario.perturbations
    return add_sensors(
        builder,
        state,
        scenario.sensors,
        p.noise_q,
        p.noise_v,
        scenario.num_joints,
        scenario.control_period,
    )


def _add_actuators(builder, torque, scenario: Scenario, n: int):
    """The torque that reaches the joints: the command through the scenario's actuators
    (limit, slew rate, lag; fara_drake/plant/actuators.py)."""
    return add_actuators(
        builder,
        torque,
        scenario.actuators,
        scenario.perturbations.torque_limit,
        n,
        scenario.control_period,
    )
