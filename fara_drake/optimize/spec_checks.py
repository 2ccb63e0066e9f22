"""Checks of the fields of a spec (tune's, calibrate's): each returns the value or raises
`error` with the field (`where`), its value and the rule it breaks."""

from __future__ import annotations

import math
from pathlib import Path

from ..config.scenario import PAPER_CASES, apply_overrides, load_scenario
from ..errors import InputError
from ..sim import metrics as metrics_lib


def read_spec(path, what: str, error) -> dict:
    """The TOML spec at `path` as data; `what` names it in the errors ("tuning spec")."""
    from ..config.scenario import read_table_file

    path = Path(path)
    if not path.is_file():
        raise error(f"{what} {str(path)!r}: no such file")
    return read_table_file(path, error)


def scenario_digest(scenario) -> str:
    """A scenario's content in 16 hex digits (sha256 of its fields as JSON)."""
    import hashlib
    import json

    from ..config.scenario import to_dict

    text = json.dumps(to_dict(scenario), sort_keys=True, default=str)
    return hashlib.sha256(text.encode()).hexdigest()[:16]


def is_number(x) -> bool:
    return isinstance(x, (int, float)) and not isinstance(x, bool) and math.isfinite(x)


def whole(value, where, low, error):
    if isinstance(value, bool) or not isinstance(value, int) or value < low:
        raise error(f"{where} = {value!r}: expected a whole number >= {low}")
    return value


def names(value, where, error):
    if not (isinstance(value, list) and value and all(isinstance(v, str) for v in value)):
        raise error(f"{where} = {value!r}: expected a non-empty list of names")
    if len(set(value)) != len(value):
        raise error(f"{where} = {value!r}: a name is listed twice")
    return value


def unknown_fields(data: dict, known, source: str, error) -> None:
    unknown = sorted(set(data) - set(known))
    if unknown:
        raise error(f"{source}: unknown field {unknown[0]!r} (known: {', '.join(sorted(known))})")


def scenarios(value, folder: Path, duration, where, sources: dict, error, required=False):
    """Paper cases or scenario TOMLs (relative to `folder`), with `duration` applied;
    `sources` gets scenario name -> case name or absolute path."""
    if (
        not isinstance(value, list)
        or (required and not value)
        or not all(isinstance(v, str) for v in value)
    ):
        raise error(
            f"{where} = {value!r}: expected a {'non-empty ' if required else ''}"
            f"list of paper cases ({', '.join(PAPER_CASES)}) or scenario TOMLs"
        )
    out = []
    for name in value:
        source = name if name in PAPER_CASES else str((folder / name).resolve())
        try:
            scenario = load_scenario(source)
            if duration is not None:
                scenario = apply_overrides(scenario, {"duration": duration})
        except InputError as err:
            raise error(f"{where}: {err}") from None
        if scenario.duration <= metrics_lib.RMSE_START:
            raise error(
                f"{where}: {name}: duration = {scenario.duration:g} must exceed "
                f"{metrics_lib.RMSE_START:g} s (the RMSE window's start)"
            )
        if scenario.name in sources and sources[scenario.name] != source:
            raise error(f"{where}: two scenarios are named {scenario.name!r}")
        sources[scenario.name] = source
        out.append(scenario)
    return tuple(out)


def with_preset(value: tuple, name, source: str, error) -> tuple:
    """The scenarios `value` with the preset `name` applied (presets.preset_overrides: its
    fields win over the scenarios'); a bad name or a preset that does not fit a scenario
    raises `error` naming the field."""
    from ..config.presets import preset_overrides

    try:
        overrides = preset_overrides(name)
    except InputError as err:
        raise error(f"{source}: {err}") from None
    try:
        return tuple(apply_overrides(s, overrides) for s in value)
    except InputError as err:
        raise error(f"{source}: preset = {name!r} does not fit a scenario: {err}") from None
