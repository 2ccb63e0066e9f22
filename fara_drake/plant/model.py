"""The arm: URDF loading into a MultibodyPlant (paper section 4.1)."""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from pydrake.math import RigidTransform
from pydrake.multibody.parsing import Parser
from pydrake.multibody.plant import MultibodyPlant
from pydrake.multibody.tree import BodyIndex, JointActuatorIndex, SpatialInertia

from ..errors import ScenarioError
from ..resources import FARA_AT2_URDF, resolve_path
from .holding import hold_entries
from .loading import (
    add_models,
    check_joints,
    package_entries,
    resolve_arm_path,
    weld_base,
)
from .urdf_checks import check_urdf


@dataclass(frozen=True)
class ArmSpec:
    """Which arm to load and how to fix it to the world (fara_drake/plant/loading.py).

    `urdf` is a file path or a `package://` URL (`package://fara_drake/...` is the arm
    models shipped with the package) of a URDF, SDFormat or MJCF file; `packages` adds
    package folders (`NAME=DIR`, or a folder searched for package.xml files). `base_link`
    is the link welded to the world; empty means the model's own weld to the world if it
    has one, else its one root link. `joints` lists the actuated joints in control order;
    empty means every actuated joint in the file, in actuator order. The tip (where a
    payload sits) is the point `tip_offset` (m) in the frame of `tip_link`; an empty
    `tip_link` means the child link of the last actuated joint. `hold` lists URDF joints
    held fixed (`NAME=ANGLE` in rad, or `NAME` at 0), so the methods control the others.
    An empty `tip_offset` is
    the FARA AT2's flange (0.38, 0, 0) on the shipped three-joint arm, and refused for a
    payload on any other arm (`tip_point`).

    The plant's inertial unknowns (models/README.md, "Changing the model"). Link k is the
    child link of the k-th actuated joint (control order); each field holds one value per
    link or joint, one value for all, or nothing (the default: the URDF's values exactly):
    - `mass_scale`: link k's mass times s, with the same centre of mass and the same unit
      inertia (inertia per kg), i.e. the link made s times denser: its rotational inertia
      about any point, the COM included, is s times the URDF's too;
    - `inertia_scale`: link k's rotational inertia about its centre of mass times s, its
      mass and centre of mass unchanged (the mass spread further from or closer to the COM;
      gravity does not change). With both: m -> s_m m, I_cm -> s_m s_I I_cm;
    - `reflected_inertia`: joint k's reflected rotor inertia (kg m^2, rotor inertia x gear
      ratio^2, which Drake adds to H[k,k]), in place of the URDF's; 0 means no rotor.
    Scales must be positive and finite (a positive multiple of a valid central inertia is
    valid), reflected inertias finite and >= 0. Bodies that are no joint's child link
    (base, welded parts, a payload) are never changed. They are plant parameters, set in a
    plant context by `apply_arm_parameters`; every plant whose dynamics are evaluated gets
    them (the simulated plant, and the nominal model before its model-error factor)."""

    urdf: str = FARA_AT2_URDF
    base_link: str = ""
    joints: tuple[str, ...] = ()
    tip_link: str = ""
    tip_offset: tuple[float, ...] = ()
    packages: tuple[str, ...] = ()
    hold: tuple[str, ...] = ()
    mass_scale: tuple[float, ...] = ()
    inertia_scale: tuple[float, ...] = ()
    reflected_inertia: tuple[float, ...] = ()

    def __post_init__(self):
        path = resolve_arm_path(self.urdf, self.packages)
        if not path.is_file():
            raise ScenarioError(f"arm.urdf = {self.urdf!r}: no such file")
        check_urdf(path)  # masses, inertias, limits that Drake would accept or abort on
        if len(self.tip_offset) not in (0, 3):
            raise ScenarioError(f"arm.tip_offset = {self.tip_offset}: expected 3 numbers (m)")
        package_entries(self.packages)
        hold_entries(self.hold)
        for name, zero_ok in INERTIAL_FIELDS.items():
            object.__setattr__(self, name, _checked_values(name, getattr(self, name), zero_ok))
        if self.changes_inertia:  # lengths and physical validity need the URDF's links
            plant = make_plant(self)
            apply_arm_parameters(plant, plant.CreateDefaultContext(), self)

    @property
    def changes_inertia(self) -> bool:
        """Whether any inertial field is given (values equal to the URDF's change nothing)."""
        return any(getattr(self, name) for name in INERTIAL_FIELDS)

    def per_joint(self, name: str) -> tuple:
        """An inertial field with one value per joint (the URDF's reflected inertias, scale
        1, where it is empty), so that one element can be overridden; other fields as they
        are."""
        value = getattr(self, name)
        if name not in INERTIAL_FIELDS:
            return value
        plant = make_plant(self)
        n = plant.num_actuators()
        if value:
            return _broadcast(name, value, n, self)
        if name == "reflected_inertia":
            context = plant.CreateDefaultContext()
            return tuple(
                float(
                    plant.get_joint_actuator(JointActuatorIndex(k)).calc_reflected_inertia(context)
                )
                for k in range(n)
            )
        return (1.0,) * n

    @property
    def tip_point(self) -> tuple[float, ...]:
        """The tip in `tip_link`'s frame (m): `tip_offset`, or the FARA AT2's flange on the
        shipped three-joint arm; any other arm must give it."""
        if self.tip_offset:
            return tuple(self.tip_offset)
        if Path(self.path) == resolve_path(FARA_AT2_URDF):
            return FARA_TIP_OFFSET
        raise ScenarioError(
            f"arm.tip_offset = []: {self.urdf!r} is not the shipped FARA AT2, "
            f"so its tip must be given (3 numbers, m, in the frame of "
            f"arm.tip_link)"
        )

    @property
    def drawn_tip(self) -> tuple[float, ...]:
        """`tip_point`, or the tip link's origin where an arm gives none (for drawing)."""
        try:
            return self.tip_point
        except ScenarioError:
            return (0.0, 0.0, 0.0)

    @property
    def path(self) -> str:
        """The URDF as a file path."""
        return str(resolve_arm_path(self.urdf, self.packages))


