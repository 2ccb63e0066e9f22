"""d(t), f(qdot) and the references, alone and as wired into the scenario diagram."""

import numpy as np
import pytest

from fara_drake.config.scenario import PAPER_CASES
from fara_drake.errors import InputError
from fara_drake.plant.forces import DisturbanceSpec, FrictionSpec
from fara_drake.plant.model import make_plant
from fara_drake.plant.references import EXPONENTIAL_CASE, SINUSOIDAL_CASE, ReferenceSpec
from fara_drake.sim.diagram import build_diagram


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
    rhs = (
        scenario.disturbance.value(t)
        - scenario.friction.value(qdot)
        - reference.CalcBiasTerm(ref_context)
        + reference.CalcGravityGeneralizedForces(ref_context)
    )
    np.testing.assert_allclose(
        qddot, np.linalg.solve(reference.CalcMassMatrix(ref_context), rhs), rtol=1e-12, atol=1e-12
    )


def test_disabled_forces_leave_the_port_unconnected():
    scenario = PAPER_CASES["exponential"].replace(
        disturbance=DisturbanceSpec(enabled=False), friction=FrictionSpec(enabled=False)
    )
    parts = build_diagram(scenario, "CTC")
    context = parts.plant.GetMyContextFromRoot(parts.diagram.CreateDefaultContext())
    assert not parts.plant.get_applied_generalized_force_input_port().HasValue(context)


@pytest.mark.parametrize(
    "spec",
    [
        EXPONENTIAL_CASE,
        SINUSOIDAL_CASE,
        ReferenceSpec("sinusoidal", (0.1,), (0.3,), frequency=2.5, phase=0.4),
    ],
)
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


# ---------------------------------------------------------------- by hand, section 4.3


def plant_acceleration(scenario, t, q, qdot):
    """The plant's qddot in the scenario diagram with tau = 0 (before the first sample)."""
    parts = build_diagram(scenario, "A5")
    context = parts.diagram.CreateDefaultContext()
    context.SetTime(t)
    plant_context = parts.plant.GetMyMutableContextFromRoot(context)
    parts.plant.SetPositionsAndVelocities(plant_context, np.r_[q, qdot])
    return parts, parts.plant.EvalTimeDerivatives(plant_context).CopyToVector()[3:]


def free_acceleration(q, qdot, generalized_force):
    """H^-1 (force - V qdot - g) of eq (1) on a plant without friction."""
    plant = make_plant()
    context = plant.CreateDefaultContext()
    plant.SetPositionsAndVelocities(context, np.r_[q, qdot])
    rhs = (
        generalized_force
        - plant.CalcBiasTerm(context)
        + plant.CalcGravityGeneralizedForces(context)
    )
    return np.linalg.solve(plant.CalcMassMatrix(context), rhs)


@pytest.mark.parametrize(
    "disturbance, friction",
    [
        (DisturbanceSpec(scale=2.0), FrictionSpec(enabled=False)),  # d alone, doubled
        (DisturbanceSpec(enabled=False), FrictionSpec(coulomb_width=1e-4)),  # f alone
        (DisturbanceSpec(enabled=False), FrictionSpec(enabled=False)),  # neither
    ],
)
def test_each_force_alone(disturbance, friction):
    """d(t) alone: 2 (2 sin t + sin 2t, ...) at t = 0.7; f alone: 2 qdot + 0.01 sat(qdot/1e-4),
    no damping left in the plant when friction is off."""
    t, q, qdot = 0.7, np.array([0.1, 0.3, -0.8]), np.array([0.3, -5e-5, 0.0])
    scenario = PAPER_CASES["sinusoidal"].replace(disturbance=disturbance, friction=friction)
    _, qddot = plant_acceleration(scenario, t, q, qdot)
    d = np.zeros(3)
    if disturbance.enabled:
        d = 2.0 * np.array(
            [
                2 * np.sin(t) + np.sin(2 * t),
                -np.sin(t) - np.sin(2 * t),
                0.5 * np.sin(t) - 0.5 * np.sin(2 * t),
            ]
        )
    f = np.zeros(3)
    if friction.enabled:
        f = 2.0 * qdot + 0.01 * np.array([1.0, -0.5, 0.0])  # sat(qdot / 1e-4)
    np.testing.assert_allclose(qddot, free_acceleration(q, qdot, d - f), rtol=1e-12, atol=1e-12)


