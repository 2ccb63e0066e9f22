"""Typed documents: one loader for every table-shaped file fara-drake reads (the scenario,
sweep, tune and calibrate specs, presets, calibrated models) and every value an override sets.

A schema is a frozen dataclass; a spec's fields are made with `entry` (default, `doc`, and
where the type says too little a `rule` with its `test`, or a `parse` of its own).
`load(cls, data, source, error)` builds it from plain data (a TOML or YAML table,
`config.documents`) by its type hints, and `convert(raw, hint, where, error)` reads one
value the same way (config.overrides):

- `bool`, `int`, `float`, `str`: exactly that (a number field refuses true, NaN and inf; a
  whole number field refuses 2.0 unless the style takes it); a whole number beyond its
  field (a C++ integer, a double) is refused by its digit count;
- `tuple[X, ...]`: a list of X; `X | None`: X, or absent or null (the default None); a
  union of several types (`float | tuple`): as it is, for `__post_init__` to check;
- a dataclass: a table; `tuple[D, ...]`: an array of tables (`[[axis]]`), or one table
  where the field says `single=True`; `dict[str, X]`: a table of names to X;
- a type the style reads itself (`Style.readers`): the scenario's Drake SimulatorConfig and
  its ControllerParams table per method (config.schema).

Every refusal is one line naming the field's path, the value and the rule: an unknown key
(with the keys the table knows), a missing required field, a value of the wrong type or
outside its rule; relations between fields are checked in `__post_init__` (InputError).
A `Style` holds the words of those lines and the few rules where families of documents
differ. `SPEC`, the default, is the spec files': `spec.toml: fit[1].cases = 3: ...`, values
cut at 200 characters, fields read in the schema's order. The scenario's
(`config.schema.SCENARIO`) names the dotted path alone (`unknown field 'arm.foo' (known:
...)`, `missing field arm.x`, as the bad-input table asserts; config.scenario adds the
file), takes 2.0 in a whole number field, and checks for missing fields before it reads the
data's in their order. `config.spec_markdown` writes docs/specs.md from a spec's fields.
"""

from __future__ import annotations

import dataclasses
import math
import types
import typing
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from pathlib import Path

from ..errors import InputError

__all__ = [
    "entry",
    "load",
    "convert",
    "Style",
    "SPEC",
    "Place",
    "Refused",
    "names",
    "is_number",
    "whole_at_least",
    "positive",
    "one_of",
    "resolved",
    "shown",
    "plural",
    "MAX_WHOLE",
]

MISSING = dataclasses.MISSING
# What a value of each plain type must be, said when it is not.
TYPE_RULES = {
    bool: "expected true or false",
    int: "expected a whole number",
    float: "expected a number",
    str: "expected a string",
}
# Whole numbers stay below this (Drake's integers are at most 64 bits).
MAX_WHOLE = 2**63


class Refused(InputError):
    """Raised by a field's `parse` or a style's reader with the rule the value breaks (the
    loader adds the field's path and the value, or `shown` in its place)."""

    def __init__(self, rule: str, shown: str | None = None):
        super().__init__(rule)
        self.shown = shown


class _WrongType(Refused):
    """A value of another type than its field's (a field's own `rule` replaces the text)."""


@dataclass(frozen=True)
class Style:
    """How one family of documents words its refusals, and the rules where families differ
    (module docstring). The templates' fields: `at` (the place: the source, then the
    path), `key`, `full` (the path of an unknown key), `known`, `table` (" of [path]"),
    `where` (a missing field's path), `hint`, `err`, `items`."""

    unknown: str = "{at}: unknown field {key!r} (known{table}: {known})"
    missing: str = "{at}: missing{hint}"
    checked: str | None = "{at}: {err}"  # a __post_init__ refusal; None: raised as it is
    a_list: str = "expected a list of {items}"
    root: str = "the document"  # the place of the whole document when there is no source
    limit: int | None = 200  # a value is shown cut at this many characters (None: whole)
    whole_floats: bool = False  # a whole number field takes 2.0 (as 2)
    data_order: bool = False  # missing fields first, then the data's in its order
    readers: tuple = ()  # (type hint, read(raw, place) -> value) pairs

    def reader(self, hint):
        """The style's own reader of `hint`, or None."""
        return next((read for kind, read in self.readers if kind == hint), None)


