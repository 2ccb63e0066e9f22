"""Scenario data: the typed, checked scenario (TOML or YAML), overrides by path, presets; the
typed loader of every other spec file (config.spec) and the one TOML/YAML reader
(config.documents)."""

from .documents import read_table_file
from .presets import preset_overrides
from .scenario import PAPER_CASES, Scenario, apply_overrides, load_scenario, to_toml

__all__ = [
    "PAPER_CASES",
    "Scenario",
    "apply_overrides",
    "load_scenario",
    "read_table_file",
    "to_toml",
    "preset_overrides",
]
