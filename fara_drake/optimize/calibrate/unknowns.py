"""What a calibration changes: its unknowns (each a scenario path over a range) and fixed
settings, checked on every case when the spec is loaded; which paths it may change
(`check_path`: never a controller gain); and a trial's values as scenario overrides
(`overrides`: per-joint lists filled in)."""

from __future__ import annotations

import math
from dataclasses import dataclass

from ...config.scenario import Scenario, apply_overrides, parse_path
from ...config.spec import is_number
from ...controllers import get_method
from ...errors import InputError, SweepError

# Scenario fields that set a controller's Table 1 parameters by another path.
GAIN_PATHS = {"perturbations.tde_delay": "it sets A5's TDE delay j"}


class CalibrateError(SweepError):
    """A bad calibration spec or model file; the message names the field."""


def check_path(path: str, where: str, what: str = "an unknown") -> None:
    """Refuses a path that would change a controller gain (never calibrated)."""
    try:
        keys = parse_path(path)
    except InputError as err:
        raise CalibrateError(f"{where}: {err}") from None
    if path in GAIN_PATHS:
        raise CalibrateError(
            f"{where}: {path!r} {GAIN_PATHS[path]}, a Table 1 parameter; "
            f"calibrate never changes a controller gain (the unknowns are the "
            f"plant's and the simulation's)"
        )
    if keys[0] != "params":
        return
    if len(keys) < 3 or not isinstance(keys[2], str):
        raise CalibrateError(f"{where}: {path!r}: name one setting, e.g. params.A5.tde_torque")
    method, name = keys[1], keys[2]
    try:
        cls = get_method(method).params
    except InputError as err:
        raise CalibrateError(f"{where}: {path!r}: {err}") from None
    field = cls.__dataclass_fields__.get(cls.aliases.get(name, name)) if cls else None
    if field is not None and field.metadata.get("rule") is not None:
        raise CalibrateError(
            f"{where}: {path!r} is a controller gain of {method} (Table 1); "
            f"calibrate never changes a gain: the unknowns are the plant's and "
            f"the simulation's (settings that are no gain, such as "
            f"params.A5.tde_torque, may be fixed)"
        )
    if field is not None and what == "an unknown":
        raise CalibrateError(
            f"{where}: {path!r} is a setting, not a number to fit: put it in "
            f"[fixed] (one calibration per setting compares them)"
        )


# --- unknowns and fixed settings ---------------------------------------------------------


@dataclass(frozen=True)
class Unknown:
    """One value to identify: an `apply_overrides` path searched over [low, high]."""

    path: str
    low: float
    high: float
    log: bool

    def width(self, a: float, b: float) -> float:
        """|b - a| as a share of the range, on the unknown's own scale."""
        f = (lambda x: math.log(x)) if self.log else (lambda x: x)
        return abs(f(b) - f(a)) / (f(self.high) - f(self.low))


def fixed_settings(value: dict, where, cases) -> dict:
    """[fixed]: each path a setting calibrate may change, applied on every case."""
    for path, x in value.items():
        check_path(path, f"{where}.{path!r}", "a fixed setting")
        for scenario in cases:
            _apply(scenario, {path: x}, f"{where}.{path!r}")
    return dict(value)


def unknown_ranges(value: dict, where, cases, fixed) -> tuple[Unknown, ...]:
    """[unknowns]: each path with its range, both ends applied on every case."""
    if not value:
        raise CalibrateError(
            f'{where}: expected a table of "path" = {{log = [low, high]}} or '
            f"{{linear = [low, high]}}, at least one"
        )
    out = []
    for path, entry in value.items():
        at = f"{where}.{path!r}"
        check_path(path, at)
        if path in fixed:
            raise CalibrateError(f"{at}: also in [fixed]; a path is either fixed or fitted")
        out.append(_range(path, entry, at))
    # Each end of each range, the other unknowns at their low ends, with the fixed settings.
    lows = {u.path: u.low for u in out}
    for u in out:
        for scenario in cases:
            for x in (u.low, u.high):
                values = {**fixed, **lows, u.path: x}
                try:
                    changes = overrides(scenario, values)
                except CalibrateError as err:
                    raise CalibrateError(f"{where}.{u.path!r}: {err}") from None
                _apply(scenario, changes, f"{where}.{u.path!r}")
    return tuple(out)