SPEC = Style()


@dataclass(frozen=True)
class Place:
    """Where a value is read: the document (`source`, possibly empty), the field's `path`
    in it, the error raised and the style of its line."""

    source: str
    path: str
    error: type
    style: Style = SPEC

    def at(self) -> str:
        """The place as the lines name it."""
        if self.source and self.path:
            return f"{self.source}: {self.path}"
        return self.source or self.path or self.style.root

    # Built directly: dataclasses.replace costs microseconds, once per list item read.
    def child(self, key) -> Place:
        path = f"{self.path}.{key}" if self.path else str(key)
        return Place(self.source, path, self.error, self.style)

    def item(self, index: int) -> Place:
        return Place(self.source, f"{self.path}[{index}]", self.error, self.style)

    def refused(self, raw, rule: str, value: str | None = None) -> InputError:
        """The error of `raw` (shown as `value`, if given) breaking `rule` here."""
        return self.error(f"{self.at()} = {value or shown(raw, self.style.limit)}: {rule}")

    def unknown(self, key, known) -> InputError:
        """The error of an unknown key of the table here."""
        return self.error(
            self.style.unknown.format(
                at=self.at(),
                key=str(key),
                full=self.child(key).path,
                known=", ".join(sorted(known)),
                table=f" of [{self.path}]" if self.path else "",
            )
        )

    def missing(self, hint: str | None) -> InputError:
        """The error of a required field (here) left out."""
        text = self.style.missing.format(
            at=self.at(), where=self.path, hint=f"; {hint}" if hint else ""
        )
        return self.error(text)

    def convert(self, raw, hint):
        """`raw` as type `hint`, or the error naming this place."""
        try:
            return _convert(raw, hint, self)
        except Refused as err:
            raise self.refused(raw, str(err), err.shown) from None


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


def shown(value, limit: int | None = 200) -> str:
    """`value` as the messages show it: its repr, cut at `limit` characters (None: whole)."""
    text = repr(value)
    return text if limit is None or len(text) <= limit else f"{text[:limit]}..."


def load(cls, data, source: str, error, path: str = "", style: Style = SPEC):
    """The dataclass `cls` built from the table `data` (module docstring); a refusal raises
    `error` with one line naming `source`, the field's path, its value and the rule, in
    the words of `style`."""
    return _table(cls, data, Place(source, path, error, style))


def convert(raw, hint, where: str, error, style: Style = SPEC, source: str = ""):
    """One value `raw` as type `hint`, by `load`'s rules; a refusal raises `error` naming
    `where` (a field's path) in the words of `style`."""
    return Place(source, where, error, style).convert(raw, hint)


def _table(cls, data, place: Place):
    """The dataclass `cls` from the table `data`, read at `place`."""
    if not isinstance(data, Mapping):
        raise place.refused(data, "expected a table")
    fields = {f.name: f for f in dataclasses.fields(cls)}
    unknown = sorted(str(k) for k in set(data) - set(fields))
    if unknown:
        raise place.unknown(unknown[0], fields)
    hints = typing.get_type_hints(cls)
    order = list(fields)
    if place.style.data_order:  # every missing field first (schema order), then the data's
        order = [k for k in fields if k not in data] + list(data)
    values = {}
    for name in order:
        f = fields[name]
        if name in data:
            values[name] = _field(f, hints[name], data[name], place.child(name))
        elif f.default is MISSING and f.default_factory is MISSING:
            raise place.child(name).missing(f.metadata.get("hint"))
    if place.style.checked is None:
        return cls(**values)  # its __post_init__ raises InputError for a bad value
    try:
        return cls(**values)
    except InputError as err:
        raise place.error(place.style.checked.format(at=place.at(), err=err)) from None


