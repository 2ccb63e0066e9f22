"""A calibrated model: the file `fara-drake calibrate` writes (DIR/calibrated.toml) and
`fara-drake reproduce --model` reads.

    [calibration]            # how the values were identified (shown by reproduce's report)
    spec = "paper"
    ...
    [overrides]              # the identified values and the fixed settings, as
    "perturbations.torque_limit[2]" = 97.5        # apply_overrides paths
    "params.A5.tde_torque" = "applied"
    [spread]                 # each fitted value's spread, [low, high]
    "perturbations.torque_limit[2]" = [91.0, 104.0]
    [status]                 # identified | bounded below | bounded above | not identified
    "perturbations.torque_limit[2]" = "identified"

The shipped one, `calibrated`, is scenarios/calibrate/calibrated.toml (docs/calibrate/)."""

from __future__ import annotations

import tomllib
from dataclasses import dataclass
from pathlib import Path

from ...config.scenario import Scenario, apply_overrides, toml_value
from ...errors import InputError
from ...resources import scenarios_dir
from .spec import CalibrateError, check_path, overrides

SHIPPED = {"calibrated": "calibrate/calibrated.toml"}
REPRESENTATIVE = "representative"
SECTIONS = {"calibration", "overrides", "spread", "status"}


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
    try:
        data = tomllib.loads(path.read_text())
    except (OSError, UnicodeDecodeError) as err:
        raise CalibrateError(f"--model {name!r}: cannot be read ({err})") from None
    except tomllib.TOMLDecodeError as err:
        raise CalibrateError(f"--model {name!r}: {path} is not valid TOML ({err})") from None
    unknown = sorted(set(data) - SECTIONS)
    if unknown or not isinstance(data.get("overrides"), dict):
        raise CalibrateError(
            f"--model {name!r}: {path} is not a calibrated model (expected "
            f"tables {', '.join(sorted(SECTIONS))}, with [overrides])"
        )
    values = data["overrides"]
    for key in values:
        check_path(key, f"--model {name!r}: overrides.{key!r}", "a fixed setting")
    model = CalibratedModel(
        name,
        str(path),
        dict(values),
        {k: tuple(v) for k, v in data.get("spread", {}).items()},
        dict(data.get("status", {})),
        dict(data.get("calibration", {})),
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
