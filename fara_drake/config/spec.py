"""Typed spec files: one loader for every table-shaped document besides the scenario (sweep,
tune and calibrate specs, presets, calibrated models).

A spec's schema is a frozen dataclass whose fields are made with `entry`: each carries its
default, its documentation (`doc`) and, where the type says too little, its rule (`rule`,
the text shown when a value breaks it, and `test`, the check) or a conversion of its own
(`parse`, for a field that takes several shapes). `load(cls, data, source, error)` builds
the dataclass from plain data (a TOML or YAML table, `config.documents`), by its type hints:

- `bool`, `int`, `float`, `str`: the value must be exactly that (a whole number field
  refuses 2.0 and true; a number field refuses true, NaN and inf);
- `tuple[X, ...]`: a list of X; `X | None`: X, or absent or null (None is the default);
- a dataclass: a table, loaded the same way; `tuple[D, ...]` of a dataclass D: an array of
  tables (`[[axis]]`), or one table where the field says `single=True` (`[fit]` or
  `[[fit]]`);
- `dict[str, X]`: a table of names to X (`dict` alone: to anything).

Every refusal is one line naming the field's path from `source` (`spec.toml: fit[1].cases`),
the value and the rule: an unknown key (with the keys the table knows), a missing required
field, a value of the wrong type or outside its rule. Relations between fields are checked
in the dataclass's `__post_init__` (raising InputError), and reported at the table's path.
`markdown(cls)` writes a schema's documentation from the same fields (docs/specs.md).

The scenario keeps its own converter (config.convert), built on the same idea: its fields
include Drake's SimulatorConfig and one ControllerParams table per method, its whole
number fields take 2.0, and its messages name the full dotted path ("unknown field
'arm.foo'"), as tests/config/test_scenario.py and the bad-input table assert.
"""

from __future__ import annotations

import dataclasses
import inspect
import math
import types
import typing
from collections.abc import Callable, Mapping
from pathlib import Path

from ..errors import InputError

__all__ = [
    "entry",
    "load",
    "Refused",
    "names",
    "is_number",
    "whole_at_least",
    "positive",
    "one_of",
    "markdown",
    "resolved",
    "shown",
]

MISSING = dataclasses.MISSING
# What a value of each plain type must be, said when it is not.
TYPE_RULES = {
    bool: "expected true or false",
    int: "expected a whole number",
    float: "expected a number",
    str: "expected a string",
}


class Refused(InputError):
    """Raised by a field's `parse` with the rule the value breaks (the loader adds the
    field's path and the value)."""


def entry(
    default=MISSING,
    *,
    doc: str,
    rule: str | None = None,
    test: Callable[[object], bool] | None = None,
    parse: Callable[[object], object] | None = None,
    hint: str | None = None,
    single: bool = False,
):
    """A spec field: its default (none: required; a list or dict default is copied for each
    instance), `doc` (one sentence for docs/specs.md), `rule` (the text of what a value
    must be; replaces the type's) with `test` (True when the converted value keeps it),
    `parse` (raw value -> field value, raising Refused), `hint` (said when a required field
    is missing) and `single` (an array-of-tables field that also takes one table)."""
    metadata = {"doc": doc, "rule": rule, "test": test, "parse": parse, "hint": hint}
    metadata["single"] = single
    if isinstance(default, (list, dict)):
        return dataclasses.field(default_factory=lambda: type(default)(default), metadata=metadata)
    return dataclasses.field(default=default, metadata=metadata)


def shown(value, limit: int = 200) -> str:
    """`value` as the messages show it: its repr, cut at `limit` characters."""
    text = repr(value)
    return text if len(text) <= limit else f"{text[:limit]}..."


def load(cls, data, source: str, error, path: str = ""):
    """The dataclass `cls` built from the table `data` (module docstring); a refusal raises
    `error` with one line naming `source`, the field's path, its value and the rule."""
    at = f"{source}: {path}" if path else source
    if not isinstance(data, Mapping):
        raise error(f"{at} = {shown(data)}: expected a table")
    fields = {f.name: f for f in dataclasses.fields(cls)}
    unknown = sorted(str(k) for k in set(data) - set(fields))
    if unknown:
        table = f" of [{path}]" if path else ""
        raise error(
            f"{at}: unknown field {unknown[0]!r} (known{table}: {', '.join(sorted(fields))})"
        )
    hints = typing.get_type_hints(cls)
    values = {}
    for name, f in fields.items():
        where = f"{path}.{name}" if path else name
        if name in data:
            values[name] = _field(f, hints[name], data[name], source, where, error)
        elif f.default is MISSING and f.default_factory is MISSING:
            hint = f.metadata.get("hint")
            raise error(f"{source}: {where}: missing" + (f"; {hint}" if hint else ""))
    try:
        return cls(**values)
    except InputError as err:
        raise error(f"{at}: {err}") from None


