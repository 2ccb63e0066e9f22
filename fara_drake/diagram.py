"""One scenario as one Drake Diagram: plant, force sources, reference, controller, loggers."""

from __future__ import annotations

from dataclasses import dataclass

from pydrake.multibody.plant import AddMultibodyPlantSceneGraph, MultibodyPlant
from pydrake.systems.framework import Diagram, DiagramBuilder
from pydrake.systems.primitives import Adder, VectorLogSink, LogVectorOutput

from .controllers import make_controller
from .controllers.params import ControllerParams
from .forces import add_disturbance, add_friction
from .guard import DivergenceGuard
from .model import add_arm, check_fully_actuated
from .references import ReferenceSource
from .scenario import Scenario


@dataclass
class ScenarioDiagram:
    diagram: Diagram
    plant: MultibodyPlant
    controller: object
    loggers: dict[str, VectorLogSink]
    scene_graph: object


def build_diagram(scenario: Scenario, controller: str, params: ControllerParams | None = None,
                  meshcat=None) -> ScenarioDiagram:
    """The closed loop of `scenario` under method `controller` (A1-A5, CTC).

    With `meshcat`, a MeshcatVisualizer draws the arm."""
    builder = DiagramBuilder()
    plant, scene_graph = AddMultibodyPlantSceneGraph(builder, time_step=0.0)
    plant.set_name("plant")
    add_arm(plant, scenario.arm)
    plant.Finalize()
    check_fully_actuated(plant, scenario.arm)
    n = plant.num_positions()
    if n != scenario.num_joints:
        raise ValueError(f"scenario {scenario.name!r} has {scenario.num_joints} joints; "
                         f"the arm has {n}")

    _add_forces(builder, plant, scenario, n)
    reference = builder.AddNamedSystem("reference", ReferenceSource(scenario.reference))
    ctrl = builder.AddNamedSystem("controller", make_controller(
        controller, params, scenario.arm, n, scenario.model_uncertainty,
        scenario.control_period))
    builder.Connect(plant.get_state_output_port(), ctrl.GetInputPort("state"))
    builder.Connect(reference.get_output_port(), ctrl.GetInputPort("reference"))
    builder.Connect(ctrl.GetOutputPort("torque"), plant.get_actuation_input_port())

    period = scenario.control_period
    guard = builder.AddNamedSystem("divergence_guard", DivergenceGuard(n, period))
    builder.Connect(plant.get_state_output_port(), guard.get_input_port())
    loggers = {
        "state": LogVectorOutput(plant.get_state_output_port(), builder, period),
        "reference": LogVectorOutput(reference.get_output_port(), builder, period),
        "torque": LogVectorOutput(ctrl.GetOutputPort("torque"), builder, period),
    }
    if ctrl.HasOutputPort("sliding_surface"):
        loggers["sliding_surface"] = LogVectorOutput(
            ctrl.GetOutputPort("sliding_surface"), builder, period)
    if meshcat is not None:
        from pydrake.geometry import MeshcatVisualizer
        MeshcatVisualizer.AddToBuilder(builder, scene_graph, meshcat)
    diagram = builder.Build()
    diagram.set_name(f"{scenario.name}-{controller}")
    return ScenarioDiagram(diagram, plant, ctrl, loggers, scene_graph)


def _add_forces(builder, plant, scenario: Scenario, n: int) -> None:
    """d(t) - f(qdot) into the plant's applied generalized force port."""
    sources = []
    if scenario.disturbance.enabled:
        sources.append(add_disturbance(builder, scenario.disturbance, n))
    if scenario.friction.enabled:
        sources.append(add_friction(builder, scenario.friction, plant.get_state_output_port(), n))
    if not sources:
        return
    total = builder.AddNamedSystem("applied_force", Adder(len(sources), n))
    for i, port in enumerate(sources):
        builder.Connect(port, total.get_input_port(i))
    builder.Connect(total.get_output_port(), plant.get_applied_generalized_force_input_port())
