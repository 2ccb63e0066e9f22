"""A5R takes a scenario's [params.A5] values unless its own [params.A5R] table sets them
(issue 19, item 5): on the shipped six-joint scenario A5R runs with A5's six Hbar values."""

from __future__ import annotations

import json
import subprocess
import sys
import tomllib
from pathlib import Path

import numpy as np
import pytest

from fara_drake.config.scenario import apply_overrides, from_dict, load_scenario, to_toml
from fara_drake.errors import InputError
from fara_drake.sim.simulation import resolve_params, simulate

ROOT = Path(__file__).resolve().parents[2]
SIX_JOINT = ROOT / "scenarios" / "fara_at2_6dof.toml"
SIX_HBAR = (0.4, 0.8, 0.2, 0.04, 0.03, 0.02)  # the file's [params.A5] Hbar


def test_a5r_on_the_six_joint_scenario_takes_a5s_hbar():
    scenario = load_scenario(SIX_JOINT)
    assert "A5R" not in scenario.params
    assert scenario.params["A5"].Hbar == SIX_HBAR
    params = resolve_params(scenario, "A5R")
    assert params.Hbar == SIX_HBAR
    assert params.method == "A5R" and params.anti_windup == 1  # A5R's own defaults stay


def test_a5r_runs_the_six_joint_scenario_from_the_command_line(tmp_path):
    """Before, this exited 2 ("Hbar has 3 values; the arm has 6 joints")."""
    out = tmp_path / "run"
    done = subprocess.run(
        [
            sys.executable,
            "-m",
            "fara_drake.cli",
            "run",
            "--case",
            str(SIX_JOINT),
            "--controller",
            "A5R",
            "--duration",
            "2",
            "--out",
            str(out),
            "--no-figure",
        ],
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert done.returncode == 0, done.stderr
    record = json.loads((out / "metrics.json").read_text())
    assert record["params"]["Hbar"] == list(SIX_HBAR)
    assert len(record["rmse"]) == 6
    assert max(record["rmse"]) < 1e-3  # it tracks (measured: 1.9e-4 rad at worst, joint 6)


def test_a5r_with_a5s_hbar_computes_a5s_first_torque():
    """With its additions off, A5R is A5 (a5r_robust's docstring); so with A5's table
    inherited, the first torques agree: the inherited Hbar is the one the law uses."""
    scenario = load_scenario(SIX_JOINT).replace(duration=0.005)
    off = {
        "anti_windup": 0,
        "tde_filter": 0.0,
        "velocity_filter": 0.0,
        "bumpless_start": 0,
        "delay_compensation": 0,
    }
    a5r = simulate(scenario, "A5R", resolve_params(scenario, "A5R", off))
    a5 = simulate(scenario, "A5")
    np.testing.assert_array_equal(a5r.tau, a5.tau)


def scenario_with(tables: dict):
    return from_dict({"base": "sinusoidal", "params": tables})


def test_a5rs_own_table_wins_where_it_sets_a_parameter():
    s = scenario_with({"A5": {"a": 4.0, "Hbar": [0.5, 0.9, 0.25]}, "A5R": {"a": 5.0}})
    p = s.params_for("A5R")
    assert (p.a, p.Hbar) == (5.0, (0.5, 0.9, 0.25))
    assert s.params_for("A5").a == 4.0


def test_a5rs_own_value_wins_even_when_it_is_the_default():
    """Set explicitly to Table 1's Hbar, A5R keeps it: a table that names a parameter
    sets it, whatever its value; and a written file keeps that."""
    s = scenario_with({"A5": {"Hbar": [0.5, 0.9, 0.25]}, "A5R": {"Hbar": [0.4, 0.8, 0.2]}})
    assert s.params_for("A5R").Hbar == (0.4, 0.8, 0.2)
    again = from_dict(tomllib.loads(to_toml(s)))
    assert again.params_for("A5R").Hbar == (0.4, 0.8, 0.2)
    assert again.params_for("A5").Hbar == (0.5, 0.9, 0.25)


def test_a5s_tde_torque_is_not_inherited():
    """A5R refuses tde_torque = "applied" (it has anti_windup); A5's setting stays A5's."""
    s = scenario_with({"A5": {"tde_torque": "applied", "a": 4.0}})
    p = s.params_for("A5R")
    assert (p.tde_torque, p.a) == ("commanded", 4.0)
    with pytest.raises(InputError, match="A5R: parameter tde_torque = 'applied'"):
        scenario_with({"A5R": {"tde_torque": "applied"}})


def test_an_element_of_a5rs_hbar_changes_the_inherited_vector():
    s = apply_overrides(load_scenario(SIX_JOINT), {"params.A5R.Hbar[5]": 0.01})
    assert s.params_for("A5R").Hbar == SIX_HBAR[:5] + (0.01,)
    assert s.params_for("A5").Hbar == SIX_HBAR


def test_without_an_a5_table_a5r_runs_its_defaults():
    s = scenario_with({"A5R": {"anti_windup": 0}})
    p = s.params_for("A5R")
    assert (p.Hbar, p.anti_windup, p.a) == ((0.4, 0.8, 0.2), 0, 6.0)
    assert scenario_with({}).params_for("A5R") == type(p)()
