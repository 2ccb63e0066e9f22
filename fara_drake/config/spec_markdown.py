"""A spec's documentation written from its schema's fields (config.spec's `entry`): each
field's type, default, rule and meaning, and every table nested in it (docs/specs.md,
written by tools/spec_docs.py)."""

from __future__ import annotations

import dataclasses
import inspect
import types
import typing

from .spec import MISSING, plural
from .writing import toml_value

__all__ = ["markdown"]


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
        return f"list of {plural(args[0])}"
    if origin is dict or hint is dict:
        return "table"
    return {bool: "true or false", int: "whole number", float: "number", str: "string"}.get(
        hint, "any"
    )


def _default_text(f) -> str:
    if f.default is MISSING and f.default_factory is MISSING:
        return "required"
    value = f.default if f.default is not MISSING else f.default_factory()
    if value is None:
        return "none"
    if isinstance(value, dict):
        return "`{}`" if not value else f"`{value!r}`"
    return f"`{toml_value(list(value) if isinstance(value, tuple) else value)}`"