def _field(f, hint, raw, source: str, where: str, error):
    """One field's value: parsed, converted to its type, and checked against its rule."""
    rule, test, parse = (f.metadata.get(k) for k in ("rule", "test", "parse"))
    try:
        if parse is not None:
            value = parse(raw)
        else:
            value = _convert(raw, hint, source, where, error, f.metadata.get("single"))
        if test is not None and not test(value):
            raise Refused(rule or "breaks its rule")
    except Refused as err:
        raise error(f"{source}: {where} = {shown(raw)}: {err}") from None
    except _WrongType as err:
        raise error(f"{source}: {where} = {shown(raw)}: {rule or err}") from None
    return value


class _WrongType(Exception):
    """A value of another type than its field's (the text says what was expected)."""


def _convert(raw, hint, source, where, error, single=False):
    """`raw` as type `hint` (module docstring); nested tables name their own paths."""
    origin, args = typing.get_origin(hint), typing.get_args(hint)
    if origin in (typing.Union, types.UnionType):
        if raw is None and type(None) in args:  # YAML's null: the field left out
            return None
        inner = [a for a in args if a is not type(None)]
        return _convert(raw, inner[0], source, where, error, single)
    if dataclasses.is_dataclass(hint):
        return load(hint, raw, source, error, where)
    if origin is tuple:
        inner = args[0]
        if single and isinstance(raw, Mapping):
            return (load(inner, raw, source, error, where),)
        if not isinstance(raw, list):
            raise _WrongType(f"expected a list of {_plural(inner)}")
        return tuple(_element(x, inner, source, f"{where}[{i}]", error) for i, x in enumerate(raw))
    if origin is dict or hint is dict:
        if not isinstance(raw, Mapping):
            raise _WrongType("expected a table")
        inner = args[1] if args else None
        if inner is None or inner is typing.Any:
            return dict(raw)
        return {k: _element(v, inner, source, f"{where}.{k}", error) for k, v in raw.items()}
    return _scalar(raw, hint, where)


def _element(raw, hint, source, where, error):
    """One element of a list or table, refused at its own path."""
    try:
        return _convert(raw, hint, source, where, error)
    except _WrongType as err:
        raise error(f"{source}: {where} = {shown(raw)}: {err}") from None


def _scalar(raw, hint, where):
    """A plain value of type `hint` (bool, int, float, str or Any), exactly."""
    if hint is typing.Any:
        return raw
    if hint is float and _is_number(raw):
        return float(raw)
    if hint is int and isinstance(raw, int) and not isinstance(raw, bool):
        return raw
    if hint in (bool, str) and isinstance(raw, hint):
        return raw
    if hint is float and isinstance(raw, (int, float)) and not isinstance(raw, bool):
        raise _WrongType("must be finite")  # the scenario loader's words for nan and inf
    if hint in TYPE_RULES:
        raise _WrongType(TYPE_RULES[hint])
    raise TypeError(f"{where}: a spec field of type {hint} is not supported")


def _is_number(x) -> bool:
    return isinstance(x, (int, float)) and not isinstance(x, bool) and math.isfinite(x)


def _plural(hint) -> str:
    if dataclasses.is_dataclass(hint):
        return "tables"
    return {bool: "true or false", int: "whole numbers", float: "numbers", str: "strings"}.get(
        hint, "values"
    )


# ------------------------------------------------------------------ shared field rules


def names(distinct: bool = True) -> dict:
    """The `parse` and `rule` of a non-empty list of names (listed once each, if
    `distinct`; spread into `entry`)."""

    def parse(value) -> tuple:
        if not (isinstance(value, list) and value and all(isinstance(v, str) for v in value)):
            raise Refused("expected a non-empty list of names")
        if distinct and len(set(value)) != len(value):
            raise Refused("a name is listed twice")
        return tuple(value)

    each = ", each once" if distinct else ""
    return {"parse": parse, "rule": f"a non-empty list of names{each}"}


def is_number(x) -> bool:
    """A finite int or float, not a bool."""
    return _is_number(x)


