"""Scenario data: the typed, checked scenario (TOML or YAML), overrides by path, presets."""

from .presets import preset_overrides
from .scenario import PAPER_CASES, Scenario, apply_overrides, load_scenario, to_toml

__all__ = [
    "PAPER_CASES",
    "Scenario",
    "apply_overrides",
    "load_scenario",
    "to_toml",
    "preset_overrides",
]
