"""Scenario data: what to simulate (reference, initial state, forces, model error, timing,
Drake's `SimulatorConfig`, controller parameters), with the paper's two cases predefined.

One typed schema, one way in, one way to change it:
- `load_scenario(name or path)`: a paper case, or a TOML (or YAML) file; every table and
  field is checked at load time, unknown ones are rejected with their names;
- `apply_overrides(scenario, {"path.to.field[i]": value})`: the one override function that
  the command line, sweep axes, tuning and calibration use;
- `to_toml(scenario)` writes a file that loads back to an equal scenario.

Scenario data in, Diagram out: `fara_drake.sim.diagram.build_diagram` composes it.
"""

from __future__ import annotations

import copy
import dataclasses
import math
import tomllib
import types
import typing
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path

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
from ..resources import scenarios_dir

__all__ = [
    "Scenario",
    "PerturbationSpec",
    "ScenarioError",
    "PAPER_CASES",
    "load_scenario",
    "from_dict",
    "to_dict",
    "to_toml",
    "apply_overrides",
    "parse_path",
    "default_simulator_config",
]

# Accuracy below this only makes error control take ever smaller steps (it would hang).
MIN_ACCURACY = 1e-12
# Drake's schemes without an error estimate: with them it ignores use_error_control.
FIXED_STEP_SCHEMES = ("explicit_euler", "runge_kutta2", "semi_explicit_euler")
# Whole numbers in a scenario stay below this (Drake's integers are at most 64 bits).
MAX_WHOLE = 2**63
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


def _require_positive(name: str, value) -> None:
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
    _require_positive("simulator.max_step_size", config.max_step_size)
    _require_positive("simulator.accuracy", config.accuracy)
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
    _require_positive("min_step_size", min_step_size)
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
      max(P, 2 j). (The disturbance scale and the model-error factor of A1-A4 are
      `disturbance.scale` and `model_uncertainty`.)"""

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
            _require_positive("perturbations.torque_limit", limit)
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
        _require_positive("duration", self.duration)
        _require_positive("control_period", self.control_period)
        _require_positive("model_uncertainty", self.model_uncertainty)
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
        object.__setattr__(self, "params", _typed_params(self.params, "params"))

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
        state["simulator"] = _config_fields(self.simulator)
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


def _config_fields(config) -> dict:
    return {f.name: getattr(config, f.name) for f in type(config).__fields__}


def _typed_params(value, where: str) -> dict:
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


PAPER_CASES = {
    "exponential": Scenario("exponential", EXPONENTIAL_CASE, q0=(-0.15, 0.0, 0.0)),
    "sinusoidal": Scenario("sinusoidal", SINUSOIDAL_CASE, q0=(-0.2, -0.15, -1.2)),
}


# ---------------------------------------------------------------------------- loading


def load_scenario(text_or_path: str | Path) -> Scenario:
    """A paper case by name ("exponential", "sinusoidal"), a scenario shipped in the
    package's scenarios/ by name (e.g. "fara_at2_6dof"), or a TOML or YAML file."""
    key = str(text_or_path)
    if key in PAPER_CASES:
        return PAPER_CASES[key]
    path = Path(key)
    shipped = scenarios_dir() / f"{key}.toml"
    if not path.is_file() and key.isidentifier() and shipped.is_file():
        path = shipped
    if not path.is_file():
        raise ScenarioError(
            f"case = {key!r}: not a paper case ({', '.join(PAPER_CASES)}), "
            f"not a shipped scenario ({', '.join(shipped_scenarios())}) "
            f"and no such file"
        )
    data = read_table_file(path, ScenarioError)
    arm = data.get("arm")
    if isinstance(arm, dict) and isinstance(arm.get("urdf"), str) and "://" not in arm["urdf"]:
        # A relative URDF path is relative to the scenario file, not to the working folder.
        data["arm"] = {**arm, "urdf": str((path.parent / arm["urdf"]).resolve())}
    if isinstance(arm, dict) and isinstance(arm.get("packages"), list):
        # So is a package folder: NAME=DIR or DIR.
        data["arm"] = {
            **data["arm"],
            "packages": [_relative_package(p, path.parent) for p in arm["packages"]],
        }
    return from_dict(data, source=str(path))


def _relative_package(entry, folder: Path):
    if not isinstance(entry, str):
        return entry
    name, sep, where = entry.rpartition("=")
    return f"{name}{sep}{(folder / where).resolve()}" if where else entry