def first_trial(value, where, unknowns) -> dict:
    """The first trial's values of some unknowns (the others: the sampler's first pick)."""
    ranges = {u.path: u for u in unknowns}
    for path, x in value.items():
        u = ranges.get(path)
        if u is None:
            raise CalibrateError(f"{where}.{path!r}: not one of the unknowns")
        if not (is_number(x) and u.low <= x <= u.high):
            raise CalibrateError(
                f"{where}.{path!r} = {x!r}: must be a number in its range [{u.low:g}, {u.high:g}]"
            )
    return {k: float(v) for k, v in value.items()}


def _range(path, entry, where) -> Unknown:
    if isinstance(entry, list):
        entry = {"linear": entry}
    if not (isinstance(entry, dict) and len(entry) == 1 and set(entry) <= {"log", "linear"}):
        raise CalibrateError(
            f"{where} = {entry!r}: expected {{log = [low, high]}}, "
            f"{{linear = [low, high]}} or [low, high] (linear)"
        )
    ((scale, bounds),) = entry.items()
    if not (
        isinstance(bounds, list)
        and len(bounds) == 2
        and all(is_number(x) for x in bounds)
        and bounds[0] < bounds[1]
    ):
        raise CalibrateError(
            f"{where} = {entry!r}: a range is [low, high], numbers with low < high"
        )
    if scale == "log" and bounds[0] <= 0:
        raise CalibrateError(f"{where} = {entry!r}: a log range needs low > 0")
    return Unknown(path, float(bounds[0]), float(bounds[1]), scale == "log")


def _apply(scenario: Scenario, changes: dict, where: str) -> Scenario:
    try:
        return apply_overrides(scenario, changes)
    except InputError as err:
        raise CalibrateError(f"{where}: {err}") from None


# --- a trial's values as scenario overrides -------------------------------------------------

LIMIT = "perturbations.torque_limit"


def overrides(scenario: Scenario, values: dict) -> dict:
    """`values` ({path: value}) as overrides of `scenario`. Per-joint lists that are
    empty or one value for all joints in the scenario (actuator limits, lags, slew rates)
    take a number for every joint at once, and their elements (`X[i]`) become one full
    list: the joints not named keep the scenario's value; where the list is empty, the
    actuator limits are the arm's effort limits (where Drake clamps anyway), and any other
    list needs every joint named. (The arm's inertial lists do this themselves.)"""
    out, lists = {}, {}
    for path, value in values.items():
        keys = parse_path(path)
        whole = keys[:-1] if isinstance(keys[-1], int) else keys
        current = _joint_list(scenario, whole)
        if current is None:
            out[path] = value
        elif whole is keys:  # the whole list: a number for every joint
            out[path] = [value] * scenario.num_joints if is_number(value) else value
        else:
            lists.setdefault(path.rpartition("[")[0], (current, {}))[1][keys[-1]] = value
    for path, (current, elements) in lists.items():
        out[path] = _full_list(scenario, path, current, elements)
    return out


def _joint_list(scenario: Scenario, keys):
    """The tuple at `keys` if it is a per-joint list with fewer values than joints (and
    not one the arm fills in itself), else None."""
    value = scenario
    for key in keys:
        if isinstance(key, int) or hasattr(value, "per_joint") or key == "params":
            return None
        value = getattr(value, key, None)
        if value is None:
            return None
    return value if isinstance(value, tuple) and len(value) < scenario.num_joints else None


def _full_list(scenario, path: str, current: tuple, elements: dict) -> list[float]:
    n = scenario.num_joints
    if current:
        full = [float(current[0])] * n
    elif path == LIMIT:
        from ...plant.model import effort_limits, make_plant

        full = [float(x) for x in effort_limits(make_plant(scenario.arm))]
    else:
        missing = sorted(set(range(n)) - set(elements))
        full = [None] * n
        if missing and all(i < n for i in elements):
            raise CalibrateError(
                f"{path}[{missing[0]}]: {path} is empty in {scenario.name!r}, "
                f"so every joint's value must be given (or {path} as one "
                f"number for all)"
            )
    for i, value in elements.items():
        if i >= n:
            raise CalibrateError(f"{path}[{i}]: the scenario {scenario.name!r} has {n} joints")
        full[i] = float(value)
    return full
