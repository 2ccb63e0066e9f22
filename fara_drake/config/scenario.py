"""Scenario data: what to simulate (reference, initial state, forces, model error, timing,
Drake's `SimulatorConfig`, controller parameters), with the paper's two cases predefined.

One typed schema, one way in, one way to change it:
- `load_scenario(name or path)`: a paper case, or a TOML (or YAML) file; every table and
  field is checked at load time, unknown ones are rejected with their names;
- `apply_overrides(scenario, {"path.to.field[i]": value})`: the one override function that
  the command line, sweep axes, tuning and calibration use;
- `to_toml(scenario)` writes a file that loads back to an equal scenario.

The modules: the dataclasses and the style they are read in (`config.schema`), read by the
typed loader every document shares (`config.spec`), overrides (`config.overrides`), writing
(`config.writing`); this one loads, and re-exports their public names. Scenario data in,
Diagram out: `fara_drake.sim.diagram.build_diagram` composes it.
"""

from __future__ import annotations

import dataclasses
import typing
from collections.abc import Mapping
from pathlib import Path

from pydrake.systems.analysis import SimulatorConfig

from ..errors import InputError, ScenarioError
from ..resources import scenarios_dir
from .documents import read_table_file
from .overrides import apply_overrides, parse_path
from .schema import (
    MAX_SAMPLES,
    MIN_ACCURACY,
    PAPER_CASES,
    SCENARIO,
    SEED_LIMIT,
    PerturbationSpec,
    Scenario,
    check_simulator_config,
    default_simulator_config,
)
from .spec import MAX_WHOLE, load
from .writing import quote_key, to_dict, to_toml, toml_value

__all__ = [
    "Scenario",
    "PerturbationSpec",
    "ScenarioError",
    "PAPER_CASES",
    "MAX_SAMPLES",
    "MAX_WHOLE",
    "MIN_ACCURACY",
    "SEED_LIMIT",
    "load_scenario",
    "case_source",
    "shipped_scenarios",
    "from_dict",
    "read_table_file",
    "to_dict",
    "to_toml",
    "toml_value",
    "apply_overrides",
    "parse_path",
    "check_simulator_config",
    "default_simulator_config",
]


def load_scenario(text_or_path: str | Path) -> Scenario:
    """A paper case by name ("exponential", "sinusoidal"), a scenario shipped in the
    package's scenarios/ by name (e.g. "fara_at2_6dof"), or a TOML or YAML file."""
    key = str(text_or_path)
    if key in PAPER_CASES:
        return PAPER_CASES[key]
    path = Path(key)
    if _is_shipped_name(key, path):
        path = scenarios_dir() / f"{key}.toml"
    if not path.is_file():
        raise ScenarioError(
            f"case = {key!r}: not a paper case ({', '.join(PAPER_CASES)}), "
            f"not a shipped scenario ({', '.join(shipped_scenarios())}) "
            f"and no such file"
        )
    data = read_table_file(path, ScenarioError)
    arm = data.get("arm")
    if isinstance(arm, dict) and isinstance(arm.get("urdf"), str) and "://" not in arm["urdf"]:
        # A relative URDF path is relative to the scenario file, not to the working folder.
        data["arm"] = {**arm, "urdf": str((path.parent / arm["urdf"]).resolve())}
    if isinstance(arm, dict) and isinstance(arm.get("packages"), list):
        # So is a package folder: NAME=DIR or DIR.
        data["arm"] = {
            **data["arm"],
            "packages": [_relative_package(p, path.parent) for p in arm["packages"]],
        }
    return from_dict(data, source=str(path))


def case_source(case: str, folder: str | Path = ".") -> str:
    """The one reading of a case named in a spec (`base`, relative to the spec's `folder`)
    or on the command line (`--case`, relative to the working folder), as `load_scenario`
    reads it: a paper case's name, a shipped scenario's name (when `folder` has no such
    file), or else the file's absolute path (so it loads from any folder)."""
    path = Path(folder) / case
    if case in PAPER_CASES or _is_shipped_name(case, path):
        return case
    return str(path.resolve())


def _is_shipped_name(key: str, path: Path) -> bool:
    """`key` names a scenario in the package's scenarios/ and `path` is no file."""
    return (
        not path.is_file() and key.isidentifier() and (scenarios_dir() / f"{key}.toml").is_file()
    )


def _relative_package(entry, folder: Path):
    if not isinstance(entry, str):
        return entry
    name, sep, where = entry.rpartition("=")
    return f"{name}{sep}{(folder / where).resolve()}" if where else entry


def shipped_scenarios() -> list[str]:
    """The names of the scenario files in the package's scenarios/."""
    return sorted(p.stem for p in scenarios_dir().glob("*.toml"))


def from_dict(data: Mapping, source: str = "scenario") -> Scenario:
    """A Scenario from plain data, naming the field of any error.

    With `base = "sinusoidal"` the data is a set of changes to that paper case, applied
    through `apply_overrides` (tables are merged field by field)."""
    data = dict(data)
    base = data.pop("base", None)
    try:
        if base is None:
            return load(Scenario, data, "", ScenarioError, style=SCENARIO)
        if not isinstance(base, str) or base not in PAPER_CASES:
            raise ScenarioError(f"base = {base!r} must be one of {', '.join(PAPER_CASES)}")
        data.setdefault("v0", [])  # at rest, on the file's own joints
        return apply_overrides(PAPER_CASES[base], dict(_flatten(data, Scenario)))
    except InputError as err:  # a spec's own __post_init__ among them
        raise ScenarioError(f"{source}: {err}") from None


def _flatten(data: Mapping, cls, prefix: str = ""):
    """(path, value) pairs: a table of a spec field is entered, anything else is a value."""
    hints = typing.get_type_hints(cls)
    for key, value in data.items():
        path = f"{prefix}{quote_key(str(key))}"
        hint = hints.get(key)
        if isinstance(value, Mapping) and hint is not None and dataclasses.is_dataclass(hint):
            yield from _flatten(value, hint, f"{path}.")
        elif isinstance(value, Mapping) and key == "params" and cls is Scenario:
            for method, table in value.items():
                if not isinstance(table, Mapping):
                    raise ScenarioError(f"params.{method} = {table!r}: expected a table")
                for name, x in table.items():
                    yield f"params.{quote_key(str(method))}.{quote_key(str(name))}", x
                if not table:
                    yield f"params.{quote_key(str(method))}", {}
        elif isinstance(value, Mapping) and hint is SimulatorConfig:
            for name, x in value.items():
                yield f"{path}.{quote_key(str(name))}", x
        else:
            yield path, value
