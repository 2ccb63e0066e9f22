"""d(t), f(qdot) and the references, alone and as wired into the scenario diagram."""

import numpy as np
import pytest

from fara_drake.diagram import build_diagram
from fara_drake.forces import DisturbanceSpec, FrictionSpec
from fara_drake.model import make_plant
from fara_drake.references import EXPONENTIAL_CASE, SINUSOIDAL_CASE, ReferenceSpec
from fara_drake.scenario import PAPER_CASES


def test_disturbance_at_known_points():
    d = DisturbanceSpec()
    np.testing.assert_allclose(d.value(0.0), [0, 0, 0], atol=1e-15)
    t = np.pi / 2  # sin t = 1, sin 2t = 0
    np.testing.assert_allclose(d.value(t), [2.0, -1.0, 0.5], atol=1e-15)
    t = np.pi / 4  # sin t = sqrt(2)/2, sin 2t = 1
    r = np.sqrt(2) / 2
    np.testing.assert_allclose(d.value(t), [2 * r + 1, -r - 1, 0.5 * r - 0.5], atol=1e-15)


def test_friction_at_known_points():
    f = FrictionSpec()
    np.testing.assert_allclose(f.value(np.array([0.5, -0.25, 0.0])), [1.01, -0.51, 0.0])
    # Inside the regularization width the sign is linear: half way gives half the force.
    wide = FrictionSpec(coulomb_width=1e-4)
    np.testing.assert_allclose(wide.value(np.array([0.5e-4])), [2 * 0.5e-4 + 0.005])
    exact = FrictionSpec(coulomb_width=0.0)
    np.testing.assert_allclose(exact.value(np.array([1e-9, -1e-9])), [0.01 + 2e-9, -0.01 - 2e-9])


@pytest.mark.parametrize("width", [1e-4, 1e-7, 0.0])
def test_diagram_applies_d_minus_f(width):
    """The plant's acceleration in the scenario diagram is H^-1 (tau + d - f - V qdot - g)
    of eq (1), with tau = 0 (the controller's state before its first sample)."""
    scenario = PAPER_CASES["sinusoidal"].replace(friction=FrictionSpec(coulomb_width=width))
    parts = build_diagram(scenario, "A5")
    context = parts.diagram.CreateDefaultContext()
    t, q, qdot = 0.7, np.array([0.1, 0.3, -0.8]), np.array([0.3, -1e-5, 0.0])
    context.SetTime(t)
    plant, plant_context = parts.plant, parts.plant.GetMyMutableContextFromRoot(context)
    plant.SetPositionsAndVelocities(plant_context, np.r_[q, qdot])
    qddot = plant.EvalTimeDerivatives(plant_context).CopyToVector()[3:]
    reference = make_plant()
    ref_context = reference.CreateDefaultContext()
    reference.SetPositionsAndVelocities(ref_context, np.r_[q, qdot])
    rhs = (scenario.disturbance.value(t) - scenario.friction.value(qdot)
           - reference.CalcBiasTerm(ref_context) + reference.CalcGravityGeneralizedForces(ref_context))
    np.testing.assert_allclose(qddot, np.linalg.solve(reference.CalcMassMatrix(ref_context), rhs),
                               rtol=1e-12, atol=1e-12)


def test_disabled_forces_leave_the_port_unconnected():
    scenario = PAPER_CASES["exponential"].replace(
        disturbance=DisturbanceSpec(enabled=False), friction=FrictionSpec(enabled=False))
    parts = build_diagram(scenario, "CTC")
    context = parts.plant.GetMyContextFromRoot(parts.diagram.CreateDefaultContext())
    assert not parts.plant.get_applied_generalized_force_input_port().HasValue(context)


@pytest.mark.parametrize("spec", [EXPONENTIAL_CASE, SINUSOIDAL_CASE,
                                  ReferenceSpec("sinusoidal", (0.1,), (0.3,), frequency=2.5,
                                                phase=0.4)])
def test_reference_derivatives_match_finite_differences(spec):
    h = 1e-5
    for t in (0.0 + 2 * h, 0.37, 2.0, 9.1):
        q_minus, _, _ = spec.evaluate(t - h)
        q, qdot, qddot = spec.evaluate(t)
        q_plus, qdot_plus, _ = spec.evaluate(t + h)
        _, qdot_minus, _ = spec.evaluate(t - h)
        np.testing.assert_allclose(qdot, (q_plus - q_minus) / (2 * h), atol=1e-9)
        np.testing.assert_allclose(qddot, (qdot_plus - qdot_minus) / (2 * h), atol=1e-9)


def test_paper_references_and_initial_errors():
    q_d, _, _ = EXPONENTIAL_CASE.evaluate(0.0)
    np.testing.assert_allclose(q_d, [0.0, 0.1, -0.1])
    np.testing.assert_allclose(EXPONENTIAL_CASE.evaluate(50.0)[0], [0.2, 0.25, -0.3])
    e0 = q_d - np.array(PAPER_CASES["exponential"].q0)
    np.testing.assert_allclose(np.degrees(e0), [8.594, 5.730, -5.730], atol=1e-3)
    q_d, _, _ = SINUSOIDAL_CASE.evaluate(np.pi / 2)
    np.testing.assert_allclose(q_d, [0.2, 0.25, -0.3])


def test_reference_source_outputs_the_stacked_reference():
    parts = build_diagram(PAPER_CASES["sinusoidal"], "CTC")
    context = parts.diagram.CreateDefaultContext()
    context.SetTime(1.3)
    source = parts.diagram.GetSubsystemByName("reference")
    value = source.get_output_port().Eval(source.GetMyContextFromRoot(context))
    np.testing.assert_allclose(value, np.concatenate(SINUSOIDAL_CASE.evaluate(1.3)))
