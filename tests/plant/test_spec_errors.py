"""The plant's specs refuse a bad field with a ScenarioError (an InputError: the command
line's exit 2) naming it, never with a ValueError (issue 17: the command line reports any
other exception as fara-drake's own bug). Each spec is built directly, as a library user
would, not through the scenario loader (which wrapped ValueErrors before)."""

from __future__ import annotations

import pytest

from fara_drake.errors import ScenarioError
from fara_drake.plant.actuators import ActuatorError, ActuatorSpec
from fara_drake.plant.forces import DisturbanceSpec, FrictionSpec
from fara_drake.plant.model import ArmSpec
from fara_drake.plant.references import ReferenceSpec
from fara_drake.plant.sensors import SensorError, SensorSpec

CASES = [
    (lambda: SensorSpec(delay=-1), SensorError, "sensors.delay = -1"),
    (lambda: SensorSpec(velocity="guess"), SensorError, "sensors.velocity = 'guess': must be"),
    (lambda: ActuatorSpec(lag=(0.01, -0.01)), ActuatorError, r"actuators.lag\[1\] = -0.01"),
    (
        lambda: DisturbanceSpec(amplitudes=((1.0,), (1.0,)), frequencies=(1.0, 2.0)),
        ScenarioError,
        r"disturbance.amplitudes = .*: each joint needs one amplitude per frequency \(2\)",
    ),
    (lambda: FrictionSpec(viscous=-0.1), ScenarioError, "friction.viscous = -0.1: must be >= 0"),
    (lambda: FrictionSpec(coulomb=()), ScenarioError, r"friction.coulomb = \[\]: give one"),
    (
        lambda: ReferenceSpec(kind="ramp", offset=(0.0,), amplitude=(1.0,)),
        ScenarioError,
        "reference.kind = 'ramp': must be one of",
    ),
    (
        lambda: ReferenceSpec(kind="sinusoidal", offset=(0.0, 0.0), amplitude=(1.0,)),
        ScenarioError,
        "reference.offset has 2 values and reference.amplitude 1: they must match",
    ),
    (
        lambda: ArmSpec(urdf="package://no_such_package/arm.urdf"),
        ScenarioError,
        r"arm.urdf = 'package://no_such_package/arm.urdf': cannot be resolved",
    ),
]


@pytest.mark.parametrize("build, kind, message", CASES, ids=[c[2][:24] for c in CASES])
def test_a_bad_plant_field_is_a_scenario_error_not_a_value_error(build, kind, message):
    with pytest.raises(kind, match=message) as raised:
        build()
    assert isinstance(raised.value, ScenarioError) and not isinstance(raised.value, ValueError)


def test_a_per_joint_length_is_checked_against_the_arm():
    friction = FrictionSpec(viscous=(0.1, 0.2))
    with pytest.raises(ScenarioError, match="friction.viscous has 2 values; the arm has 3 joints"):
        friction.per_joint("viscous", 3)