def shipped_scenarios() -> list[str]:
    """The names of the scenario files in the package's scenarios/."""
    return sorted(p.stem for p in scenarios_dir().glob("*.toml"))


def read_table_file(path: Path, error=ScenarioError) -> dict:
    """A TOML file (or YAML, through Drake's own loader) as plain data; a file that cannot
    be read or parsed raises `error` naming it."""
    try:
        raw = path.read_bytes()
    except OSError as err:
        raise error(f"{path}: cannot be read ({err.strerror})") from None
    from .documents import check_size, check_yaml

    check_size(raw, path, error)
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError:
        raise error(f"{path}: not a text file (not UTF-8)") from None
    if path.suffix in (".yaml", ".yml"):
        from pydrake.common.yaml import yaml_load_data

        check_yaml(text, path, error)
        try:
            data = yaml_load_data(text)
        except Exception as err:  # Drake's YAML errors are RuntimeError or yaml's own
            raise error(f"{path}: not valid YAML ({str(err).splitlines()[0]})") from None
    else:
        try:
            data = tomllib.loads(text)
        except tomllib.TOMLDecodeError as err:
            raise error(f"{path}: not valid TOML ({err})") from None
        except RecursionError:  # arrays or tables nested thousands deep
            raise error(f"{path}: not valid TOML here (nested too deeply to read)") from None
        except ValueError as err:  # an integer past Python's digit limit, say
            raise error(f"{path}: not valid TOML here ({str(err).split(':')[0][:120]})") from None
    if not isinstance(data, dict):
        raise error(f"{path}: expected a table of fields at the top level")
    return data


def from_dict(data: Mapping, source: str = "scenario") -> Scenario:
    """A Scenario from plain data, naming the field of any error.

    With `base = "sinusoidal"` the data is a set of changes to that paper case, applied
    through `apply_overrides` (tables are merged field by field)."""
    data = dict(data)
    base = data.pop("base", None)
    try:
        if base is None:
            return _build(Scenario, data, "")
        if not isinstance(base, str) or base not in PAPER_CASES:
            raise ScenarioError(f"base = {base!r} must be one of {', '.join(PAPER_CASES)}")
        data.setdefault("v0", [])  # at rest, on the file's own joints
        return apply_overrides(PAPER_CASES[base], dict(_flatten(data, Scenario)))
    except InputError as err:  # a spec's own __post_init__ among them
        raise ScenarioError(f"{source}: {err}") from None


def _flatten(data: Mapping, cls, prefix: str = ""):
    """(path, value) pairs: a table of a spec field is entered, anything else is a value."""
    hints = typing.get_type_hints(cls)
    for key, value in data.items():
        path = f"{prefix}{_quote(key)}"
        hint = hints.get(key)
        if isinstance(value, Mapping) and hint is not None and dataclasses.is_dataclass(hint):
            yield from _flatten(value, hint, f"{path}.")
        elif isinstance(value, Mapping) and key == "params" and cls is Scenario:
            for method, table in value.items():
                if not isinstance(table, Mapping):
                    raise ScenarioError(f"params.{method} = {table!r}: expected a table")
                for name, x in table.items():
                    yield f"params.{_quote(method)}.{_quote(name)}", x
                if not table:
                    yield f"params.{_quote(method)}", {}
        elif isinstance(value, Mapping) and hint is SimulatorConfig:
            for name, x in value.items():
                yield f"{path}.{_quote(name)}", x
        else:
            yield path, value


def _quote(key: str) -> str:
    return key if key.isidentifier() else '"' + key + '"'


def _build(cls, data, path: str):
    if not isinstance(data, Mapping):
        raise ScenarioError(f"{path.rstrip('.') or 'scenario'} = {data!r}: expected a table")
    hints = typing.get_type_hints(cls)
    names = {f.name for f in dataclasses.fields(cls)}
    unknown = sorted(set(data) - names)
    if unknown:
        raise ScenarioError(
            f"unknown field {path + unknown[0]!r} (known: {', '.join(sorted(names))})"
        )
    missing = [
        f.name
        for f in dataclasses.fields(cls)
        if f.name not in data
        and f.default is dataclasses.MISSING
        and f.default_factory is dataclasses.MISSING
    ]
    if missing:
        raise ScenarioError(f"missing field {path}{missing[0]}")
    values = {k: _convert(v, hints[k], f"{path}{k}") for k, v in data.items()}
    return cls(**values)  # its __post_init__ raises InputError for a bad value


