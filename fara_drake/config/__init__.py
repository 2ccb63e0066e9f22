"""Scenario data: the typed, checked scenario (TOML or YAML), overrides by path, presets."""

from .scenario import PAPER_CASES, Scenario, apply_overrides, load_scenario, to_toml
from .presets import preset_overrides

__all__ = ["PAPER_CASES", "Scenario", "apply_overrides", "load_scenario", "to_toml",
           "preset_overrides"]
