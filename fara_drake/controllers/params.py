"""Parameter sets: frozen dataclasses whose defaults are Table 1 and whose
`__post_init__` enforces the paper's admissible ranges.

A field holds a scalar (broadcast to every joint) or one value per joint.
Each field's metadata carries its rule, so checking, messages and overrides
are written once here for every method.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field
from typing import ClassVar

import numpy as np

from ..errors import ParameterError, ParameterRangeError


@dataclass(frozen=True)
class Rule:
    """An interval rule `low <(=) x <(=) high` on every element of a parameter."""

    low: float | None = None
    high: float | None = None
    low_closed: bool = False
    high_closed: bool = False

    def holds(self, x: float) -> bool:
        if self.low is not None and not (x >= self.low if self.low_closed else x > self.low):
            return False
        if self.high is not None and not (x <= self.high if self.high_closed else x < self.high):
            return False
        return True

    def text(self, name: str) -> str:
        low_op = "<=" if self.low_closed else "<"
        high_op = "<=" if self.high_closed else "<"
        if self.high is None:
            return f"{name} {'>=' if self.low_closed else '>'} {_fmt(self.low)}"
        if self.low is None:
            return f"{name} {high_op} {_fmt(self.high)}"
        return f"{_fmt(self.low)} {low_op} {name} {high_op} {_fmt(self.high)}"


POSITIVE = Rule(low=0.0)
UNIT_OPEN = Rule(low=0.0, high=1.0)
ABOVE_ONE = Rule(low=1.0)
AT_LEAST_ONE = Rule(low=1.0, low_closed=True)


def param(default, rule: Rule = POSITIVE, tune: bool = True):
    """A dataclass field with its admissible range; `tune=False` keeps it out of
    `fara-drake tune`'s search space (a timing setting rather than a gain)."""
    metadata = {"rule": rule, "tune": tune}
    if isinstance(default, (list, tuple)):
        return field(default=tuple(default), metadata=metadata)
    return field(default=default, metadata=metadata)


def _fmt(x: float) -> str:
    return f"{x:g}"


@dataclass(frozen=True)
class ControllerParams:
    """Base of every method's parameter set."""

    method: ClassVar[str] = "?"
    # Paper symbols that are Python keywords are spelled with a trailing underscore.
    aliases: ClassVar[dict[str, str]] = {}
    # A method built on another (A5R on A5) names it here: in a scenario it takes that
    # method's table for the parameters they share, except `not_inherited` (`inheriting`).
    inherits: ClassVar[str | None] = None
    not_inherited: ClassVar[tuple[str, ...]] = ()

    def __post_init__(self):
        for f in dataclasses.fields(self):
            rule = f.metadata.get("rule")
            if rule is None:
                continue
            value = _as_numbers(self, f.name, getattr(self, f.name))
            object.__setattr__(self, f.name, value)
            for x in np.atleast_1d(value):
                if not rule.holds(float(x)):
                    self.fail(f.name, value, rule.text(self.symbol(f.name)))
        self.check_relations()

    def check_relations(self) -> None:
        """Rules that tie several parameters together; overridden per method."""

    def fail(self, name: str, value, rule: str):
        raise ParameterRangeError(
            f"{self.method}: parameter {self.symbol(name)} = {show_value(value)} is out of range "
            f"(the paper requires {rule})"
        )

    @classmethod
    def symbol(cls, name: str) -> str:
        return next((k for k, v in cls.aliases.items() if v == name), name)

    def per_joint(self, name: str, n: int) -> np.ndarray:
        """The parameter as an n-vector (a scalar is broadcast)."""
        value = np.asarray(getattr(self, name), dtype=float)
        if value.ndim == 0:
            return np.full(n, float(value))
        if value.shape != (n,):
            raise ParameterError(
                f"{self.method}: parameter {self.symbol(name)} = {show_value(value)} "
                f"has {value.size} values; the arm has {n} joints"
            )
        return value.copy()

    def with_overrides(self, overrides: dict[str, object]) -> ControllerParams:
        """A copy with some parameters replaced, checked like the defaults."""
        names = {f.name for f in dataclasses.fields(self)}
        changes = {}
        for key, value in overrides.items():
            name = self.aliases.get(key, key)
            if name not in names:
                known = ", ".join(sorted(self.symbol(n) for n in names))
                raise ParameterError(f"{self.method}: unknown parameter {key!r} (known: {known})")
            changes[name] = value
        new = dataclasses.replace(self, **changes)
        # Which parameters a table set (even to their default): `inheriting` keeps them.
        object.__setattr__(new, "_given", self.given() | {self.symbol(n) for n in changes})
        return new

    def given(self) -> frozenset:
        """The symbols of the parameters set by overrides (a scenario's table, --param),
        whether or not they differ from the defaults."""
        return getattr(self, "_given", frozenset())

    def set_values(self) -> dict[str, object]:
        """{symbol: value} of the parameters that were set or differ from the defaults:
        what a scenario file writes for this method."""
        values = self.as_dict()
        return {k: values[k] for k in values if k in self.given() or k in self.changed()}

    @classmethod
    def inheriting(
        cls, parent: ControllerParams | None, own: ControllerParams | None = None
    ) -> ControllerParams:
        """This method's parameters in a scenario whose table for `cls.inherits` is
        `parent` (None: none) and whose own table is `own` (None: none): the parent's set
        values for the parameters both have (but `not_inherited`), then `own`'s set values
        over them. Without a parent table, `own` or the defaults, unchanged."""
        if parent is None:
            return own if own is not None else cls()
        names = {cls.symbol(f.name) for f in dataclasses.fields(cls)}
        taken = {
            k: v
            for k, v in parent.set_values().items()
            if k in names and k not in cls.not_inherited
        }
        mine = own.set_values() if own is not None else {}
        return cls().with_overrides({**taken, **mine})

    def as_dict(self) -> dict[str, object]:
        return {self.symbol(f.name): getattr(self, f.name) for f in dataclasses.fields(self)}

    def changed(self) -> dict[str, tuple]:
        """{symbol: (value, default)} of the parameters that differ from their defaults."""
        defaults = type(self)().as_dict()
        return {k: (v, defaults[k]) for k, v in self.as_dict().items() if v != defaults[k]}


