"""Scenario data: paper cases, TOML round trip, and clear errors for bad files."""

import pickle
import re

import pytest

from fara_drake.config.scenario import (
    PAPER_CASES,
    ScenarioError,
    apply_overrides,
    from_dict,
    load_scenario,
    shipped_scenarios,
    to_toml,
)
from fara_drake.errors import InputError


@pytest.mark.parametrize("name", list(PAPER_CASES))
def test_toml_round_trip(tmp_path, name):
    scenario = PAPER_CASES[name].replace(params={"A5": {"a": 4.0, "Hbar": [0.5, 0.9, 0.3]}})
    path = tmp_path / "case.toml"
    path.write_text(to_toml(scenario))
    loaded = load_scenario(path)
    assert loaded == scenario


def test_a_user_case_from_a_base(tmp_path):
    path = tmp_path / "mine.toml"
    path.write_text(
        'base = "sinusoidal"\nname = "mine"\nduration = 4.0\n'
        "q0 = [0.0, 0.1, -0.1]\n[disturbance]\nscale = 2.0\n"
    )
    s = load_scenario(path)
    assert (s.name, s.duration, s.q0, s.disturbance.scale) == ("mine", 4.0, (0.0, 0.1, -0.1), 2.0)
    assert s.reference == PAPER_CASES["sinusoidal"].reference


@pytest.mark.parametrize(
    "text, message",
    [
        ('base = "exponential"\ndurration = 3.0\n', "unknown field 'durration'"),
        ('base = "exponential"\nduration = "long"\n', "duration = 'long': expected a number"),
        ('base = "exponential"\nduration = -1.0\n', "duration = -1.0: must be a positive number"),
        (
            'base = "exponential"\n[friction]\nviscous = true\n',
            "friction.viscous = True: expected a number",
        ),
        ('base = "exponential"\n[reference]\nkind = "square"\n', "reference.kind = 'square'"),
        ('base = "exponential"\n[simulator]\nsteps = 3\n', "unknown field 'simulator.steps'"),
        ('base = "exponential"\nq0 = [0.0, 0.1]\n', "q0 has 2 values"),
        ('name = "x"\n', "missing field reference"),
        ('base = "exponential"\nduration = \n', "not valid TOML"),
    ],
)
def test_bad_toml_names_the_field(tmp_path, text, message):
    path = tmp_path / "bad.toml"
    path.write_text(text)
    with pytest.raises(
        ScenarioError, match=message.replace("(", r"\(").replace(".", r"\.").replace("[", r"\[")
    ):
        load_scenario(path)


def test_unknown_case_name():
    with pytest.raises(ScenarioError, match="not a paper case"):
        load_scenario("circular")


def test_from_dict_rejects_unknown_base():
    with pytest.raises(ScenarioError, match="base = 'nope'"):
        from_dict({"base": "nope"})


@pytest.mark.parametrize(
    "text, message",
    [
        ('base = "exponential"\n[params.a5]\na = 4.0\n', "params.a5: unknown method"),
        ('base = "exponential"\n[params.A9]\na = 4.0\n', "params.A9: unknown method"),
        ('base = "exponential"\n[params.A5]\nzz = 4.0\n', "A5: unknown parameter 'zz'"),
        ('base = "exponential"\n[params.A5]\nlambda = 0.5\n', "the paper requires lambda > 1"),
        (
            'base = "exponential"\n[simulator]\nintegration_scheme = "rk99"\n',
            "simulator.integration_scheme = 'rk99'",
        ),
        (
            'base = "exponential"\nmin_step_size = 0.01\n',
            "must not exceed simulator.max_step_size",
        ),
        (
            'base = "exponential"\n[simulator]\nuse_error_control = true\naccuracy = 1e-300\n',
            "simulator.accuracy = 1e-300",
        ),
        ('base = "exponential"\n[arm]\nbase_link = "nope"\n', None),  # checked when built
    ],
)
def test_every_table_is_checked_at_load(tmp_path, text, message):
    path = tmp_path / "bad.toml"
    path.write_text(text)
    if message is None:
        from fara_drake.sim.diagram import build_diagram

        with pytest.raises(ScenarioError, match="arm.base_link = 'nope'"):
            build_diagram(load_scenario(path), "A5")
        return
    with pytest.raises(ScenarioError, match=re.escape(message)):
        load_scenario(path)


