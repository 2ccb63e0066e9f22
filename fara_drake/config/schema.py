"""The scenario's schema: what one closed-loop experiment is (reference, initial state,
forces, model error, timing, Drake's `SimulatorConfig`, controller parameters), each field
checked in `__post_init__`, and the paper's two cases; SCENARIO, the style in which
`config.spec` reads it. Loaded by `config.scenario`, changed by `config.overrides`, written by
`config.writing`."""

from __future__ import annotations

import copy
import dataclasses
import math
from collections.abc import Mapping
from dataclasses import dataclass, field

from pydrake.systems.analysis import GetIntegrationSchemes, SimulatorConfig

from ..controllers import get_method
from ..controllers.params import ControllerParams
from ..errors import InputError, ScenarioError
from ..plant.actuators import ActuatorSpec
from ..plant.forces import DisturbanceSpec, FrictionSpec
from ..plant.limits import LimitSpec
from ..plant.model import ArmSpec
from ..plant.references import EXPONENTIAL_CASE, SINUSOIDAL_CASE, ReferenceSpec
from ..plant.sensors import SensorSpec
from .spec import Place, Refused, Style
from .writing import config_fields, to_dict

# Accuracy below this only makes error control take ever smaller steps (it would hang).
MIN_ACCURACY = 1e-12
# Drake's schemes without an error estimate: with them it ignores use_error_control.
FIXED_STEP_SCHEMES = ("explicit_euler", "runge_kutta2", "semi_explicit_euler")
# The noise generator (Drake's RandomGenerator, an mt19937) keeps 32 bits of a seed: 0 and
# 2^32 give the same noise, so a seed must be below this.
SEED_LIMIT = 2**32
# A run records one row per control sample; more than this (1e9 rows, 24 GB of state
# alone) is no run a machine finishes, and duration / control_period would overflow first.
MAX_SAMPLES = 10**9


def default_simulator_config() -> SimulatorConfig:
    """RK3 at a fixed 0.25 ms step, four steps per control period (docs/integration.md)."""
    return SimulatorConfig(
        integration_scheme="runge_kutta3",
        max_step_size=2.5e-4,
        accuracy=1e-8,
        use_error_control=False,
    )


def require_positive(name: str, value) -> None:
    if (
        isinstance(value, bool)
        or not isinstance(value, (int, float))
        or not (math.isfinite(value) and value > 0)
    ):
        raise ScenarioError(f"{name} = {value!r}: must be a positive number")


def check_simulator_config(config: SimulatorConfig, min_step_size: float) -> None:
    """The settings of Drake's SimulatorConfig that this project's runs support."""
    if config.integration_scheme not in GetIntegrationSchemes():
        raise ScenarioError(
            f"simulator.integration_scheme = {config.integration_scheme!r}: must "
            f"be one of {', '.join(GetIntegrationSchemes())}"
        )
    require_positive("simulator.max_step_size", config.max_step_size)
    require_positive("simulator.accuracy", config.accuracy)
    if config.use_error_control and config.accuracy < MIN_ACCURACY:
        raise ScenarioError(
            f"simulator.accuracy = {config.accuracy!r}: must be >= "
            f"{MIN_ACCURACY:g} with error control (tighter never finishes)"
        )
    if config.use_error_control and config.integration_scheme in FIXED_STEP_SCHEMES:
        raise ScenarioError(
            f"simulator.use_error_control = true: integration_scheme = "
            f"{config.integration_scheme!r} has no error estimate (Drake would "
            f"run it at a fixed step); use runge_kutta3 or another scheme"
        )
    if config.publish_every_time_step:
        raise ScenarioError(
            "simulator.publish_every_time_step = true: the logs sample every "
            "control period, so it must be false"
        )
    if config.start_time != 0.0:
        raise ScenarioError(f"simulator.start_time = {config.start_time!r}: runs start at t = 0")
    if not (math.isfinite(config.target_realtime_rate) and config.target_realtime_rate >= 0):
        raise ScenarioError(
            f"simulator.target_realtime_rate = {config.target_realtime_rate!r}: "
            f"must be a number >= 0"
        )
    require_positive("min_step_size", min_step_size)
    if min_step_size > config.max_step_size:
        raise ScenarioError(
            f"min_step_size = {min_step_size!r}: must not exceed "
            f"simulator.max_step_size = {config.max_step_size!r}"
        )


