"""The search space of `fara-drake tune`: one Optuna parameter per tunable gain, from
the method's parameter rules (the bounds are documented in docs/specs.md, "Tune")."""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np

from ...config.scenario import Scenario, apply_overrides
from ...controllers import get_method
from ...controllers.params import ParameterError, show_value
from ...errors import SweepError

OPEN_MARGIN = 1e-3  # open ends of a uniform range are moved in by this share of it


class TuneError(SweepError):
    """A bad tuning spec or storage; the message names the field."""


@dataclass(frozen=True)
class Dimension:
    """One Optuna parameter: `name` is the parameter's symbol, with [i] for one joint."""

    name: str
    symbol: str
    index: int | None
    low: float
    high: float
    log: bool
    default: float


@dataclass(frozen=True)
class Space:
    method: str
    dimensions: tuple[Dimension, ...]
    defaults: dict  # symbol -> Table 1's value (a number or a tuple per joint)
    fixed: dict  # symbol -> value, or "X[i]" -> value for one joint

    def table1(self) -> dict:
        return {d.name: d.default for d in self.dimensions}

    def overrides(self, values: dict, table1: bool = False) -> dict:
        """The parameter overrides of a trial with Optuna values `values`; none for Table
        1's trial, which runs every scenario with its own parameters."""
        if table1:
            return {}
        out = {}
        per_joint = {s: list(v) for s, v in self.defaults.items() if isinstance(v, tuple)}
        for key, value in self.fixed.items():
            symbol, index = _split_index(key)
            if index is None:
                out[symbol] = value
            else:
                per_joint[symbol][index] = value
                out[symbol] = None
        for d in self.dimensions:
            if d.index is None:
                out[d.symbol] = float(values[d.name])
            else:
                per_joint[d.symbol][d.index] = float(values[d.name])
                out[d.symbol] = None
        return {s: (tuple(per_joint[s]) if v is None else v) for s, v in out.items()}


def _split_index(key: str):
    if key.endswith("]") and "[" in key:
        symbol, _, index = key[:-1].partition("[")
        if index.isdigit():
            return symbol, int(index)
    return key, None


def build_space(method: str, scenario: Scenario, table: dict, where: str) -> Space:
    """A method's space from its parameter rules, narrowed or fixed by `table` ([space.X])."""
    cls = get_method(method).params
    defaults = with_gains(scenario, method, {})
    fields = {
        cls.symbol(f.name): f
        for f in dataclasses.fields(cls)
        if f.metadata.get("rule") is not None and f.metadata.get("tune", True)
    }
    values = {s: getattr(defaults, f.name) for s, f in fields.items()}
    table = dict(table or {})
    _check_table(table, fields, values, method, where)
    fixed, dims = {}, []
    for symbol, f in fields.items():
        default = values[symbol]
        elements = list(enumerate(default)) if isinstance(default, tuple) else [(None, default)]
        for index, d in elements:
            name = symbol if index is None else f"{symbol}[{index}]"
            entry = table.get(name, table.get(symbol))  # "X[i]" wins over "X"
            dim = _dimension(
                name,
                symbol,
                index,
                d,
                f.metadata["rule"],
                entry,
                f"{where}.{name if name in table else symbol}",
                cls,
            )
            if isinstance(dim, Dimension):
                dims.append(dim)
            elif dim is not None:
                fixed[name if index is not None and name in table else symbol] = dim
    return Space(method, tuple(dims), values, fixed)


def _check_table(table: dict, fields: dict, values: dict, method: str, where: str) -> None:
    """Every key of [space.X] names a tunable parameter (or one joint of a per-joint one),
    and a list to fix has one value per element."""
    for key in table:
        symbol, index = _split_index(key)
        if symbol not in fields:
            raise TuneError(
                f"{where}.{key}: {method} has no tunable parameter {symbol!r} "
                f"(tunable: {', '.join(fields)})"
            )
        if index is not None and not (
            isinstance(values[symbol], tuple) and index < len(values[symbol])
        ):
            raise TuneError(
                f"{where}.{key}: {symbol} is not a per-joint parameter with a joint {index}"
            )
    for key, entry in table.items():
        symbol, index = _split_index(key)
        fix = entry.get("fix") if isinstance(entry, dict) else None
        n = 1 if index is not None else len(np.atleast_1d(values[symbol]))
        if isinstance(fix, list) and len(fix) != n:
            raise TuneError(f"{where}.{key} = {entry!r}: expected {n} value(s) to fix")


def _dimension(name, symbol, index, d, rule, entry, where, cls):
    """A Dimension, a fixed value (from `entry`), or None (stays at Table 1's value)."""
    if entry is not None and not isinstance(entry, list):
        value = entry.get("fix") if isinstance(entry, dict) and set(entry) == {"fix"} else entry
        if not (isinstance(value, (int, float, list)) and not isinstance(value, bool)):
            raise TuneError(
                f"{where} = {entry!r}: expected [low, high], a number, or "
                f"{{fix = [..]}} for one value per joint"
            )
        try:
            cls().with_overrides({symbol: tuple(value) if isinstance(value, list) else value})
        except ParameterError as err:
            raise TuneError(f"{where}: {err}") from None
        return tuple(float(v) for v in value) if isinstance(value, list) else float(value)
    if entry is not None:
        if not (
            len(entry) == 2
            and all(isinstance(x, (int, float)) and not isinstance(x, bool) for x in entry)
            and entry[0] < entry[1]
        ):
            raise TuneError(f"{where} = {entry!r}: a range is [low, high] with low < high")
        low, high = map(float, entry)
        for x in (low, high):
            if not rule.holds(x):
                raise TuneError(
                    f"{where} = {entry!r}: {show_value(x)} breaks the rule {rule.text(symbol)}"
                )
        if not low <= d <= high:
            raise TuneError(
                f"{where} = {entry!r}: must contain Table 1's value "
                f"{show_value(d)} (always the first trial); fix the parameter instead"
            )
        log = low > 0 and (rule.high is None or rule.low == 0)
        return Dimension(name, symbol, index, low, high, log, float(d))
    bounds = default_bounds(rule, d)
    if bounds is None:
        return None
    return Dimension(name, symbol, index, *bounds, float(d))


def default_bounds(rule, d: float):
    """(low, high, log) of a parameter with Table 1 value d, from its rule (module docstring);
    None when the rule leaves nothing to search."""
    low, high = rule.low, rule.high
    if low is not None and high is None:
        if d <= low:
            return None
        return low + (d - low) / 10.0, low + 10.0 * (d - low), True
    if low == 0.0:
        top = high if rule.high_closed else high * (1.0 - OPEN_MARGIN)
        return d / 10.0, min(10.0 * d, top), True
    if low is not None and high is not None:
        margin = OPEN_MARGIN * (high - low)
        return (
            low + (0.0 if rule.low_closed else margin),
            high - (0.0 if rule.high_closed else margin),
            False,
        )
    if high is not None:
        if d >= high:
            return None
        return high - 10.0 * (high - d), high - (high - d) / 10.0, False
    return None


def with_gains(scenario: Scenario, method: str, overrides: dict):
    """The method's parameters on `scenario` with a trial's `overrides` (the one place the
    tuner changes gains)."""
    from ...sim.simulation import resolve_params

    return resolve_params(
        apply_overrides(scenario, {f'params."{method}".{k}': v for k, v in overrides.items()}),
        method,
    )
