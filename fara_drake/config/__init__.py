"""Scenario data: the typed, checked scenario (TOML or YAML), overrides by path, presets."""