def whole_at_least(low: int) -> dict:
    """The `rule` and `test` of a whole number >= `low` (spread into `entry`)."""
    return {
        "rule": f"expected a whole number >= {low}",
        "test": lambda x: x >= low,
    }


def positive() -> dict:
    """The `rule` and `test` of a positive number."""
    return {"rule": "expected a positive number", "test": lambda x: x > 0}


def one_of(choices) -> dict:
    """The `rule` and `test` of one of `choices` (shown in the rule)."""
    return {
        "rule": f"must be one of {', '.join(choices)}",
        "test": lambda x: x in choices,
    }


def resolved(cls, table, source: str, **computed):
    """`cls` (a resolved spec) from `table` (its file, loaded from `source`): the fields
    both have by name are taken as they are, except those `computed` gives; a `name` left
    out of the file is the file's stem."""
    names = {f.name for f in dataclasses.fields(cls)}
    same = {f.name: getattr(table, f.name) for f in dataclasses.fields(table) if f.name in names}
    if "name" in same and same["name"] is None:
        same["name"] = Path(source).stem
    return cls(**{**same, **computed})


# ------------------------------------------------------------------------ documentation


def markdown(cls, title: str) -> list[str]:
    """The documentation of schema `cls`: its docstring, then one row per field (type,
    default, rule, meaning); the tables nested in it follow as sections of their own."""
    out = [f"## {title}", "", inspect.cleandoc(cls.__doc__ or ""), ""]
    out += _rows(cls)
    nested: dict = {}
    _nested(cls, nested, "")
    for table, paths in nested.items():
        where = ", ".join(f"`{p}`" for p in paths)
        out += [f"### {title}: {where}", "", inspect.cleandoc(table.__doc__ or ""), ""]
        out += _rows(table)
    return out


def _rows(cls) -> list[str]:
    out = ["| field | type | default | rule | meaning |", "|---|---|---|---|---|"]
    hints = typing.get_type_hints(cls)
    for f in dataclasses.fields(cls):
        kind = _type_text(hints[f.name], f.metadata.get("single"))
        rule = f.metadata.get("rule") or ""
        out.append(
            f"| `{f.name}` | {kind} | {_default_text(f)} | {rule} | {f.metadata.get('doc', '')} |"
        )
    return out + [""]


def _nested(cls, found: dict, prefix: str) -> None:
    """Every table nested in `cls` -> the paths it appears at (in field order)."""
    hints = typing.get_type_hints(cls)
    for f in dataclasses.fields(cls):
        table = _table_of(hints[f.name])
        if table is not None:
            path = _nested_path(prefix + f.name, hints[f.name])
            found.setdefault(table, []).append(path)
            _nested(table, found, path + ".")


def _nested_path(name: str, hint) -> str:
    """A nested table's path as written: `axis` for [[axis]], `targets.CASE.METHOD`."""
    depth = 0
    while True:
        origin, args = typing.get_origin(hint), typing.get_args(hint)
        if origin in (typing.Union, types.UnionType):
            hint = next(a for a in args if a is not type(None))
        elif origin is dict:
            depth, hint = depth + 1, args[1]
        elif origin is tuple:
            hint = args[0]
        else:
            break
    return name + "".join(f".{k}" for k in ("CASE", "METHOD", "KEY")[:depth])


def _table_of(hint):
    """The dataclass a field's values are tables of, at any depth, or None."""
    if dataclasses.is_dataclass(hint):
        return hint
    for arg in typing.get_args(hint):
        found = _table_of(arg)
        if found is not None:
            return found
    return None


def _type_text(hint, single: bool = False) -> str:
    """The field's type in TOML's words."""
    origin, args = typing.get_origin(hint), typing.get_args(hint)
    if origin in (typing.Union, types.UnionType):
        return _type_text(next(a for a in args if a is not type(None)), single)
    if origin is tuple and dataclasses.is_dataclass(args[0]):
        return "table or array of tables" if single else "array of tables"
    if origin is tuple:
        return f"list of {_plural(args[0])}"
    if origin is dict or hint is dict:
        return "table"
    return {bool: "true or false", int: "whole number", float: "number", str: "string"}.get(
        hint, "any"
    )


def _default_text(f) -> str:
    from .writing import toml_value

    if f.default is MISSING and f.default_factory is MISSING:
        return "required"
    value = f.default if f.default is not MISSING else f.default_factory()
    if value is None:
        return "none"
    if isinstance(value, dict):
        return "`{}`" if not value else f"`{value!r}`"
    return f"`{toml_value(list(value) if isinstance(value, tuple) else value)}`"
