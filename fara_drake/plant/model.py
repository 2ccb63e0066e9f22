"""The arm: URDF loading into a MultibodyPlant (paper section 4.1)."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from pydrake.multibody.parsing import Parser
from pydrake.multibody.plant import MultibodyPlant
from pydrake.math import RigidTransform
from pydrake.multibody.tree import BodyIndex, JointActuatorIndex, SpatialInertia

from ..errors import ScenarioError
from ..resources import FARA_AT2_URDF, models_dir, package_map, resolve_path


@dataclass(frozen=True)
class ArmSpec:
    """Which URDF to load and how to fix it to the world.

    `urdf` is a file path or a `package://` URL (`package://fara_drake/...` is the arm
    models shipped with the package). `joints` lists the actuated joints in control order; empty means every
    actuated joint in the file, in actuator order. The tip (where a payload sits) is the
    point `tip_offset` (m) in the frame of `tip_link`; an empty `tip_link` means the child
    link of the last actuated joint. The default is the FARA AT2's flange.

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
    base_link: str = "base_link"
    joints: tuple[str, ...] = ()
    tip_link: str = ""
    tip_offset: tuple[float, ...] = (0.38, 0.0, 0.0)
    mass_scale: tuple[float, ...] = ()
    inertia_scale: tuple[float, ...] = ()
    reflected_inertia: tuple[float, ...] = ()

    def __post_init__(self):
        try:
            path = resolve_path(self.urdf)
        except ValueError as err:
            raise ScenarioError(f"arm.urdf = {err}") from None
        if not path.is_file():
            raise ScenarioError(f"arm.urdf = {self.urdf!r}: no such file")
        if len(self.tip_offset) != 3:
            raise ScenarioError(f"arm.tip_offset = {self.tip_offset}: expected 3 numbers (m)")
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
            return tuple(float(plant.get_joint_actuator(JointActuatorIndex(k))
                               .calc_reflected_inertia(context)) for k in range(n))
        return (1.0,) * n

    @property
    def path(self) -> str:
        """The URDF as a file path."""
        return str(resolve_path(self.urdf))


# The inertial fields of ArmSpec, and whether 0 is admissible.
INERTIAL_FIELDS = {"mass_scale": False, "inertia_scale": False, "reflected_inertia": True}


def _checked_values(name: str, value, zero_ok: bool) -> tuple[float, ...]:
    rule = "a number >= 0" if zero_ok else "a positive number"
    if not isinstance(value, (tuple, list)):
        raise ScenarioError(f"arm.{name} = {value!r}: expected a list (one value, or one per "
                            f"joint)")
    for i, x in enumerate(value):
        if isinstance(x, bool) or not isinstance(x, (int, float)) or not math.isfinite(x) \
                or x < 0 or (x == 0 and not zero_ok):
            raise ScenarioError(f"arm.{name}[{i}] = {x!r}: must be {rule}")
    return tuple(float(x) for x in value)


def _broadcast(name: str, values: tuple, n: int, arm: ArmSpec) -> tuple[float, ...]:
    if len(values) not in (1, n):
        raise ScenarioError(f"arm.{name} has {len(values)} values; give 1 or {n} (the "
                            f"actuated joints of {arm.urdf})")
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
            body.SetSpatialInertiaInBodyFrame(context, _scaled_inertia(
                body.CalcSpatialInertiaInBodyFrame(context), masses[k], inertias[k],
                f"{body.name()} (arm.mass_scale[{k}] = {masses[k]:g}, "
                f"arm.inertia_scale[{k}] = {inertias[k]:g})"))
    if arm.reflected_inertia:
        for actuator, J in zip(actuators, _broadcast("reflected_inertia",
                                                    arm.reflected_inertia, n, arm)):
            if J == actuator.calc_reflected_inertia(context):
                continue  # the URDF's value, kept exactly
            ratio = actuator.gear_ratio(context)
            if ratio == 0.0:  # no gear: the rotor turns with the joint
                actuator.SetGearRatio(context, 1.0)
                ratio = 1.0
            actuator.SetRotorInertia(context, J / ratio ** 2)


def _scaled_inertia(M: SpatialInertia, mass_scale: float, inertia_scale: float,
                    what: str) -> SpatialInertia:
    """M (about the body origin) with mass x mass_scale and central inertia x both scales,
    the centre of mass kept; checked physically valid by Drake."""
    if M.get_mass() == 0.0:  # a massless link has no inertia to scale
        return M
    com = M.get_com()
    central = M.Shift(com).CalcRotationalInertia() * (mass_scale * inertia_scale)
    if not central.CouldBePhysicallyValid():
        raise ScenarioError(f"{what}: the link's inertia about its centre of mass is not "
                            f"physically valid")
    scaled = SpatialInertia.MakeFromCentralInertia(M.get_mass() * mass_scale, com, central)
    if not scaled.IsPhysicallyValid():
        raise ScenarioError(f"{what}: the link's spatial inertia is not physically valid")
    return scaled


