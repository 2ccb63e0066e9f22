"""Changing a scenario by field path: `apply_overrides(scenario, {"path.to.field[i]":
value})`, the one override function that the command line, presets, sweep axes, tuning and
calibration use; each change is checked like a loaded file."""

from __future__ import annotations

import dataclasses
import typing
from collections.abc import Mapping

from pydrake.systems.analysis import SimulatorConfig

from ..controllers.params import ControllerParams
from ..errors import ScenarioError
from ..plant.forces import FrictionSpec
from ..plant.model import ArmSpec
from .schema import SCENARIO, Scenario, typed_params
from .spec import convert
from .writing import config_fields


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
        q0[i] = float(q_d0[i] - _read(e, float, f"initial_error[{i}]"))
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
        return _read(value, hint, where)
    if isinstance(current, ControllerParams):
        return _update_params(current, items, where, n)
    if dataclasses.is_dataclass(current):
        return _update_dataclass(current, items, where, n)
    if isinstance(current, SimulatorConfig):
        config = current
        for key, rest in _groups(items).items():
            if rest[0][0]:
                raise ScenarioError(f"override {rest[0][2]!r}: {where}.{key} has no fields")
            # Read as a file's [simulator] table, the changed field after the others.
            kept = {k: v for k, v in config_fields(config).items() if k != key}
            config = _read({**kept, key: rest[-1][1]}, SimulatorConfig, where)
        return config
    if isinstance(current, tuple):
        return _update_tuple(current, hint, items, where, n)
    if isinstance(current, Mapping):  # params: one entry per method
        out = dict(current)
        for method, rest in _groups(items).items():
            tables = [v for keys, v, _ in rest if not keys]
            start = typed_params({method: tables[-1] if tables else {}}, where)[method]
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
        if any(keys and isinstance(keys[0], int) for keys, _, _ in rest):
            value = _per_joint(current, key, value, n)
        changes[key] = _update(value, hints[key], rest, _join(where, key), n)
    return dataclasses.replace(current, **changes)  # __post_init__: InputError


def _per_joint(spec, key: str, value, n: int):
    """A field that may be left empty or be one value for every joint, as one value per
    joint, so that one element can be overridden: ArmSpec's inertial fields (the URDF's
    values where empty) and friction's viscous and coulomb terms; any other as it is."""
    if isinstance(spec, ArmSpec):
        return spec.per_joint(key)
    if isinstance(spec, FrictionSpec) and key in ("viscous", "coulomb"):
        return tuple(spec.per_joint(key, n).tolist())
    return value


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


def _read(value, hint, where: str):
    """`value` as the scenario's field type `hint`, read like a file's (config.spec, in the
    scenario's style), or a ScenarioError naming `where`."""
    return convert(value, hint, where, ScenarioError, SCENARIO)


def _plain_value(value):
    return tuple(value) if isinstance(value, list) else value


def _join(where: str, key) -> str:
    return f"{where}.{key}" if where else str(key)
