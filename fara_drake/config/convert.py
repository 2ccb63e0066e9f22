"""Plain data (a TOML or YAML table, an override's value) as the typed fields of the
scenario's schema: each value converted to its field's type, or a ScenarioError that names
the field, the value and the rule."""

from __future__ import annotations

import copy
import dataclasses
import math
import types
import typing
from collections.abc import Mapping

from pydrake.systems.analysis import SimulatorConfig

from ..errors import ScenarioError
from .schema import MAX_WHOLE, default_simulator_config, typed_params


def build(cls, data, path: str):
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
    values = {k: convert(v, hints[k], f"{path}{k}") for k, v in data.items()}
    return cls(**values)  # its __post_init__ raises InputError for a bad value


def convert(value, hint, name: str):
    """`value` as type `hint`, or a ScenarioError naming the field."""
    if dataclasses.is_dataclass(hint):
        if isinstance(value, hint):
            return value
        return build(hint, value, f"{name}.")
    if hint is SimulatorConfig:
        return simulator_config(value, name)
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
        return tuple(convert(v, inner, f"{name}[{i}]") for i, v in enumerate(value))
    if origin in (Mapping, dict) or hint is dict:
        return typed_params(value, name)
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


def simulator_config(value, name: str) -> SimulatorConfig:
    if isinstance(value, SimulatorConfig):
        return copy.deepcopy(value)
    if not isinstance(value, Mapping):
        raise ScenarioError(f"{name} = {value!r}: expected a table")
    config = default_simulator_config()
    set_config_fields(config, dict(value), name)
    return config


def set_config_fields(config, values: dict, name: str) -> None:
    fields = {f.name: f.type for f in type(config).__fields__}
    for key, value in values.items():
        if key not in fields:
            raise ScenarioError(
                f"unknown field {name + '.' + key!r} (known: {', '.join(sorted(fields))})"
            )
        setattr(config, key, convert(value, fields[key], f"{name}.{key}"))
