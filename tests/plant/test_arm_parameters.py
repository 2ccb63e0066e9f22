"""The arm's inertial unknowns (ArmSpec.mass_scale, inertia_scale, reflected_inertia): what
each changes in H and g, checked against hand derivations, and that every plant whose
dynamics are used (the simulated one, the nominal model) gets them."""

import itertools

import numpy as np
import pytest
from pydrake.multibody.tree import JacobianWrtVariable

from fara_drake.config.scenario import PAPER_CASES, ScenarioError, apply_overrides
from fara_drake.plant.model import ArmSpec, apply_arm_parameters, make_plant, worst_tde_condition
from fara_drake.plant.nominal import NominalModel
from fara_drake.resources import models_dir
from fara_drake.sim.diagram import build_diagram
from fara_drake.sim.simulation import simulate

# The URDF's link 2 and link 3 (models/README.md): mass, COM offset along the link, length.
M2, C2, M3, C3, L2, G0 = 4.5, 0.15, 2.8, 0.17, 0.30, 9.81
I3 = np.diag([0.0030, 0.0254, 0.0254])  # link3's inertia about its COM, link frame
REFLECTED = np.array([0.45, 0.5, 0.192])
Q = np.array([0.3, 0.4, -0.7])


def context_of(arm: ArmSpec, q=Q):
    plant = make_plant(arm)
    context = plant.CreateDefaultContext()
    apply_arm_parameters(plant, context, arm)
    plant.SetPositions(context, q)
    return plant, context


def mass_matrix(arm: ArmSpec, q=Q) -> np.ndarray:
    plant, context = context_of(arm, q)
    return plant.CalcMassMatrix(context)


def gravity(arm: ArmSpec, q=Q) -> np.ndarray:
    """g(q) of eq (1) (Drake's gravity generalized force, negated)."""
    plant, context = context_of(arm, q)
    return -plant.CalcGravityGeneralizedForces(context)


def test_doubling_link3s_mass_doubles_its_gravity_torques():
    # g3 = -m3 g c3 cos(q2 + q3); g2 has m2's term and m3 g (L2 sin q2 + c3 cos(q2 + q3)).
    m3 = 2.0 * M3
    g2 = -M2 * G0 * C2 * np.sin(Q[1]) - m3 * G0 * (L2 * np.sin(Q[1]) + C3 * np.cos(Q[1] + Q[2]))
    g3 = -m3 * G0 * C3 * np.cos(Q[1] + Q[2])
    np.testing.assert_allclose(
        gravity(ArmSpec(mass_scale=(1.0, 1.0, 2.0))), [0.0, g2, g3], atol=1e-12
    )


def test_a_single_mass_scale_applies_to_every_link():
    np.testing.assert_allclose(
        gravity(ArmSpec(mass_scale=(1.3,))), 1.3 * gravity(ArmSpec()), rtol=1e-14, atol=1e-14
    )
    np.testing.assert_allclose(
        mass_matrix(ArmSpec(mass_scale=(1.3,))),
        1.3 * mass_matrix(ArmSpec(reflected_inertia=(0.0,))) + np.diag(REFLECTED),
        rtol=1e-13,
        atol=1e-15,
    )


def test_inertia_scale_multiplies_link3s_central_inertia_term_and_leaves_gravity():
    # Link 3 turns by theta = q2 + q3 about y after the waist's q1 about z, so its angular
    # velocity in its own frame is qd1 (-sin theta, 0, cos theta) + (qd2 + qd3) (0, 1, 0),
    # and 1/2 w^T I3 w puts this in H (I3 diagonal):
    s = 1.7
    theta = Q[1] + Q[2]
    ixx, iyy, izz = np.diag(I3)
    central = np.array(
        [[ixx * np.sin(theta) ** 2 + izz * np.cos(theta) ** 2, 0, 0], [0, iyy, iyy], [0, iyy, iyy]]
    )
    arm = ArmSpec(inertia_scale=(1.0, 1.0, s))
    np.testing.assert_allclose(
        mass_matrix(arm) - mass_matrix(ArmSpec()), (s - 1) * central, atol=1e-14
    )
    np.testing.assert_allclose(gravity(arm), gravity(ArmSpec()), atol=1e-14)