def _convert(value, hint, name: str):
    """`value` as type `hint`, or a ScenarioError naming the field."""
    if dataclasses.is_dataclass(hint):
        if isinstance(value, hint):
            return value
        return _build(hint, value, f"{name}.")
    if hint is SimulatorConfig:
        return _simulator_config(value, name)
    origin = typing.get_origin(hint)
    if hint is bool:
        if not isinstance(value, bool):
            raise ScenarioError(f"{name} = {value!r}: expected true or false")
        return value
    if hint is float or hint is int:
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise ScenarioError(f"{name} = {value!r}: expected a number")
        check_magnitude(value, hint, name)
        if not math.isfinite(value):
            raise ScenarioError(f"{name} = {value!r}: must be finite")
        if hint is int and value != int(value):
            raise ScenarioError(f"{name} = {value!r}: expected a whole number")
        check_magnitude(hint(value), hint, name)  # 1e300 in a whole-number field
        return hint(value)
    if hint is str:
        if not isinstance(value, str):
            raise ScenarioError(f"{name} = {value!r}: expected a string")
        return value
    if origin is tuple:
        if not isinstance(value, (list, tuple)):
            raise ScenarioError(f"{name} = {value!r}: expected a list")
        inner = typing.get_args(hint)[0]
        return tuple(_convert(v, inner, f"{name}[{i}]") for i, v in enumerate(value))
    if origin in (Mapping, dict) or hint is dict:
        return _typed_params(value, name)
    if origin in (typing.Union, types.UnionType):
        return value
    raise ScenarioError(f"{name}: unsupported field type {hint}")


def check_magnitude(value, hint, name: str) -> None:
    """A whole number beyond what its field holds (a float field: about 1.8e308; a whole
    number field: a C++ integer, below 2^63) is refused by name, before any conversion
    overflows."""
    if isinstance(value, bool) or not isinstance(value, int) or abs(value) < MAX_WHOLE:
        return
    digits = len(str(abs(value)))
    if hint is int:
        raise ScenarioError(
            f"{name} = a {digits}-digit number: too large for a whole number "
            f"field (at most {MAX_WHOLE - 1})"
        )
    try:
        float(value)
    except OverflowError:
        raise ScenarioError(
            f"{name} = a {digits}-digit number: too large for a float (at most about 1.8e308)"
        ) from None


def _simulator_config(value, name: str) -> SimulatorConfig:
    if isinstance(value, SimulatorConfig):
        return copy.deepcopy(value)
    if not isinstance(value, Mapping):
        raise ScenarioError(f"{name} = {value!r}: expected a table")
    config = default_simulator_config()
    _set_config_fields(config, dict(value), name)
    return config


def _set_config_fields(config, values: dict, name: str) -> None:
    fields = {f.name: f.type for f in type(config).__fields__}
    for key, value in values.items():
        if key not in fields:
            raise ScenarioError(
                f"unknown field {name + '.' + key!r} (known: {', '.join(sorted(fields))})"
            )
        setattr(config, key, _convert(value, fields[key], f"{name}.{key}"))


# -------------------------------------------------------------------------- overrides


def parse_path(text: str) -> list[str | int]:
    """`a.b[1]."c.d"` -> ["a", "b", 1, "c.d"] (quotes keep a key with dots whole)."""
    keys, i = [], 0
    if not isinstance(text, str) or not text:
        raise ScenarioError(
            f"override path {text!r}: expected a field path such as perturbations.noise_q or q0[1]"
        )
    while i < len(text):
        if text[i] == '"':
            end = text.find('"', i + 1)
            if end < 0:
                raise ScenarioError(f"override path {text!r}: unclosed quote")
            keys.append(text[i + 1 : end])
            i = end + 1
        elif text[i] == "[":
            end = text.find("]", i)
            if end < 0 or not text[i + 1 : end].isdigit():
                raise ScenarioError(
                    f"override path {text!r}: expected [index] with a whole number"
                )
            keys.append(int(text[i + 1 : end]))
            i = end + 1
        elif text[i] == ".":
            i += 1
        else:
            j = i
            while j < len(text) and text[j] not in '.["':
                j += 1
            keys.append(text[i:j])
            i = j
    if not keys or not isinstance(keys[0], str):
        raise ScenarioError(f"override path {text!r}: must start with a field name")
    return keys