@dataclass(frozen=True)
class PerturbationSpec:
    """What the paper did not test; every entry is off by default, so the paper's cases
    stay as they are. Unknown to every controller's model.

    - noise_q, noise_v: standard deviations (rad, rad/s) of Gaussian noise on the measured
      q and qdot the controller samples, new at every sample, seeded by `seed`;
    - torque_limit: per-joint actuator limits (N m), one value for all joints or one each;
      the actuator clamps the command;
    - payload: a point mass (kg) at the arm's tip (ArmSpec.tip_link/tip_offset);
    - tde_delay: A5's TDE delay j (s), a whole number of control periods; P follows as
      max(P, 2 j); 0, the default, leaves the method's own j. (The disturbance scale and
      the model-error factor of A1-A4 are `disturbance.scale` and `model_uncertainty`.)"""

    noise_q: float = 0.0
    noise_v: float = 0.0
    seed: int = 0
    torque_limit: tuple[float, ...] = ()
    payload: float = 0.0
    tde_delay: float = 0.0

    def __post_init__(self):
        for name in ("noise_q", "noise_v", "payload", "tde_delay"):
            value = getattr(self, name)
            if (
                isinstance(value, bool)
                or not isinstance(value, (int, float))
                or not (math.isfinite(value) and value >= 0)
            ):
                raise ScenarioError(f"perturbations.{name} = {value!r}: must be a number >= 0")
        for limit in self.torque_limit:
            require_positive("perturbations.torque_limit", limit)
        if (
            isinstance(self.seed, bool)
            or not isinstance(self.seed, int)
            or not (0 <= self.seed < SEED_LIMIT)
        ):
            shown = self.seed if len(str(self.seed)) <= 30 else f"{str(self.seed)[:12]}..."
            raise ScenarioError(
                f"perturbations.seed = {shown}: must be a whole number from 0 "
                f"to {SEED_LIMIT - 1} (the noise generator keeps 32 bits)"
            )

    @property
    def noisy(self) -> bool:
        return self.noise_q > 0 or self.noise_v > 0


TDE_CHECKS = ("refuse", "warn")


@dataclass(frozen=True, eq=False)
class Scenario:
    """One closed-loop experiment. Angles in rad, times in s.

    `simulator` is Drake's own SimulatorConfig (integration_scheme, max_step_size, accuracy,
    use_error_control, ...); `min_step_size` bounds an error-controlled step from below
    (Drake's config has no such field; it keeps the Coulomb sign from stalling the step).
    `params` maps a method name to its full parameter set; a method not named runs on its
    defaults (Table 1). `tde_check` is what `fara-drake run` does when A5's or A5R's Hbar
    misses the margin of Remark 5's condition (fara_drake/plant/tde_design.py): "refuse" (exit 2)
    or "warn" (a warning line, then the run). Treat a Scenario as immutable: change it
    with `apply_overrides`."""

    name: str
    reference: ReferenceSpec
    q0: tuple[float, ...]
    v0: tuple[float, ...] = ()
    duration: float = 15.0
    control_period: float = 0.001
    disturbance: DisturbanceSpec = DisturbanceSpec()
    friction: FrictionSpec = FrictionSpec()
    model_uncertainty: float = 0.9
    arm: ArmSpec = ArmSpec()
    simulator: SimulatorConfig = field(default_factory=default_simulator_config)
    min_step_size: float = 1e-7
    perturbations: PerturbationSpec = PerturbationSpec()
    actuators: ActuatorSpec = ActuatorSpec()
    sensors: SensorSpec = SensorSpec()
    limits: LimitSpec = LimitSpec()  # when a joint beyond its limits stops a run
    params: Mapping[str, ControllerParams] = field(default_factory=dict)
    tde_check: str = "refuse"

    def __post_init__(self):
        n = self.reference.num_joints
        if self.tde_check not in TDE_CHECKS:
            raise ScenarioError(
                f"tde_check = {self.tde_check!r}: must be one of "
                f"{', '.join(repr(x) for x in TDE_CHECKS)}"
            )
        if not isinstance(self.name, str) or not self.name:
            raise ScenarioError(f"name = {self.name!r}: expected a non-empty string")
        if len(self.q0) != n:
            raise ScenarioError(f"q0 has {len(self.q0)} values; the reference has {n} joints")
        if not self.v0:
            object.__setattr__(self, "v0", (0.0,) * n)
        if len(self.v0) != n:
            raise ScenarioError(f"v0 has {len(self.v0)} values; the reference has {n} joints")
        for key in ("q0", "v0"):
            for i, x in enumerate(getattr(self, key)):
                if not math.isfinite(x):
                    raise ScenarioError(f"{key}[{i}] = {x!r}: must be finite")
        require_positive("duration", self.duration)
        require_positive("control_period", self.control_period)
        require_positive("model_uncertainty", self.model_uncertainty)
        if self.control_period > self.duration:
            raise ScenarioError(
                f"control_period = {self.control_period} exceeds duration = {self.duration}"
            )
        _check_samples(self)
        if len(self.perturbations.torque_limit) not in (0, 1, n):
            raise ScenarioError(
                f"perturbations.torque_limit has "
                f"{len(self.perturbations.torque_limit)} values; give 1 or {n}"
            )
        if not isinstance(self.simulator, SimulatorConfig):
            raise ScenarioError(f"simulator = {self.simulator!r}: expected a SimulatorConfig")
        check_simulator_config(self.simulator, self.min_step_size)
        object.__setattr__(self, "params", typed_params(self.params, "params"))

    @property
    def num_joints(self) -> int:
        return self.reference.num_joints

    def replace(self, **changes) -> Scenario:
        return dataclasses.replace(self, **changes)

    def params_for(self, method: str) -> ControllerParams | None:
        """The parameters `method` runs with here: this scenario's, or its defaults. A
        method built on another (A5R: `inherits = "A5"`) takes that method's table where
        its own does not set a parameter (ControllerParams.inheriting)."""
        cls = get_method(method).params
        if cls is not None and cls.inherits:
            return cls.inheriting(self.params.get(cls.inherits), self.params.get(method))
        if method in self.params:
            return self.params[method]
        cls = get_method(method).params
        return cls() if cls is not None else None

    def __eq__(self, other):
        return isinstance(other, Scenario) and to_dict(self) == to_dict(other)

    __hash__ = None

    def __getstate__(self):  # Drake's SimulatorConfig does not pickle: send its fields
        state = dict(self.__dict__)
        state["simulator"] = config_fields(self.simulator)
        return state

    def __setstate__(self, state):
        state = dict(state)
        state["simulator"] = SimulatorConfig(**state["simulator"])
        for key, value in state.items():
            object.__setattr__(self, key, value)


