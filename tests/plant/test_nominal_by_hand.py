"""NominalModel: Hhat = 0.9 H, Vhat = 0.9 V, ghat = 0.9 g (section 4.3), against a fresh plant
of the same URDF and against a one-link arm whose dynamics are written by hand."""

import math

import numpy as np
import pytest
from paper_equations import paper_inverse_dynamics

from fara_drake.errors import InputError
from fara_drake.plant.model import ArmSpec, make_plant
from fara_drake.plant.nominal import NominalModel

STATES = [  # (q, qdot, qddot)
    (np.array([0.1, 0.3, -0.8]), np.array([0.3, -0.2, 0.5]), np.array([1.0, -2.0, 0.5])),
    (np.array([-1.2, 0.9, 1.4]), np.array([-2.0, 1.5, 3.0]), np.array([0.0, 0.0, 0.0])),
    (np.array([0.0, -0.5, 2.0]), np.array([0.0, 0.0, 0.0]), np.array([-3.0, 4.0, -1.0])),
]


@pytest.mark.parametrize("q, qdot, qddot", STATES)
@pytest.mark.parametrize("factor", [0.9, 1.0, 1.3])
def test_inverse_dynamics_is_the_scaled_plant(q, qdot, qddot, factor):
    """factor (H(q) qddot + C(q, qdot) qdot - tau_g(q)) from an unscaled plant."""
    model = NominalModel(ArmSpec(), factor)
    tau = model.inverse_dynamics(q.tolist(), qdot.tolist(), qddot.tolist())
    np.testing.assert_allclose(
        tau, paper_inverse_dynamics(q, qdot, qddot, factor), rtol=1e-12, atol=1e-12
    )


@pytest.mark.parametrize("q, qdot, qddot", STATES)
def test_terms_are_the_scaled_plant_terms(q, qdot, qddot):
    model = NominalModel(ArmSpec(), 0.9)
    H, Vqdot, g = model.terms(q, qdot)
    plant = make_plant()
    context = plant.CreateDefaultContext()
    plant.SetPositionsAndVelocities(context, np.r_[q, qdot])
    np.testing.assert_allclose(H, 0.9 * plant.CalcMassMatrix(context), rtol=1e-12, atol=1e-15)
    np.testing.assert_allclose(Vqdot, 0.9 * plant.CalcBiasTerm(context), rtol=1e-12, atol=1e-14)
    np.testing.assert_allclose(
        g, -0.9 * plant.CalcGravityGeneralizedForces(context), rtol=1e-12, atol=1e-14
    )
    np.testing.assert_allclose(
        H @ qddot + Vqdot + g, model.inverse_dynamics(q, qdot, qddot), rtol=1e-12, atol=1e-12
    )


MASS, COM, IYY, ROTOR, GEAR = 2.0, 0.3, 0.05, 1e-4, 50.0

ONE_LINK = f"""<?xml version="1.0"?>
<robot name="one_link" xmlns:drake="http://drake.mit.edu">
  <link name="base"/>
  <link name="arm">
    <inertial>
      <origin xyz="{COM} 0 0"/>
      <mass value="{MASS}"/>
      <inertia ixx="0.01" ixy="0" ixz="0" iyy="{IYY}" iyz="0" izz="{IYY}"/>
    </inertial>
  </link>
  <joint name="shoulder" type="revolute">
    <parent link="base"/>
    <child link="arm"/>
    <axis xyz="0 1 0"/>
    <limit lower="-3" upper="3" effort="100" velocity="10"/>
  </joint>
  <transmission type="SimpleTransmission" name="shoulder_tr">
    <type>transmission_interface/SimpleTransmission</type>
    <joint name="shoulder"><hardwareInterface>EffortJointInterface</hardwareInterface></joint>
    <actuator name="shoulder_motor">
      <drake:rotor_inertia value="{ROTOR}"/>
      <drake:gear_ratio value="{GEAR}"/>
    </actuator>
  </transmission>
</robot>
"""


@pytest.mark.parametrize(
    "q, qdot, qddot",
    [(0.0, 0.0, 0.0), (0.7, 2.0, -1.5), (-2.1, -1.0, 3.0), (math.pi / 2, 0.5, 0.0)],
)
def test_one_link_arm_by_hand(tmp_path, q, qdot, qddot):
    """A link of mass m with its centre of mass at c on x, turning about y (gravity -z):
    at angle q the centre is at (c cos q, 0, -c sin q), gravity's torque about y is
    +m g c cos q, and the motor adds its reflected inertia rotor G^2. So
    tau = (Iyy + m c^2 + rotor G^2) qddot - m g c cos q (no velocity term for one joint),
    and the nominal model gives 0.9 times that."""
    urdf = tmp_path / "one_link.urdf"
    urdf.write_text(ONE_LINK)
    model = NominalModel(ArmSpec(urdf=str(urdf), base_link="base", tip_offset=(0, 0, 0)), 0.9)
    inertia = IYY + MASS * COM**2 + ROTOR * GEAR**2  # 0.05 + 0.18 + 0.25 = 0.48
    by_hand = 0.9 * (inertia * qddot - MASS * 9.81 * COM * math.cos(q))
    assert model.inverse_dynamics([q], [qdot], [qddot]) == pytest.approx(
        [by_hand], rel=1e-12, abs=1e-12
    )
    H, Vqdot, g = model.terms(np.array([q]), np.array([qdot]))
    assert H[0, 0] == pytest.approx(0.9 * 0.48, rel=1e-12)
    assert Vqdot[0] == pytest.approx(0.0, abs=1e-12)
    assert g[0] == pytest.approx(-0.9 * MASS * 9.81 * COM * math.cos(q), rel=1e-12, abs=1e-12)


@pytest.mark.parametrize("factor", [0.0, -0.9, math.nan, math.inf])
def test_uncertainty_factor_must_be_positive(factor):
    with pytest.raises(InputError, match="model_uncertainty = .*: must be a positive number"):
        NominalModel(ArmSpec(), factor)