def apply_overrides(scenario: Scenario, overrides: Mapping[str, object]) -> Scenario:
    """A copy of `scenario` with each `path: value` applied, checked like a loaded file.

    Paths: a field (`duration`), a nested field (`perturbations.noise_q`,
    `simulator.max_step_size`), an element (`q0[1]`, `reference.offset[2]`), a controller
    parameter (`params.A5.a`, `params.A5.Hbar[0]`; a scalar is spread over the joints
    first), and `initial_error[i]`, which sets q0[i] = q_d(0)[i] - value (applied last, on
    the reference after the other overrides). Raises ScenarioError or ParameterError
    naming the path."""
    items, errors = [], {}
    for path, value in overrides.items():
        keys = parse_path(path)
        if keys[0] == "initial_error":
            if len(keys) != 2 or not isinstance(keys[1], int):
                raise ScenarioError(f"override path {path!r}: expected initial_error[i]")
            errors[keys[1]] = value
        else:
            items.append((keys, value, path))
    if items:
        scenario = _update(scenario, Scenario, items, "", scenario.num_joints)
    if errors:
        scenario = _with_initial_errors(scenario, errors)
    return scenario


def _with_initial_errors(scenario: Scenario, errors: dict) -> Scenario:
    q_d0 = scenario.reference.evaluate(0.0)[0]
    q0 = list(scenario.q0)
    for i, e in errors.items():
        if i >= len(q0):
            raise ScenarioError(f"initial_error[{i}]: the scenario has {len(q0)} joints")
        q0[i] = float(q_d0[i] - _convert(e, float, f"initial_error[{i}]"))
    return scenario.replace(q0=tuple(q0))


def _groups(items):
    groups: dict = {}
    for keys, value, path in items:
        groups.setdefault(keys[0], []).append((keys[1:], value, path))
    return groups


def _update(current, hint, items, where: str, n: int):
    """`current` (of type `hint`) with the (keys, value, path) items applied."""
    whole = [(v, p) for keys, v, p in items if not keys]
    if whole:  # the field itself is replaced; deeper changes to it make no sense together
        value, path = whole[-1]
        if len(items) > 1:
            raise ScenarioError(
                f"override {path!r} replaces {where or 'the scenario'} that other overrides change"
            )
        return _convert(value, hint, where)
    if isinstance(current, ControllerParams):
        return _update_params(current, items, where, n)
    if dataclasses.is_dataclass(current):
        return _update_dataclass(current, items, where, n)
    if isinstance(current, SimulatorConfig):
        config = copy.deepcopy(current)
        for key, rest in _groups(items).items():
            if rest[0][0]:
                raise ScenarioError(f"override {rest[0][2]!r}: {where}.{key} has no fields")
            _set_config_fields(config, {key: rest[-1][1]}, where)
        return config
    if isinstance(current, tuple):
        return _update_tuple(current, hint, items, where, n)
    if isinstance(current, Mapping):  # params: one entry per method
        out = dict(current)
        for method, rest in _groups(items).items():
            tables = [v for keys, v, _ in rest if not keys]
            start = _typed_params({method: tables[-1] if tables else {}}, where)[method]
            deeper = [item for item in rest if item[0]]
            base = start if tables else current.get(method, start)
            runs = _inherited(current, method, base)  # an element starts from what it runs with
            out[method] = (
                _update_params(base, deeper, f"{where}.{method}", n, runs) if deeper else base
            )
        return out
    raise ScenarioError(f"override {items[0][2]!r}: {where} has no fields or elements")


def _update_dataclass(current, items, where: str, n: int):
    hints = typing.get_type_hints(type(current))
    names = [f.name for f in dataclasses.fields(current)]
    changes = {}
    for key, rest in _groups(items).items():
        if key not in names:
            raise ScenarioError(
                f"override {rest[0][2]!r}: unknown field "
                f"{_join(where, key)!r} (known: {', '.join(sorted(names))})"
            )
        value = getattr(current, key)
        if hasattr(current, "per_joint") and any(
            keys and isinstance(keys[0], int) for keys, _, _ in rest
        ):
            value = current.per_joint(key)  # an element of a field that may be empty or one value
        changes[key] = _update(value, hints[key], rest, _join(where, key), n)
    return dataclasses.replace(current, **changes)  # __post_init__: InputError


