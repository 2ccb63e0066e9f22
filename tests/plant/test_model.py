"""The FARA AT2 model: structure, inertia, gravity, and the TDE condition of Remark 5."""

import itertools

import numpy as np
import pytest
from pydrake.multibody.tree import JointActuatorIndex, RevoluteJoint

from fara_drake.errors import InputError
from fara_drake.plant.model import ArmSpec, effort_limits, make_plant, worst_tde_condition
from fara_drake.plant.nominal import NominalModel

# Every configuration the two paper scenarios visit (with margin): H does not depend
# on the waist angle q1, so the grid spans q2 and q3 (and q1 for completeness).
Q1 = np.linspace(-0.3, 0.3, 3)
Q2 = np.linspace(-0.4, 0.5, 19)
Q3 = np.linspace(-1.4, 0.3, 35)
HBAR = np.diag([0.4, 0.8, 0.2])


@pytest.fixture(scope="module")
def plant():
    return make_plant()


def mass_matrices(plant):
    context = plant.CreateDefaultContext()
    for q in itertools.product(Q1, Q2, Q3):
        plant.SetPositions(context, np.array(q))
        yield np.array(q), plant.CalcMassMatrix(context)


def test_urdf_has_three_revolute_joints_and_actuators(plant):
    assert plant.num_positions() == 3 and plant.num_velocities() == 3
    assert plant.num_actuators() == 3
    joints = [plant.get_joint_actuator(JointActuatorIndex(i)).joint() for i in range(3)]
    assert all(isinstance(j, RevoluteJoint) for j in joints)
    axes = [tuple(j.revolute_axis()) for j in joints]
    assert axes == [(0, 0, 1), (0, 1, 0), (0, 1, 0)]  # waist vertical, shoulder || elbow


def test_rotor_inertia_is_reflected(plant):
    context = plant.CreateDefaultContext()
    reflected = [
        plant.get_joint_actuator(JointActuatorIndex(i)).calc_reflected_inertia(context)
        for i in range(3)
    ]
    np.testing.assert_allclose(reflected, [0.45, 0.5, 0.192])


def test_effort_limits_are_explicit(plant):
    np.testing.assert_array_equal(effort_limits(plant), [1500.0, 1500.0, 1500.0])


def test_mass_matrix_is_symmetric_positive_definite(plant):
    for q, H in mass_matrices(plant):
        np.testing.assert_allclose(H, H.T, atol=1e-14, err_msg=f"q = {q}")
        assert np.linalg.eigvalsh(H).min() > 0.1, f"q = {q}"


def test_tde_condition_of_remark5_holds(plant):
    worst, where = worst_tde_condition(plant, np.diag(HBAR), itertools.product(Q1, Q2, Q3))
    print(f"worst ||I - H^-1 Hbar||_2 = {worst:.4f} at q = {where}")
    assert worst < 1.0


def test_gravity_matches_hand_derivation(plant):
    # Potential energy with the upper arm along z at q2 = 0 and the forearm along x at q3 = 0:
    # U = m2 g (c2 cos q2) + m3 g (L2 cos q2 - c3 sin(q2 + q3)) + const, g(q) = dU/dq.
    m2, c2, m3, c3, L2, g0 = 4.5, 0.15, 2.8, 0.17, 0.30, 9.81
    q = np.array([0.3, 0.4, -0.7])
    g2 = -m2 * g0 * c2 * np.sin(q[1]) - m3 * g0 * (L2 * np.sin(q[1]) + c3 * np.cos(q[1] + q[2]))
    g3 = -m3 * g0 * c3 * np.cos(q[1] + q[2])
    context = plant.CreateDefaultContext()
    plant.SetPositions(context, q)
    g_drake = -plant.CalcGravityGeneralizedForces(context)
    np.testing.assert_allclose(g_drake, [0.0, g2, g3], atol=1e-12)


def test_nominal_model_is_exactly_scaled(plant):
    nominal = NominalModel(ArmSpec(), 0.9)
    context = plant.CreateDefaultContext()
    q, v = np.array([0.1, 0.2, -0.5]), np.array([0.3, -0.2, 0.5])
    plant.SetPositionsAndVelocities(context, np.r_[q, v])
    H, Vqdot, g = nominal.terms(q, v)
    np.testing.assert_allclose(H, 0.9 * plant.CalcMassMatrix(context), atol=1e-14)
    np.testing.assert_allclose(Vqdot, 0.9 * plant.CalcBiasTerm(context), atol=1e-14)
    np.testing.assert_allclose(g, -0.9 * plant.CalcGravityGeneralizedForces(context), atol=1e-14)


def test_bad_uncertainty_factor_is_rejected():
    with pytest.raises(InputError, match="model_uncertainty = -1"):
        NominalModel(ArmSpec(), -1.0)


def test_missing_urdf_is_named():
    with pytest.raises(InputError, match="arm.urdf = '/nope.urdf'"):
        ArmSpec(urdf="/nope.urdf")