def add_arm(plant: MultibodyPlant, arm: ArmSpec) -> None:
    """Parses the arm into `plant` and welds its base to the world. A file Drake cannot
    parse, or a missing base link, is a ScenarioError naming the field."""
    parse_arm(Parser(plant), arm)
    if not plant.HasBodyNamed(arm.base_link):
        raise ScenarioError(f"arm.base_link = {arm.base_link!r}: the URDF has no such link "
                            f"(links: {', '.join(_body_names(plant))})")
    if arm.tip_link:  # checked even without a payload: a wrong name is never ignored
        tip_body(plant, arm)
    plant.WeldFrames(plant.world_frame(), plant.GetFrameByName(arm.base_link))


def parse_arm(parser: Parser, arm: ArmSpec) -> list:
    """The arm's URDF into `parser`'s plant (package:// URLs resolved); its model instances."""
    parser.package_map().AddMap(package_map())
    path = arm.path
    folder = resolve_path(path).parent
    if folder != models_dir():  # a user's arm: the packages beside its URDF
        parser.package_map().PopulateFromFolder(str(folder))
    try:
        return parser.AddModels(path)
    except RuntimeError as err:
        raise ScenarioError(f"arm.urdf = {arm.urdf!r}: Drake cannot load it "
                            f"({_first_line(err)})") from None


def _first_line(err) -> str:
    return str(err).strip().splitlines()[0] if str(err).strip() else type(err).__name__


def _body_names(plant) -> list[str]:
    return [plant.get_body(BodyIndex(k)).name() for k in range(1, plant.num_bodies())]


def add_payload(plant: MultibodyPlant, arm: ArmSpec, mass: float) -> None:
    """A payload (a 1 cm solid sphere of `mass` kg) welded at the arm's tip; call before
    Finalize. It is added to the simulated plant only, so no controller's model knows it."""
    if mass <= 0:
        return
    tip = tip_body(plant, arm)
    payload = plant.AddRigidBody("payload", tip.model_instance(),
                                 SpatialInertia.SolidSphereWithMass(mass, 0.01))
    plant.WeldFrames(tip.body_frame(), payload.body_frame(),
                     RigidTransform(np.asarray(arm.tip_offset, dtype=float)))


def tip_body(plant, arm: ArmSpec, model_instance=None):
    """The body the arm's tip point (`arm.tip_offset`) is fixed in: `arm.tip_link`, or the
    child of the last moving joint. `model_instance` picks one copy of the arm when the
    plant holds several."""
    where = () if model_instance is None else (model_instance,)
    if arm.tip_link:
        if not plant.HasBodyNamed(arm.tip_link, *where):
            raise ScenarioError(f"arm.tip_link = {arm.tip_link!r}: the URDF has no such link "
                                f"(links: {', '.join(_body_names(plant))})")
        return plant.GetBodyByName(arm.tip_link, *where)
    joints = [plant.get_joint(i) for i in plant.GetJointIndices(*where)]
    return [j for j in joints if j.num_velocities()][-1].child_body()


def make_plant(arm: ArmSpec = ArmSpec(), time_step: float = 0.0) -> MultibodyPlant:
    """A finalized stand-alone plant of the arm (gravity on, as by default)."""
    plant = MultibodyPlant(time_step)
    add_arm(plant, arm)
    plant.Finalize()
    check_fully_actuated(plant, arm)
    return plant


def check_fully_actuated(plant: MultibodyPlant, arm: ArmSpec) -> None:
    """The controllers need one actuator per degree of freedom, in joint order."""
    n = plant.num_positions()
    if plant.num_velocities() != n or plant.num_actuators() != n:
        raise ScenarioError(
            f"arm.urdf = {arm.urdf!r}: the controllers need a fully actuated arm of revolute "
            f"joints; it has {n} positions, {plant.num_velocities()} velocities and "
            f"{plant.num_actuators()} actuators")
    if arm.joints:
        names = [plant.get_joint_actuator(JointActuatorIndex(i)).joint().name() for i in range(n)]
        if list(arm.joints) != names:
            raise ScenarioError(f"arm.joints = {list(arm.joints)}: the URDF's actuated joints, "
                             f"in order, are {names}")


def effort_limits(plant: MultibodyPlant) -> np.ndarray:
    """Per-actuator effort limits (N m) that Drake enforces on the actuation input."""
    return np.array([plant.get_joint_actuator(JointActuatorIndex(i)).effort_limit()
                     for i in range(plant.num_actuators())])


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