def _field(f, hint, raw, place: Place):
    """One field's value: parsed, converted to its type, and checked against its rule (a
    null left for a field whose default is None is the field left out)."""
    rule, test, parse = (f.metadata.get(k) for k in ("rule", "test", "parse"))
    try:
        if parse is not None:
            value = parse(raw)
        else:
            value = _convert(raw, hint, place, f.metadata.get("single"))
        if test is not None and not (value is None and f.default is None) and not test(value):
            raise Refused(rule or "breaks its rule")
    except _WrongType as err:
        raise place.refused(raw, rule or str(err), None if rule else err.shown) from None
    except Refused as err:
        raise place.refused(raw, str(err), err.shown) from None
    return value


def _convert(raw, hint, place: Place, single=False):
    """`raw` as type `hint` (module docstring); nested tables name their own paths."""
    read = place.style.reader(hint)
    if read is not None:
        return read(raw, place)
    origin, args = typing.get_origin(hint), typing.get_args(hint)
    if origin in (typing.Union, types.UnionType):
        inner = [a for a in args if a is not type(None)]
        if raw is None and len(inner) < len(args):  # YAML's null: the field left out
            return None
        if len(inner) > 1:  # several types: the dataclass's __post_init__ checks
            return raw
        return _convert(raw, inner[0], place, single)
    if dataclasses.is_dataclass(hint):
        return raw if isinstance(raw, hint) else _table(hint, raw, place)
    if origin is tuple:
        inner = args[0]
        if single and isinstance(raw, Mapping):
            return (_table(inner, raw, place),)
        if not isinstance(raw, (list, tuple)):
            raise _WrongType(place.style.a_list.format(items=plural(inner)))
        return tuple(place.item(i).convert(x, inner) for i, x in enumerate(raw))
    if origin is dict or hint is dict:
        if not isinstance(raw, Mapping):
            raise _WrongType("expected a table")
        inner = args[1] if args else None
        if inner is None or inner is typing.Any:
            return dict(raw)
        return {k: place.child(k).convert(v, inner) for k, v in raw.items()}
    return _scalar(raw, hint, place)


def _scalar(raw, hint, place: Place):
    """A plain value of type `hint` (bool, int, float, str or Any)."""
    if hint is typing.Any:
        return raw
    if hint is int or hint is float:
        return _number(raw, hint, place.style.whole_floats)
    if hint in (bool, str) and isinstance(raw, hint):
        return raw
    if hint in TYPE_RULES:
        raise _WrongType(TYPE_RULES[hint])
    raise TypeError(f"{place.path}: a field of type {hint} is not supported")


def _number(raw, hint, whole_floats: bool):
    """A number as `hint` (float, or int: exactly, or also as 2.0 if `whole_floats`)."""
    loose = hint is float or whole_floats
    if isinstance(raw, bool) or not isinstance(raw, (int, float) if loose else int):
        raise _WrongType(TYPE_RULES[float if loose else int])
    _check_magnitude(raw, hint)
    if not math.isfinite(raw):
        raise _WrongType("must be finite")
    if hint is int and raw != int(raw):
        raise _WrongType("expected a whole number")
    value = hint(raw)
    _check_magnitude(value, hint)  # 1e300 in a whole number field
    return value


def _check_magnitude(value, hint) -> None:
    """A whole number beyond what its field holds (a float field: about 1.8e308; a whole
    number field: a C++ integer, below MAX_WHOLE) is refused by its digit count, before
    any conversion overflows."""
    if not isinstance(value, int) or abs(value) < MAX_WHOLE:
        return
    digits = f"a {len(str(abs(value)))}-digit number"
    if hint is int:
        raise Refused(f"too large for a whole number field (at most {MAX_WHOLE - 1})", digits)
    try:
        float(value)
    except OverflowError:
        raise Refused("too large for a float (at most about 1.8e308)", digits) from None


def plural(hint) -> str:
    """What a list of `hint` holds, in the messages' words ("numbers", "tables")."""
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
    return isinstance(x, (int, float)) and not isinstance(x, bool) and math.isfinite(x)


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
