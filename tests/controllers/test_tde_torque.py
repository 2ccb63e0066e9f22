"""A5's `tde_torque`: eq (33)'s tau(t-j) as A5's command (default) or as the torque the
actuators delivered (docs/paper-notes.md, "Saturated actuators")."""

import numpy as np
import pytest

from fara_drake.config.scenario import PAPER_CASES, apply_overrides
from fara_drake.controllers import get_method
from fara_drake.controllers.params import ParameterError
from fara_drake.errors import InputError
from fara_drake.sim.diagram import build_diagram
from fara_drake.sim.simulation import resolve_params, simulate

APPLIED = {"params.A5.tde_torque": "applied"}


@pytest.mark.parametrize("case", ["exponential", "sinusoidal"])
def test_without_limits_applied_and_commanded_are_the_same_run_bit_for_bit(case):
    scenario = apply_overrides(PAPER_CASES[case], {"duration": 1.6})
    commanded = simulate(scenario, "A5")
    applied = simulate(apply_overrides(scenario, APPLIED), "A5")
    for key in ("t", "q", "v", "tau", "s"):
        assert np.array_equal(getattr(commanded, key), getattr(applied, key)), key
    # A limit above every torque of the run clamps nothing: still the same run.
    loose = {"perturbations.torque_limit": [1000.0]}
    limited = simulate(apply_overrides(scenario, {**APPLIED, **loose}), "A5")
    assert np.array_equal(commanded.tau, limited.tau) and np.array_equal(commanded.q, limited.q)


def test_the_port_exists_only_when_asked_and_the_diagram_feeds_it_the_clamped_torque():
    scenario = apply_overrides(
        PAPER_CASES["sinusoidal"], {"duration": 0.02, "perturbations.torque_limit": [150.0]}
    )
    plain = build_diagram(scenario, "A5").controller
    assert not plain.HasInputPort("applied_torque")
    applied = apply_overrides(scenario, APPLIED)
    parts = build_diagram(applied, "A5", resolve_params(applied, "A5"))
    assert parts.controller.HasInputPort("applied_torque")
    run = simulate(applied, "A5")
    # tau_applied[k] is what the plant got over [t_k, t_k+1), after the limits; the torque
    # line of A5's memory after the update at t_k holds it for k-1 (j = 1 ms: one entry).
    assert np.abs(run.tau_applied).max() == 150.0 < np.abs(run.tau).max()
    from pydrake.systems.analysis import ApplySimulatorConfig, Simulator

    simulator = Simulator(parts.diagram)
    ApplySimulatorConfig(applied.simulator, simulator)
    context = simulator.get_mutable_context()
    plant_context = parts.plant.GetMyMutableContextFromRoot(context)
    parts.plant.SetPositions(plant_context, np.asarray(applied.q0))
    steps = 6
    simulator.AdvanceTo(steps * applied.control_period + 1e-6)  # the update at t_6 done
    ctrl_context = parts.controller.GetMyContextFromRoot(context)
    memory = ctrl_context.get_discrete_state(2).get_value()
    n = applied.num_joints
    newest = memory[2 * n : 3 * n]  # [q_k, q_(k-1), tau line]
    assert np.array_equal(newest, run.tau_applied[steps - 1])
    assert np.any(np.abs(run.tau[steps - 1]) > 150.0)  # a clamped sample, not a trivial one


def test_binding_limits_change_what_the_estimate_reads():
    scenario = apply_overrides(
        PAPER_CASES["sinusoidal"],
        {"duration": 1.6, "perturbations.torque_limit": [150.0, 300.0, 100.0]},
    )
    commanded = simulate(scenario, "A5")
    applied = simulate(apply_overrides(scenario, APPLIED), "A5")
    assert not np.array_equal(commanded.q, applied.q)
    for run in (commanded, applied):
        assert np.all(np.abs(run.tau_applied) <= np.array([150.0, 300.0, 100.0]))


def test_a_bad_setting_is_refused_by_name():
    with pytest.raises(
        ParameterError, match="tde_torque = 'delivered' must be one of 'commanded', 'applied'"
    ):
        get_method("A5").params().with_overrides({"tde_torque": "delivered"})
    assert get_method("A5").params().tde_torque == "commanded"


def test_a5r_refuses_the_setting_it_replaces_by_its_anti_windup():
    with pytest.raises(InputError, match="A5R: parameter tde_torque = 'applied': A5R feeds"):
        get_method("A5R").params().with_overrides({"tde_torque": "applied"})
