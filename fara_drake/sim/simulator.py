"""The Simulator of one built scenario at its initial state, shared by a run and by the
first-sample check made before it (fara_drake.sim.preflight)."""

from __future__ import annotations

import numpy as np
from pydrake.common import RandomGenerator
from pydrake.systems.analysis import ApplySimulatorConfig, Simulator

from ..config.scenario import Scenario
from ..plant.model import apply_arm_parameters


def initial_simulator(scenario: Scenario, parts) -> Simulator:
    """A Simulator of `parts` (build_diagram's) at the scenario's initial state: noise
    seeded, the arm's parameters, q0 and v0, the integrator configured."""
    simulator = Simulator(parts.diagram)
    context = simulator.get_mutable_context()
    if scenario.perturbations.noisy:
        parts.diagram.SetRandomContext(context, RandomGenerator(scenario.perturbations.seed))
    plant_context = parts.plant.GetMyMutableContextFromRoot(context)
    apply_arm_parameters(parts.plant, plant_context, scenario.arm)  # SetRandomContext resets them
    parts.plant.SetPositions(plant_context, np.asarray(scenario.q0))
    parts.plant.SetVelocities(plant_context, np.asarray(scenario.v0))
    configure_integrator(simulator, scenario)
    return simulator


def configure_integrator(simulator: Simulator, scenario: Scenario) -> None:
    config = scenario.simulator
    ApplySimulatorConfig(config, simulator)
    if config.use_error_control:
        integrator = simulator.get_mutable_integrator()
        integrator.set_requested_minimum_step_size(scenario.min_step_size)
        integrator.set_throw_on_minimum_step_size_violation(False)