FARA_TIP_OFFSET = (0.38, 0.0, 0.0)  # the flange, 0.38 m from the elbow (models/README.md)
# The inertial fields of ArmSpec, and whether 0 is admissible.
INERTIAL_FIELDS = {"mass_scale": False, "inertia_scale": False, "reflected_inertia": True}


def _checked_values(name: str, value, zero_ok: bool) -> tuple[float, ...]:
    rule = "a number >= 0" if zero_ok else "a positive number"
    if not isinstance(value, (tuple, list)):
        raise ScenarioError(
            f"arm.{name} = {value!r}: expected a list (one value, or one per joint)"
        )
    for i, x in enumerate(value):
        if (
            isinstance(x, bool)
            or not isinstance(x, (int, float))
            or not math.isfinite(x)
            or x < 0
            or (x == 0 and not zero_ok)
        ):
            raise ScenarioError(f"arm.{name}[{i}] = {x!r}: must be {rule}")
    return tuple(float(x) for x in value)


def _broadcast(name: str, values: tuple, n: int, arm: ArmSpec) -> tuple[float, ...]:
    if len(values) not in (1, n):
        raise ScenarioError(
            f"arm.{name} has {len(values)} values; give 1 or {n} (the "
            f"actuated joints of {arm.urdf})"
        )
    return tuple(values) * (n // len(values))


def apply_arm_parameters(plant: MultibodyPlant, context, arm: ArmSpec) -> None:
    """Sets `arm`'s mass_scale, inertia_scale and reflected_inertia (see ArmSpec) in
    `context`, a context of a plant built from `arm` that still has its URDF's parameters
    (apply once: the scales multiply what is there). Drake's
    SetDefaultContext and SetRandomContext reset parameters: call it after them. Does
    nothing for an arm that changes none (the URDF's model, bit for bit)."""
    if not arm.changes_inertia:
        return
    n = plant.num_actuators()
    actuators = [plant.get_joint_actuator(JointActuatorIndex(k)) for k in range(n)]
    masses = _broadcast("mass_scale", arm.mass_scale or (1.0,), n, arm)
    inertias = _broadcast("inertia_scale", arm.inertia_scale or (1.0,), n, arm)
    for k, actuator in enumerate(actuators):
        if masses[k] != 1.0 or inertias[k] != 1.0:
            body = actuator.joint().child_body()
            body.SetSpatialInertiaInBodyFrame(
                context,
                _scaled_inertia(
                    body.CalcSpatialInertiaInBodyFrame(context),
                    masses[k],
                    inertias[k],
                    f"{body.name()} (arm.mass_scale[{k}] = {masses[k]:g}, "
                    f"arm.inertia_scale[{k}] = {inertias[k]:g})",
                ),
            )
    if arm.reflected_inertia:
        for actuator, J in zip(
            actuators, _broadcast("reflected_inertia", arm.reflected_inertia, n, arm)
        ):
            if J == actuator.calc_reflected_inertia(context):
                continue  # the URDF's value, kept exactly
            ratio = actuator.gear_ratio(context)
            if ratio == 0.0:  # no gear: the rotor turns with the joint
                actuator.SetGearRatio(context, 1.0)
                ratio = 1.0
            actuator.SetRotorInertia(context, J / ratio**2)


def _scaled_inertia(
    M: SpatialInertia, mass_scale: float, inertia_scale: float, what: str
) -> SpatialInertia:
    """M (about the body origin) with mass x mass_scale and central inertia x both scales,
    the centre of mass kept; checked physically valid by Drake."""
    if M.get_mass() == 0.0:  # a massless link has no inertia to scale
        return M
    com = M.get_com()
    central = M.Shift(com).CalcRotationalInertia() * (mass_scale * inertia_scale)
    if not (
        math.isfinite(M.get_mass() * mass_scale) and np.isfinite(central.CopyToFullMatrix3()).all()
    ):
        raise ScenarioError(
            f"{what}: the link's scaled mass or inertia overflows (is not a finite number)"
        )
    if not central.CouldBePhysicallyValid():
        raise ScenarioError(
            f"{what}: the link's inertia about its centre of mass is not physically valid"
        )
    scaled = SpatialInertia.MakeFromCentralInertia(M.get_mass() * mass_scale, com, central)
    if not scaled.IsPhysicallyValid():
        raise ScenarioError(f"{what}: the link's spatial inertia is not physically valid")
    return scaled


def add_arm(plant: MultibodyPlant, arm: ArmSpec) -> None:
    """Parses the arm into `plant` and welds its base to the world. A file Drake cannot
    parse, or a missing base link, is a ScenarioError naming the field."""
    instances = parse_arm(Parser(plant), arm)
    if arm.tip_link:  # checked even without a payload: a wrong name is never ignored
        tip_body(plant, arm)
    weld_base(plant, arm, instances)


def parse_arm(parser: Parser, arm: ArmSpec) -> list:
    """The arm into `parser`'s plant (fara_drake/plant/loading.py); its model instances."""
    return add_models(parser, arm)


def _body_names(plant) -> list[str]:
    return [plant.get_body(BodyIndex(k)).name() for k in range(1, plant.num_bodies())]


def add_payload(plant: MultibodyPlant, arm: ArmSpec, mass: float) -> None:
    """A payload (a 1 cm solid sphere of `mass` kg) welded at the arm's tip; call before
    Finalize. It is added to the simulated plant only, so no controller's model knows it."""
    if mass <= 0:
        return
    tip = tip_body(plant, arm)
    payload = plant.AddRigidBody(
        "payload", tip.model_instance(), SpatialInertia.SolidSphereWithMass(mass, 0.01)
    )
    plant.WeldFrames(
        tip.body_frame(),
        payload.body_frame(),
        RigidTransform(np.asarray(arm.tip_point, dtype=float)),
    )


def tip_body(plant, arm: ArmSpec, model_instance=None):
    """The body the arm's tip point (`arm.tip_offset`) is fixed in: `arm.tip_link`, or the
    child of the last moving joint. `model_instance` picks one copy of the arm when the
    plant holds several."""
    where = () if model_instance is None else (model_instance,)
    if arm.tip_link:
        if not plant.HasBodyNamed(arm.tip_link, *where):
            raise ScenarioError(
                f"arm.tip_link = {arm.tip_link!r}: the URDF has no such link "
                f"(links: {', '.join(_body_names(plant))})"
            )
        return plant.GetBodyByName(arm.tip_link, *where)
    joints = [plant.get_joint(i) for i in plant.GetJointIndices(*where)]
    return [j for j in joints if j.num_velocities()][-1].child_body()


def make_plant(arm: ArmSpec = ArmSpec(), time_step: float = 0.0) -> MultibodyPlant:
    """A finalized stand-alone plant of the arm (gravity on, as by default)."""
    plant = MultibodyPlant(time_step)
    add_arm(plant, arm)
    plant.Finalize()
    check_joints(plant, arm)
    check_fully_actuated(plant, arm)
    return plant


def check_moving_joints(plant: MultibodyPlant, arm: ArmSpec) -> None:
    """A model with no moving joint (none in the file, or every one held) is refused."""
    if plant.num_positions() == 0:
        held = f"; arm.hold = {list(arm.hold)} holds every one" if arm.hold else ""
        raise ScenarioError(
            f"arm.urdf = {arm.urdf!r}: the model has no moving joint (links: "
            f"{', '.join(_body_names(plant))}){held}"
        )


def check_fully_actuated(plant: MultibodyPlant, arm: ArmSpec) -> None:
    """The controllers need one actuator per degree of freedom, in joint order."""
    check_moving_joints(plant, arm)
    n = plant.num_positions()
    actuated = {
        plant.get_joint_actuator(JointActuatorIndex(i)).joint().index()
        for i in range(plant.num_actuators())
    }
    free = [
        plant.get_joint(j).name()
        for j in plant.GetJointIndices()
        if plant.get_joint(j).num_velocities() and j not in actuated
    ]
    if free:
        raise ScenarioError(
            f"arm.urdf = {arm.urdf!r}: joint {free[0]!r} has no actuator (the arm is "
            f"underactuated: {plant.num_actuators()} actuators for {plant.num_velocities()} "
            f"joints); the methods need every moving joint actuated"
        )
    if plant.num_velocities() != n or plant.num_actuators() != n:
        raise ScenarioError(
            f"arm.urdf = {arm.urdf!r}: the controllers need a fully actuated arm of revolute "
            f"joints; it has {n} positions, {plant.num_velocities()} velocities and "
            f"{plant.num_actuators()} actuators"
        )
    if arm.joints:
        names = [plant.get_joint_actuator(JointActuatorIndex(i)).joint().name() for i in range(n)]
        if list(arm.joints) != names:
            raise ScenarioError(
                f"arm.joints = {list(arm.joints)}: the URDF's actuated joints, "
                f"in order, are {names}"
            )


def effort_limits(plant: MultibodyPlant) -> np.ndarray:
    """Per-actuator effort limits (N m) that Drake enforces on the actuation input."""
    return np.array(
        [
            plant.get_joint_actuator(JointActuatorIndex(i)).effort_limit()
            for i in range(plant.num_actuators())
        ]
    )


def worst_tde_condition(plant: MultibodyPlant, hbar, configurations, arm: ArmSpec | None = None):
    """max over q of ||I - H(q)^-1 Hbar||_2, the TDE condition of Remark 5 (it must stay
    below 1), and the configuration where it is largest. Checks a user's Hbar for any arm;
    with `arm` (the one `plant` was built from), on its inertial parameters."""
    context = plant.CreateDefaultContext()
    if arm is not None:
        apply_arm_parameters(plant, context, arm)
    hbar = np.diag(np.asarray(hbar, dtype=float))
    eye = np.eye(plant.num_velocities())
    worst, where = 0.0, None
    for q in configurations:
        plant.SetPositions(context, np.asarray(q, dtype=float))
        value = np.linalg.norm(eye - np.linalg.solve(plant.CalcMassMatrix(context), hbar), 2)
        if value > worst:
            worst, where = value, np.asarray(q, dtype=float)
    return worst, where