def test_mass_scale_with_inverse_inertia_scale_changes_only_the_translational_term():
    # s_m m with I_cm x s_m s_I = I_cm: H changes by (s_m - 1) m3 Jv^T Jv of link3's COM.
    s = 1.6
    arm = ArmSpec(mass_scale=(1.0, 1.0, s), inertia_scale=(1.0, 1.0, 1.0 / s))
    plant, context = context_of(ArmSpec())
    link3 = plant.GetBodyByName("link3")
    Jv = plant.CalcJacobianTranslationalVelocity(
        context,
        JacobianWrtVariable.kV,
        link3.body_frame(),
        [C3, 0, 0],
        plant.world_frame(),
        plant.world_frame(),
    )
    np.testing.assert_allclose(
        mass_matrix(arm) - mass_matrix(ArmSpec()), (s - 1) * M3 * Jv.T @ Jv, atol=1e-13
    )


def test_reflected_inertia_is_added_to_the_diagonal_of_H():
    bare = mass_matrix(ArmSpec(reflected_inertia=(0.0,)))
    np.testing.assert_allclose(mass_matrix(ArmSpec()) - bare, np.diag(REFLECTED), atol=1e-14)
    J = 0.37
    np.testing.assert_allclose(
        mass_matrix(ArmSpec(reflected_inertia=(0.0, 0.0, J))) - bare,
        np.diag([0.0, 0.0, J]),
        atol=1e-14,
    )


def test_the_urdfs_values_written_out_are_the_urdf_bit_for_bit():
    arm = ArmSpec(
        mass_scale=(1.0,),
        inertia_scale=(1.0, 1.0, 1.0),
        reflected_inertia=tuple(ArmSpec().per_joint("reflected_inertia")),
    )
    assert np.array_equal(mass_matrix(arm), mass_matrix(ArmSpec()))
    assert ArmSpec().per_joint("mass_scale") == (1.0, 1.0, 1.0)
    np.testing.assert_allclose(ArmSpec().per_joint("reflected_inertia"), REFLECTED)


def test_without_rotors_the_tde_condition_of_remark5_fails():
    # models/README.md: the bare links fail ||I - H^-1 Hbar|| < 1; the rotors make it hold.
    grid = list(itertools.product([0.0], np.linspace(-0.4, 0.5, 7), np.linspace(-1.4, 0.3, 9)))
    hbar = [0.4, 0.8, 0.2]
    bare = ArmSpec(reflected_inertia=(0.0,))
    assert worst_tde_condition(make_plant(), hbar, grid)[0] < 1.0
    assert worst_tde_condition(make_plant(bare), hbar, grid, bare)[0] > 1.0


@pytest.mark.parametrize(
    "field, value, message",
    [
        ("mass_scale", (0.0,), r"arm.mass_scale\[0\] = 0.0: must be a positive number"),
        ("inertia_scale", (1.0, -2.0, 1.0), r"arm.inertia_scale\[1\] = -2.0: must be a positive"),
        ("mass_scale", (float("inf"),), r"arm.mass_scale\[0\] = inf: must be a positive"),
        (
            "reflected_inertia",
            (-0.1,),
            r"arm.reflected_inertia\[0\] = -0.1: must be a number >= 0",
        ),
        ("inertia_scale", (1.0, 2.0), r"arm.inertia_scale has 2 values; give 1 or 3"),
        ("mass_scale", 2.0, r"arm.mass_scale = 2.0: expected a list"),
        ("reflected_inertia", ("a",), r"arm.reflected_inertia\[0\] = 'a': must be a number"),
    ],
)
def test_bad_values_are_rejected_naming_the_field(field, value, message):
    with pytest.raises(ScenarioError, match=message):
        ArmSpec(**{field: value})


def test_bad_values_through_overrides_are_rejected_naming_the_field():
    with pytest.raises(ScenarioError, match=r"arm.mass_scale\[0\] = -1.0"):
        apply_overrides(PAPER_CASES["sinusoidal"], {"arm.mass_scale[0]": -1.0})
    with pytest.raises(ScenarioError, match=r"arm.reflected_inertia has 3 elements"):
        apply_overrides(PAPER_CASES["sinusoidal"], {"arm.reflected_inertia[3]": 0.1})
    with pytest.raises(ScenarioError, match=r"arm.mass_scale has 3 values; give 1 or 6"):
        ArmSpec(urdf=str(models_dir() / "fara_at2_6dof.urdf"), mass_scale=(1.0, 1.0, 1.0))


