"""A scenario as plain data (`to_dict`, which `from_dict` turns back into an equal scenario)
and as a TOML document (`to_toml`)."""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping

from pydrake.systems.analysis import SimulatorConfig

from ..errors import ScenarioError


def config_fields(config) -> dict:
    """The fields of Drake's SimulatorConfig (or any of its configs) as a dict."""
    return {f.name: getattr(config, f.name) for f in type(config).__fields__}


def quote_key(key: str) -> str:
    """A TOML key or an override path's key: quoted unless it is an identifier."""
    return key if key.isidentifier() else '"' + key + '"'


def to_dict(scenario) -> dict:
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
            out[f.name] = config_fields(value)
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


def to_toml(scenario) -> str:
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
            out.append(f"{quote_key(k)} = {toml_value(v)}")
    for k, v in nested:
        out.extend(_toml_table(f"{name}.{quote_key(k)}", v))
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