def test_yaml_and_toml_load_the_same_scenario(tmp_path):
    (tmp_path / "a.toml").write_text(
        'base = "sinusoidal"\nduration = 4.0\n'
        "[params.A5]\nHbar = [0.5, 0.9, 0.3]\n"
        "[simulator]\nmax_step_size = 1e-4\n"
    )
    (tmp_path / "a.yaml").write_text(
        "base: sinusoidal\nduration: 4.0\n"
        "params: {A5: {Hbar: [0.5, 0.9, 0.3]}}\n"
        "simulator: {max_step_size: 1.0e-4}\n"
    )
    toml, yaml = load_scenario(tmp_path / "a.toml"), load_scenario(tmp_path / "a.yaml")
    assert toml == yaml and toml.simulator.max_step_size == 1e-4
    assert toml.params["A5"].Hbar == (0.5, 0.9, 0.3) and toml.params["A5"].a == 6.0


def test_overrides_reach_every_kind_of_field():
    base = PAPER_CASES["sinusoidal"]
    s = apply_overrides(
        base,
        {
            "duration": 4,
            "q0[1]": 0.05,
            "perturbations.torque_limit": [60, 120, 60],
            "simulator.max_step_size": 1e-4,
            "disturbance.amplitudes[2][1]": 0.25,
            "params.A5.a": 4,
            "params.A5.Hbar[2]": 0.3,
            'params."A4".C9': 5.5,
            "params.A1.M0[0]": 12,
            "initial_error[0]": 0.1,
        },
    )
    assert (s.duration, s.q0[1], s.perturbations.torque_limit) == (4.0, 0.05, (60.0, 120.0, 60.0))
    assert s.simulator.max_step_size == 1e-4 and base.simulator.max_step_size == 2.5e-4
    assert s.disturbance.amplitudes[2] == (0.5, 0.25)
    assert (s.params["A5"].a, s.params["A5"].Hbar) == (4.0, (0.4, 0.8, 0.3))
    assert s.params["A4"].C9 == 5.5 and s.params["A1"].M0 == (12.0, 10.0, 10.0)
    # initial_error[0]: q0[0] = q_d(0)[0] - 0.1, with q_d(0) = offset + A sin(0) = 0.
    assert s.q0[0] == pytest.approx(0.0 - 0.1)
    assert base.params == {}  # the original is untouched


@pytest.mark.parametrize(
    "path, value, message",
    [
        ("durration", 1.0, "unknown field 'durration'"),
        ("perturbations.noise", 1.0, "unknown field 'perturbations.noise'"),
        ("q0[3]", 1.0, "q0 has 3 elements"),
        ("q0[0]", "x", "q0[0] = 'x': expected a number"),
        ("q0", [0.0, 1.0], "q0 has 2 values"),
        ("duration[1]", 1.0, "duration has no fields or elements"),
        ("params.A5.zz", 1.0, "A5: unknown parameter 'zz'"),
        ("params.A5.Hbar[7]", 1.0, "params.A5.Hbar has 3 values"),
        ("params.nope.a", 1.0, "params.nope: unknown method"),
        ("simulator.speed", 1.0, "unknown field 'simulator.speed'"),
        ("initial_error[5]", 0.1, "initial_error[5]: the scenario has 3 joints"),
        ("q0[x]", 1.0, "expected [index] with a whole number"),
        ("duration", float("nan"), "duration = nan: must be finite"),
    ],
)
def test_a_bad_override_names_its_path(path, value, message):
    with pytest.raises(InputError, match=re.escape(message)):
        apply_overrides(PAPER_CASES["sinusoidal"], {path: value})


def test_scenarios_pickle_and_compare_by_value():
    s = apply_overrides(
        PAPER_CASES["exponential"],
        {"simulator.integration_scheme": "runge_kutta5", "params.A5.a": 4.0},
    )
    again = pickle.loads(pickle.dumps(s))
    assert again == s and again != PAPER_CASES["exponential"]
    assert again.simulator.integration_scheme == "runge_kutta5"


def test_shipped_scenarios_load_by_name():
    assert "fara_at2_6dof" in shipped_scenarios()
    assert load_scenario("fara_at2_6dof").num_joints == 6