def test_an_element_override_fills_the_rest_with_the_urdfs_values():
    scenario = apply_overrides(
        PAPER_CASES["sinusoidal"], {"arm.mass_scale[2]": 1.5, "arm.reflected_inertia[0]": 0.3}
    )
    assert scenario.arm.mass_scale == (1.0, 1.0, 1.5)
    np.testing.assert_allclose(scenario.arm.reflected_inertia, [0.3, 0.5, 0.192])


CHANGED = {
    "arm.mass_scale[2]": 1.5,
    "arm.inertia_scale": [1.2, 0.8, 1.1],
    "arm.reflected_inertia[1]": 0.7,
}


def test_the_nominal_model_is_0_9_times_the_changed_simulated_plant():
    scenario = apply_overrides(PAPER_CASES["sinusoidal"], CHANGED)
    parts = build_diagram(scenario, "A1")
    plant = parts.plant
    context = plant.GetMyMutableContextFromRoot(parts.diagram.CreateDefaultContext())
    apply_arm_parameters(plant, context, scenario.arm)  # as simulate() does
    q, v, a = np.array([0.1, 0.2, -0.5]), np.array([0.3, -0.2, 0.5]), np.array([1.0, -2.0, 0.5])
    plant.SetPositionsAndVelocities(context, np.r_[q, v])
    # H a + C v + g without the plant's joint damping (friction, which no model knows).
    exact = (
        plant.CalcMassMatrix(context) @ a
        + plant.CalcBiasTerm(context)
        - plant.CalcGravityGeneralizedForces(context)
    )
    nominal = NominalModel(scenario.arm, 0.9)
    np.testing.assert_allclose(nominal.inverse_dynamics(q, v, a), 0.9 * exact, rtol=1e-12)
    urdf = NominalModel(ArmSpec(), 0.9).inverse_dynamics(q, v, a)
    assert np.abs(np.subtract(urdf, 0.9 * exact)).max() > 0.1  # the change is seen


def short(scenario, **changes):
    return apply_overrides(scenario, {"duration": 0.5, **changes})


def test_a_mass_override_changes_a_closed_loop_a1_run():
    base = short(PAPER_CASES["sinusoidal"])
    plain = simulate(base, "A1")
    heavier = simulate(apply_overrides(base, {"arm.mass_scale[2]": 1.5}), "A1")
    # A 50 % heavier forearm needs, at least, 0.5 m3 g c3 |cos(q2 + q3)| more holding torque
    # on joint 3 (plus its inertia's share of the acceleration): A1 knows it and pays it.
    q = heavier.q[-1]
    gravity_share = 0.5 * M3 * G0 * C3 * abs(np.cos(q[1] + q[2]))
    change = abs(heavier.tau[-1, 2] - plain.tau[-1, 2])
    print(
        f"joint-3 torque at 0.5 s: {plain.tau[-1, 2]:.3f} -> {heavier.tau[-1, 2]:.3f} N m "
        f"(extra gravity alone {gravity_share:.3f}); max |dq| "
        f"{np.abs(heavier.q - plain.q).max():.2e} rad"
    )
    assert change > 0.5 * gravity_share
    assert np.abs(heavier.q - plain.q).max() > 1e-6


def test_the_urdfs_values_written_out_leave_a_run_bit_for_bit_unchanged():
    base = short(PAPER_CASES["exponential"])
    explicit = apply_overrides(base, {"arm.mass_scale": [1.0], "arm.reflected_inertia[0]": 0.45})
    a, b = simulate(base, "A1"), simulate(explicit, "A1")
    assert np.array_equal(a.q, b.q) and np.array_equal(a.tau, b.tau)


def test_a_noisy_run_keeps_the_changed_arm():
    # SetRandomContext resets plant parameters; simulate() applies them after it.
    base = short(PAPER_CASES["sinusoidal"], **{"perturbations.noise_q": 1e-6})
    plain = simulate(base, "A5")
    changed = simulate(apply_overrides(base, {"arm.mass_scale[2]": 1.5}), "A5")
    assert np.abs(changed.q - plain.q).max() > 1e-5