def _as_numbers(params: ControllerParams, name: str, value):
    """A finite float, or a tuple of finite floats; anything else is rejected."""
    items = value if isinstance(value, (list, tuple, np.ndarray)) else [value]
    numbers = []
    for x in items:
        if isinstance(x, bool) or not isinstance(x, (int, float, np.integer, np.floating)):
            raise ParameterError(
                f"{params.method}: parameter {params.symbol(name)} = {x!r} is not a number"
            )
        try:
            finite = math.isfinite(float(x))
        except OverflowError:  # a whole number beyond any float
            raise ParameterError(
                f"{params.method}: parameter {params.symbol(name)} = a "
                f"{len(str(abs(int(x))))}-digit number is too large for a "
                f"float"
            ) from None
        if not finite:
            raise ParameterError(
                f"{params.method}: parameter {params.symbol(name)} = {x!r} is not finite"
            )
        numbers.append(float(x))
    if not isinstance(value, (list, tuple, np.ndarray)):
        return numbers[0]
    if not numbers:
        raise ParameterError(f"{params.method}: parameter {params.symbol(name)} is empty")
    return tuple(numbers)


def show_value(value) -> str:
    """A parameter value as messages print it: 0.5, or (0.4, 0.8, 0.2)."""
    if isinstance(value, (tuple, list, np.ndarray)):
        return "(" + ", ".join(_fmt(float(x)) for x in np.ravel(value)) + ")"
    return _fmt(float(value)) if isinstance(value, (int, float)) else repr(value)


def parse_override(text: str) -> tuple[str, object]:
    """`name=value` or `name=v1,v2,v3` from the command line (numbers, or a word)."""
    if "=" not in text:
        raise ParameterError(f"--param {text!r}: expected NAME=VALUE, for example a=4")
    name, raw = (part.strip() for part in text.split("=", 1))
    if not name or not raw:
        raise ParameterError(f"--param {text!r}: expected NAME=VALUE, for example a=4")
    values = [_number(v.strip()) for v in raw.split(",")]
    if len(values) == 1:
        return name, values[0]
    if any(isinstance(v, str) for v in values):
        raise ParameterError(f"--param {text!r}: {raw!r} is not a comma list of numbers")
    return name, tuple(values)


def _number(text: str):
    for kind in (int, float):
        try:
            return kind(text)
        except ValueError:
            pass
    return text