def test_disturbance_scale_and_switch():
    t = np.pi / 2
    np.testing.assert_allclose(DisturbanceSpec(scale=2.0).value(t), [4.0, -2.0, 1.0], atol=1e-15)
    np.testing.assert_array_equal(DisturbanceSpec(enabled=False).value(t), [0.0, 0.0, 0.0])


def test_no_sign_system_without_coulomb_friction():
    """Only what is needed runs at the integrator's stages: no sign of qdot when the Coulomb
    coefficient is zero, and no force port source at all when both forces are off."""
    for coulomb, present in ((0.0, False), (0.01, True)):
        scenario = PAPER_CASES["sinusoidal"].replace(friction=FrictionSpec(coulomb=coulomb))
        names = {s.get_name() for s in build_diagram(scenario, "A5").diagram.GetSystems()}
        assert ("friction_sign" in names) == present


@pytest.mark.parametrize(
    "field, value",
    [("viscous", -1.0), ("coulomb", -0.01), ("coulomb_width", np.nan), ("viscous", np.inf)],
)
def test_friction_coefficients_must_be_finite_and_non_negative(field, value):
    with pytest.raises(InputError, match=f"friction.{field} = .*: must be >= 0"):
        FrictionSpec(**{field: value})


def test_references_by_hand():
    """Case 1 at t = 1 s: [0.2 - 0.2/e, 0.25 - 0.15/e, -0.3 + 0.2/e]; its rate is 1 and so is
    the default; a rate of 2 gives qdot_d = -2 A e^-2t and qddot_d = 4 A e^-2t. A sinusoid
    with phase 0.4 and frequency 2.5 at t = 0.3: c + A sin(1.15)."""
    q_d, qdot_d, qddot_d = EXPONENTIAL_CASE.evaluate(1.0)
    x = np.exp(-1.0) * np.array([-0.2, -0.15, 0.2])
    np.testing.assert_allclose(q_d, [0.2, 0.25, -0.3] + x, rtol=1e-15)
    np.testing.assert_allclose(qdot_d, -x, rtol=1e-15)
    np.testing.assert_allclose(qddot_d, x, rtol=1e-15)
    default = ReferenceSpec("exponential", (0.1,), (0.2,))
    assert default.evaluate(1.0)[0] == pytest.approx([0.1 + 0.2 * np.exp(-1.0)], rel=1e-15)
    fast = ReferenceSpec("exponential", (0.1,), (0.2,), rate=2.0)
    _, v, a = fast.evaluate(0.5)
    assert v == pytest.approx([-0.4 * np.exp(-1.0)]) and a == pytest.approx([0.8 * np.exp(-1.0)])
    wave = ReferenceSpec("sinusoidal", (0.1,), (0.3,), frequency=2.5, phase=0.4)
    q, v, a = wave.evaluate(0.3)
    assert q == pytest.approx([0.1 + 0.3 * np.sin(1.15)], rel=1e-15)
    assert v == pytest.approx([0.75 * np.cos(1.15)]) and a == pytest.approx(
        [-1.875 * np.sin(1.15)]
    )
    unit = ReferenceSpec("sinusoidal", (0.0,), (1.0,))  # default frequency 1, phase 0
    assert unit.evaluate(0.5)[0] == pytest.approx([np.sin(0.5)], rel=1e-15)
    q_d, _, _ = SINUSOIDAL_CASE.evaluate(1.0)
    np.testing.assert_allclose(
        q_d, [0.2 * np.sin(1.0), 0.1 + 0.15 * np.sin(1.0), -0.1 - 0.2 * np.sin(1.0)], rtol=1e-15
    )