def _check_samples(scenario: Scenario) -> None:
    """The run's samples fit in memory (MAX_SAMPLES), and the sensor delay is shorter
    than the run: a delay of d periods keeps 2 n d values in the diagram's state, copied at
    every sample, and one as long as the run delivers no measurement (d = 1e6: hours)."""
    samples = scenario.duration / scenario.control_period
    if not samples <= MAX_SAMPLES:
        raise ScenarioError(
            f"control_period = {scenario.control_period!r}: gives "
            f"{samples:.3g} samples over duration = {scenario.duration:g} s; "
            f"a run holds at most {MAX_SAMPLES:.0e}"
        )
    delay = scenario.sensors.delay
    if delay and delay >= samples:  # an int against a float: exact, never an overflow
        digits = str(delay)
        shown = digits if len(digits) <= 20 else f"{digits[:4]}...e{len(digits) - 1}"
        raise ScenarioError(
            f"sensors.delay = {shown} control periods: must be fewer than "
            f"duration / control_period = {samples:g} (a delay as long as the "
            f"run gives the controller no measurement of it)"
        )


def typed_params(value, where: str) -> dict:
    """{method: ControllerParams}, from parameter objects or tables of overrides."""
    if not isinstance(value, Mapping):
        raise ScenarioError(f"{where}: expected one table per method, e.g. [params.A5]")
    out = {}
    for name, table in value.items():
        try:
            cls = get_method(name).params
        except InputError as err:
            raise ScenarioError(f"{where}.{name}: unknown method ({err})") from None
        if cls is None:
            raise ScenarioError(f"{where}.{name}: controller {name!r} takes no parameters")
        if isinstance(table, cls):
            out[name] = table
        elif isinstance(table, Mapping):
            out[name] = cls().with_overrides(dict(table))
        else:
            raise ScenarioError(f"{where}.{name} = {table!r}: expected a table of parameters")
    return out


def _read_simulator(raw, place: Place) -> SimulatorConfig:
    """Drake's SimulatorConfig from a table: its fields (`SimulatorConfig.__fields__`, each
    read as its type, in the table's order) over this project's defaults; a config is
    copied."""
    if isinstance(raw, SimulatorConfig):
        return copy.deepcopy(raw)
    if not isinstance(raw, Mapping):
        raise Refused("expected a table")
    known = {f.name: f.type for f in SimulatorConfig.__fields__}
    config = default_simulator_config()
    for key, value in raw.items():
        if key not in known:
            raise place.unknown(key, known)
        setattr(config, key, place.child(key).convert(value, known[key]))
    return config


# How config.spec reads a scenario (its module docstring): the messages name the dotted path
# (config.scenario adds the file), whole number fields take 2.0, missing fields are named
# before any value is read, and Drake's SimulatorConfig and the table of ControllerParams
# per method are read here.
SCENARIO = Style(
    unknown="unknown field {full!r} (known: {known})",
    missing="missing field {where}",
    checked=None,
    a_list="expected a list",
    root="scenario",
    limit=None,
    whole_floats=True,
    data_order=True,
    readers=(
        (SimulatorConfig, _read_simulator),
        (Mapping[str, ControllerParams], lambda raw, place: typed_params(raw, place.path)),
    ),
)


PAPER_CASES = {
    "exponential": Scenario("exponential", EXPONENTIAL_CASE, q0=(-0.15, 0.0, 0.0)),
    "sinusoidal": Scenario("sinusoidal", SINUSOIDAL_CASE, q0=(-0.2, -0.15, -1.2)),
}