def _update_tuple(current, hint, items, where: str, n: int):
    inner = typing.get_args(hint)[0] if hint is not None and typing.get_args(hint) else float
    out = list(current)
    for index, rest in _groups(items).items():
        if not isinstance(index, int):
            raise ScenarioError(f"override {rest[0][2]!r}: {where} is a list; use {where}[i]")
        if index >= len(out):
            raise ScenarioError(f"override {rest[0][2]!r}: {where} has {len(out)} elements")
        out[index] = _update(out[index], inner, rest, f"{where}[{index}]", n)
    return tuple(out)


def _inherited(current: Mapping, method: str, base: ControllerParams) -> ControllerParams:
    """`base` (the method's table) as the method runs it: with what it inherits."""
    parent = type(base).inherits
    return type(base).inheriting(current.get(parent), base) if parent else base


def _update_params(
    params: ControllerParams, items, where: str, n: int, runs: ControllerParams | None = None
):
    """`params` with the items applied; an element `NAME[i]` changes one value of what
    the method runs with (`runs`, default `params`)."""
    changes = {}
    for key, rest in _groups(items).items():
        if not isinstance(key, str):
            raise ScenarioError(
                f"override {rest[0][2]!r}: expected a parameter name after {where}"
            )
        name = params.aliases.get(key, key)
        if name not in {f.name for f in dataclasses.fields(params)}:
            params.with_overrides({key: None})  # raises the unknown-parameter error
        value = changes.get(key, getattr(runs if runs is not None else params, name))
        for keys, new, path in rest:
            if not keys:
                value = _plain_value(new)
            elif len(keys) == 1 and isinstance(keys[0], int):
                vector = (
                    list(params.per_joint(name, n))
                    if not isinstance(value, tuple)
                    else list(value)
                )
                if keys[0] >= len(vector):
                    raise ScenarioError(
                        f"override {path!r}: {where}.{key} has {len(vector)} values"
                    )
                vector[keys[0]] = new
                value = tuple(vector)
            else:
                raise ScenarioError(
                    f"override {path!r}: expected {where}.{key} or {where}.{key}[i]"
                )
        changes[key] = value
    return params.with_overrides(changes)


def _plain_value(value):
    return tuple(value) if isinstance(value, list) else value


def _join(where: str, key) -> str:
    return f"{where}.{key}" if where else str(key)


# ---------------------------------------------------------------------------- writing


def to_dict(scenario: Scenario) -> dict:
    """Plain data that `from_dict` turns back into an equal scenario (a method's
    parameters: only those that differ from its defaults)."""
    out = {}
    for f in dataclasses.fields(scenario):
        value = getattr(scenario, f.name)
        if f.name == "params":
            out["params"] = {
                m: {k: _plain(v) for k, v in p.set_values().items()} for m, p in value.items()
            }
        elif isinstance(value, SimulatorConfig):
            out[f.name] = _config_fields(value)
        else:
            out[f.name] = _plain(value)
    return out


def _plain(value):
    if dataclasses.is_dataclass(value):
        return {f.name: _plain(getattr(value, f.name)) for f in dataclasses.fields(value)}
    if isinstance(value, tuple):
        return [_plain(v) for v in value]
    if isinstance(value, Mapping):
        return {k: _plain(v) for k, v in value.items()}
    return value


def to_toml(scenario: Scenario) -> str:
    """The scenario as a TOML document (flat keys first, then one table per spec)."""
    data = to_dict(scenario)
    lines, tables = [], []
    for key, value in data.items():
        (tables if isinstance(value, dict) else lines).append((key, value))
    out = [f"{k} = {toml_value(v)}" for k, v in lines]
    for key, table in tables:
        out.extend(_toml_table(key, table))
    return "\n".join(out) + "\n"


def _toml_table(name: str, table: dict) -> list[str]:
    out = ["", f"[{name}]"]
    nested = []
    for k, v in table.items():
        if isinstance(v, dict):
            nested.append((k, v))
        else:
            out.append(f"{_quote(k)} = {toml_value(v)}")
    for k, v in nested:
        out.extend(_toml_table(f"{name}.{_quote(k)}", v))
    return out


def toml_value(value) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, (int, float)):
        return repr(float(value)) if isinstance(value, float) else str(value)
    if isinstance(value, str):
        return '"' + value.replace("\\", "\\\\").replace('"', '\\"') + '"'
    if isinstance(value, list):
        return "[" + ", ".join(toml_value(v) for v in value) + "]"
    raise ScenarioError(f"cannot write {value!r} to TOML")
