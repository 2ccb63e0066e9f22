"""Presets: sets of [perturbations], [actuators] and [sensors] values applied on top of a
scenario (`fara-drake run --case sinusoidal --preset realistic`), shipped as
scenarios/<name>.toml. models/README.md derives every number of the realistic preset;
`arm_loads` computes the loads it starts from."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from ..errors import InputError, ScenarioError
from ..resources import scenarios_dir
from .documents import read_table_file
from .overrides import apply_overrides
from .spec import entry, load

PRESETS = ("realistic",)


class PresetError(ScenarioError):
    """A bad preset name or file; the message names it."""


@dataclass(frozen=True)
class PresetFile:
    """A preset (scenarios/NAME.toml): tables of scenario fields applied on top of a
    scenario, each as the override paths `TABLE.FIELD`; the fields it does not name keep
    the scenario's values."""

    perturbations: dict[str, Any] = entry({}, doc="fields of the scenario's `[perturbations]`")
    actuators: dict[str, Any] = entry({}, doc="fields of the scenario's `[actuators]`")
    sensors: dict[str, Any] = entry({}, doc="fields of the scenario's `[sensors]`")


def load_preset(name: str) -> dict:
    """The preset's tables as plain data ({"actuators": {...}, ...}): the tables the file
    has, each checked to be a table (PresetFile)."""
    if name not in PRESETS:
        raise PresetError(f"preset = {name!r}: must be one of {', '.join(PRESETS)}")
    path = scenarios_dir() / f"{name}.toml"
    data = read_table_file(path, PresetError)
    load(PresetFile, data, str(path), PresetError)
    return data


def preset_overrides(name: str) -> dict:
    """The preset as override paths of `scenario.apply_overrides` ({"actuators.lag": ...});
    the fields it does not name keep the scenario's values."""
    return {
        f"{table}.{key}": value
        for table, values in load_preset(name).items()
        for key, value in values.items()
    }


def with_preset(scenarios: tuple, name, source: str, error) -> tuple:
    """`scenarios` with the preset `name` applied (its fields win over the scenarios'); a
    bad name or a preset that does not fit a scenario raises `error` naming the field."""
    try:
        overrides = preset_overrides(name)
    except PresetError as err:
        raise error(f"{source}: {err}") from None
    try:
        return tuple(apply_overrides(s, overrides) for s in scenarios)
    except InputError as err:
        raise error(f"{source}: preset = {name!r} does not fit a scenario: {err}") from None


@dataclass(frozen=True)
class ArmLoads:
    """Per-joint torques (N m) the arm needs: gravity at its worst configuration inside
    the joint limits (and where), and the largest non-gravity part of the inverse
    dynamics tau = H qddot_d + V qdot_d + g + f(qdot_d) - d(t) along the given runs."""

    gravity: np.ndarray
    gravity_at: list
    dynamic: np.ndarray

    @property
    def total(self) -> np.ndarray:
        return self.gravity + self.dynamic


def arm_loads(scenarios, grid_step: float = np.deg2rad(1.0)) -> ArmLoads:
    """ArmLoads of the arm of `scenarios` (all on one arm), gravity searched on a grid of
    `grid_step` over every joint's limits except the first (a vertical axis), dynamics
    sampled every control period of each scenario's reference."""
    from ..plant.model import make_plant

    plant = make_plant(scenarios[0].arm)
    context = plant.CreateDefaultContext()
    n = plant.num_positions()
    if n > 4:
        raise ScenarioError(
            f"arm_loads searches a grid over every joint; the arm has {n} joints (at most 4)"
        )
    low, high = plant.GetPositionLowerLimits(), plant.GetPositionUpperLimits()
    axes = [np.array([0.0])] + [np.arange(low[i], high[i] + 1e-12, grid_step) for i in range(1, n)]
    gravity, where = np.zeros(n), [None] * n
    for q in np.stack(np.meshgrid(*axes, indexing="ij"), -1).reshape(-1, n):
        plant.SetPositions(context, q)
        g = np.abs(plant.CalcGravityGeneralizedForces(context))
        for i in np.flatnonzero(g > gravity):
            gravity[i], where[i] = g[i], q.copy()
    dynamic = np.zeros(n)
    for scenario in scenarios:
        period = scenario.control_period
        for t in np.arange(0.0, scenario.duration + 0.5 * period, period):
            q, v, a = scenario.reference.evaluate(t)
            plant.SetPositions(context, q)
            plant.SetVelocities(context, v)
            tau = (
                plant.CalcMassMatrix(context) @ a
                + plant.CalcBiasTerm(context)
                + scenario.friction.value(v)
                - scenario.disturbance.value(t)
            )
            dynamic = np.maximum(dynamic, np.abs(tau))
    return ArmLoads(gravity, where, dynamic)


def check_preset_size(name: str, overrides: dict, n: int) -> None:
    """A preset's per-joint lists are the three-joint FARA AT2's: on an arm of another joint
    count, a list the command line did not replace is refused naming its field."""
    for path, value in preset_overrides(name).items():
        if isinstance(value, list) and len(value) not in (1, n) and overrides.get(path) == value:
            raise PresetError(
                f"--preset {name}: {path} = {value} is the three-joint FARA "
                f"AT2's; this arm has {n} joints: give its own (--set "
                f"{path}=[...] or its flag), or leave the preset out"
            )
