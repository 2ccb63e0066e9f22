"""Sweep axes that set the same value: refused, since a point can hold only one of them.

Two axes collide when the values they set overlap: the same path twice, a list and one of
its elements (`q0` and `q0[0]`), `initial_error[i]` beside `q0[i]` (it sets q0[i], see
`fara_drake.scenario.apply_overrides`), a parameter under two of its names (an alias), or
`params.NAME` beside `params.METHOD.NAME`. Applied one after the other, the later axis
would silently overwrite the earlier one, and the table would label each point with a
value it never ran. `perturbations.tde_delay` sets A5's TDE delay j, so it collides with
an axis on j.
"""

from __future__ import annotations

from ..config.scenario import parse_path
from ..controllers import get_method
from ..errors import SweepError


def _canonical(method: str, name: str) -> str:
    cls = get_method(method).params
    return cls.aliases.get(name, name) if cls is not None else name


def has_param(method: str, name: str) -> bool:
    """Method `method` has a parameter `name` (or one of its aliases)."""
    cls = get_method(method).params
    return cls is not None and _canonical(method, name) in cls.__dataclass_fields__


def param_axis(name: str) -> tuple[str | None, str] | None:
    """(method, parameter) of a parameter axis: `params.NAME` (or `params.NAME[i]`) gives
    (None, NAME), `params.METHOD.NAME...` gives (METHOD, NAME); any other axis None."""
    keys = parse_path(name)
    if keys[0] != "params" or len(keys) < 2:
        return None
    if len(keys) == 2 or isinstance(keys[2], int):
        return None, str(keys[1])
    return str(keys[1]), str(keys[2])


def targets(axis_name: str, methods) -> list[tuple]:
    """The values an axis sets, as key paths (one per method for a parameter)."""
    keys = parse_path(axis_name)
    if keys[0] == "initial_error":
        return [("q0", *keys[1:])]
    if keys[0] == "perturbations" and keys[1:] == ["tde_delay"]:
        return [tuple(keys)] + [
            ("params", m, "j") for m in methods if has_param(m, "j") and has_param(m, "P")
        ]
    target = param_axis(axis_name)
    if target is None:
        return [tuple(keys)]
    method, name = target
    if method is None:  # params.NAME: each method that has it
        rest = keys[2:]
        return [("params", m, _canonical(m, name), *rest) for m in methods if has_param(m, name)]
    return [("params", method, _canonical(method, name), *keys[3:])]


def _overlap(a: tuple, b: tuple) -> bool:
    n = min(len(a), len(b))
    return a[:n] == b[:n]


def check_distinct(axes, methods, source: str) -> None:
    """Raises SweepError naming both axes if two of `axes` set an overlapping value."""
    seen = []
    for j, axis in enumerate(axes):
        mine = targets(axis.name, methods)
        for i, other, theirs in seen:
            clash = next(((a, b) for a in mine for b in theirs if _overlap(a, b)), None)
            if clash:
                raise SweepError(
                    f"{source}: axis[{j}] {axis.name!r} sets the value that "
                    f"axis[{i}] {other!r} sets ({_show(min(clash, key=len))}); "
                    f"a point holds one value of it, so give it one axis"
                )
        seen.append((j, axis.name, mine))


def _show(keys: tuple) -> str:
    text = ""
    for key in keys:
        text += f"[{key}]" if isinstance(key, int) else (f".{key}" if text else str(key))
    return text
