"""A calibrated model: the file `fara-drake calibrate` writes (DIR/calibrated.toml) and
`fara-drake reproduce --model` reads (ModelFile; docs/specs.md, "Calibrated model"). The
shipped one, `calibrated`, is scenarios/calibrate/calibrated.toml (docs/calibrate/)."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

from ...config.documents import read_table_file
from ...config.scenario import Scenario, apply_overrides, toml_value
from ...config.spec import entry, load
from ...errors import InputError
from ...resources import scenarios_dir
from .spec import CalibrateError, check_path, overrides

SHIPPED = {"calibrated": "calibrate/calibrated.toml"}
REPRESENTATIVE = "representative"


@dataclass(frozen=True, kw_only=True)
class ModelFile:
    """A calibrated model file: the identified values as `apply_overrides` paths, with how
    they were found (shown by reproduce's report)."""

    calibration: dict[str, Any] = entry(
        {}, doc="how the values were identified (spec, targets, trials, ...)"
    )
    overrides: dict[str, Any] = entry(
        doc='`"path" = value`: the identified values and the fixed settings',
        hint='e.g. [overrides] "perturbations.torque_limit[2]" = 97.5',
    )
    spread: dict[str, tuple[float, float]] = entry(
        {}, doc='`"path" = [low, high]`: each fitted value\'s spread'
    )
    status: dict[str, str] = entry(
        {}, doc='`"path" = ...`: identified, bounded below, bounded above or not identified'
    )


@dataclass(frozen=True)
class CalibratedModel:
    name: str  # as given: a shipped name or a path
    path: str
    values: dict  # path -> value
    spread: dict  # path -> (low, high), the fitted values only
    status: dict  # path -> what the spread says
    info: dict  # the [calibration] table

    def apply(self, scenario: Scenario) -> Scenario:
        return apply_overrides(scenario, overrides(scenario, self.values))


def model_path(name: str) -> Path:
    if name in SHIPPED:
        return scenarios_dir() / SHIPPED[name]
    return Path(name)


def load_model(name: str, cases=()) -> CalibratedModel:
    """The calibrated model `name` (a shipped one or a file), checked on every scenario of
    `cases`; raises CalibrateError naming the file and the field."""
    path = model_path(name)
    if not path.is_file():
        raise CalibrateError(
            f"--model {name!r}: not {', '.join([REPRESENTATIVE, *SHIPPED])} and no such file"
        )
    where = f"--model {name!r}: {path}"
    table = load(ModelFile, read_table_file(path, CalibrateError), where, CalibrateError)
    for key in table.overrides:
        check_path(key, f"--model {name!r}: overrides.{key!r}", "a fixed setting")
    model = CalibratedModel(
        name,
        str(path),
        dict(table.overrides),
        dict(table.spread),
        dict(table.status),
        dict(table.calibration),
    )
    for scenario in cases:
        try:
            model.apply(scenario)
        except InputError as err:
            raise CalibrateError(f"--model {name!r}: on {scenario.name}: {err}") from None
    return model


def model_toml(info: dict, values: dict, spread: dict, status: dict, comment: str) -> str:
    """The file's text; `comment` heads it."""
    lines = [f"# {line}" if line else "#" for line in comment.splitlines()]
    for name, table in (
        ("calibration", info),
        ("overrides", values),
        ("spread", spread),
        ("status", status),
    ):
        lines += ["", f"[{name}]"]
        lines += [
            f"{toml_value(k) if name != 'calibration' else k} = {toml_value(_plain(v))}"
            for k, v in table.items()
        ]
    return "\n".join(lines) + "\n"


def _plain(value):
    if isinstance(value, (list, tuple)):
        return [_plain(v) for v in value]
    if hasattr(value, "item"):  # a numpy number
        return value.item()
    return value
