"""One typed loader for the scenario and every spec (issue 17): the scenario's schema is read
by config.spec in its own style, overrides convert through the same function, and the rules
the two share (numbers beyond their field, YAML's null, keys that are not names) hold in
both."""

from __future__ import annotations

import pytest

from fara_drake.cli.main import main
from fara_drake.config.scenario import PAPER_CASES, apply_overrides, from_dict, load_scenario
from fara_drake.config.schema import SCENARIO, PerturbationSpec, Scenario
from fara_drake.config.spec import MAX_WHOLE, convert, load
from fara_drake.errors import InputError, ScenarioError
from fara_drake.studies.sweep_spec import SweepFile

PERTURBATION_FIELDS = "noise_q, noise_v, payload, seed, tde_delay, torque_limit"


def refused(fn, *args, error=InputError, **kwargs) -> str:
    with pytest.raises(error) as err:
        fn(*args, **kwargs)
    text = str(err.value)
    assert "\n" not in text, text
    return text


def test_one_schema_read_in_two_styles_differs_only_in_words_and_whole_numbers():
    """PerturbationSpec (a scenario table) read by the spec files' style and the scenario's."""
    as_spec = refused(load, PerturbationSpec, {"foo": 1}, "p.toml", ScenarioError, "perturbations")
    assert as_spec == (
        f"p.toml: perturbations: unknown field 'foo' (known of [perturbations]: "
        f"{PERTURBATION_FIELDS})"
    )
    as_scenario = refused(
        load, PerturbationSpec, {"foo": 1}, "", ScenarioError, "perturbations", style=SCENARIO
    )
    assert as_scenario == f"unknown field 'perturbations.foo' (known: {PERTURBATION_FIELDS})"
    # A whole number written 2.0: the scenario takes it as 2, a spec refuses it.
    seed = load(PerturbationSpec, {"seed": 2.0}, "", ScenarioError, style=SCENARIO).seed
    assert seed == 2 and type(seed) is int
    assert refused(load, PerturbationSpec, {"seed": 2.0}, "p.toml", ScenarioError) == (
        "p.toml: seed = 2.0: expected a whole number"
    )
    # In the scenario's style a value is shown whole; in a spec's, cut at 200 characters.
    long = "x" * 300
    assert refused(convert, long, float, "duration", ScenarioError, SCENARIO) == (
        f"duration = {long!r}: expected a number"
    )
    assert refused(convert, long, float, "duration", ScenarioError, source="s.toml") == (
        f"s.toml: duration = {long!r:.200}...: expected a number"
    )


def test_the_scenario_and_its_overrides_go_through_the_spec_loader():
    data = {"name": "x", "reference": PAPER_CASES["sinusoidal"].reference, "q0": [0, 0, 0]}
    data["perturbations"] = {"seed": 4.0}
    direct = load(Scenario, data, "", ScenarioError, style=SCENARIO)
    assert direct == from_dict(data) and direct.perturbations.seed == 4
    assert direct.q0 == (0.0, 0.0, 0.0) and all(type(x) is float for x in direct.q0)
    # An override is one value converted the same way (a whole number written 3.0).
    changed = apply_overrides(direct, {"perturbations.seed": 3.0, "duration": 2})
    assert changed.perturbations.seed == 3 and type(changed.duration) is float
    assert refused(from_dict, {"name": "x"}) == "scenario: missing field reference"
    assert refused(apply_overrides, direct, {"q0[1]": True}) == ("q0[1] = True: expected a number")


def test_simulator_fields_are_read_in_the_order_written_and_an_override_keeps_the_rest():
    base = PAPER_CASES["exponential"]
    known = (
        "accuracy, integration_scheme, max_step_size, publish_every_time_step, start_time, "
        "target_realtime_rate, use_error_control"
    )
    assert refused(from_dict, {"base": "exponential", "simulator": {"foo": 1}}) == (
        f"scenario: unknown field 'simulator.foo' (known: {known})"
    )
    first_bad = {"max_step_size": "a", "foo": 1}
    assert refused(from_dict, {"base": "exponential", "simulator": first_bad}) == (
        "scenario: simulator.max_step_size = 'a': expected a number"
    )
    s = apply_overrides(base, {"simulator.max_step_size": 1e-4})
    assert s.simulator.max_step_size == 1e-4
    assert s.simulator.integration_scheme == base.simulator.integration_scheme == "runge_kutta3"
    assert s.simulator.accuracy == base.simulator.accuracy == 1e-8
    assert base.simulator.max_step_size == 2.5e-4  # the original is untouched


@pytest.mark.parametrize(
    "value, hint, message",
    [
        # 10^400 has 401 digits; 2^63 = 9223372036854775808 has 19.
        (10**400, float, "x = a 401-digit number: too large for a float (at most about 1.8e308)"),
        (
            2**63,
            int,
            "x = a 19-digit number: too large for a whole number field "
            "(at most 9223372036854775807)",
        ),
        # 1e300 is whole: as an int it has 301 digits.
        (1e300, int, "x = a 301-digit number: too large for a whole number field"),
        (float("nan"), int, "x = nan: must be finite"),
        (2.5, int, "x = 2.5: expected a whole number"),
    ],
)
def test_numbers_beyond_their_field_are_refused_by_their_digit_count(value, hint, message):
    assert refused(convert, value, hint, "x", ScenarioError, SCENARIO).startswith(message)


def test_the_largest_numbers_a_field_holds_are_taken():
    assert convert(MAX_WHOLE - 1, int, "x", ScenarioError, SCENARIO) == 2**63 - 1
    assert convert(2**63, float, "x", ScenarioError) == 2.0**63
    assert convert(10**308, float, "x", ScenarioError) == 1e308


def test_a_yaml_spec_with_a_400_digit_number_exits_2_naming_it(tmp_path, capsys):
    """YAML has no integer limit; this was an OverflowError (exit 4) before."""
    spec = tmp_path / "spec.yaml"
    spec.write_text(f"base: sinusoidal\nmethods: [A5]\nduration: {'9' * 400}\n")
    assert main(["sweep", str(spec), "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err
    assert err == (
        f"fara-drake: error: {spec}: duration = a 400-digit number: too large for a float "
        f"(at most about 1.8e308)\n"
    )
    assert not (tmp_path / "o").exists()


def test_a_yaml_scenario_with_a_key_that_is_no_name_is_refused_by_it(tmp_path):
    """YAML keys may be numbers; this was a TypeError or an AttributeError (exit 4) before."""
    known = "(known: base_link, hold, inertia_scale, joints, mass_scale, packages,"
    whole = tmp_path / "whole.yaml"
    whole.write_text(
        "name: x\nq0: [0, 0, 0]\narm: {1: 2}\n"
        "reference: {kind: sinusoidal, offset: [0, 0, 0], amplitude: [1, 1, 1]}\n"
    )
    assert refused(load_scenario, whole, error=ScenarioError).startswith(
        f"{whole}: unknown field 'arm.1' {known}"
    )
    changes = tmp_path / "changes.yaml"  # from a base: read as overrides, named as such
    changes.write_text("base: exponential\narm: {1: 2}\n")
    assert refused(load_scenario, changes, error=ScenarioError).startswith(
        f"{changes}: override 'arm.\"1\"': unknown field 'arm.1' {known}"
    )


def test_null_for_a_field_whose_default_is_none_is_the_field_left_out():
    """SweepFile's name has a rule; a YAML null skipped it (an AttributeError before)."""
    assert load(SweepFile, {"name": None}, "s.yaml", InputError).name is None
    assert refused(load, SweepFile, {"name": ""}, "s.yaml", InputError) == (
        "s.yaml: name = '': expected a non-empty string"
    )


def test_one_joints_friction_is_overridden_by_its_element():
    """friction.viscous[1] on the paper's 2 qdot (one value for all joints): the other joints
    keep 2.0 (a TypeError, exit 4, before); a list of another length is named."""
    base = PAPER_CASES["sinusoidal"]
    assert apply_overrides(base, {"friction.viscous[1]": 3.0}).friction.viscous == (2.0, 3.0, 2.0)
    assert apply_overrides(base, {"friction.coulomb[0]": 0.0}).friction.coulomb == (
        0.0,
        0.01,
        0.01,
    )
    two = apply_overrides(base, {"friction.viscous": [1.0, 2.0]})
    assert refused(apply_overrides, two, {"friction.viscous[0]": 3.0}) == (
        "friction.viscous has 2 values; the arm has 3 joints (give 1 or 3)"
    )
    assert refused(apply_overrides, base, {"friction.coulomb_width[0]": 3.0}) == (
        "override 'friction.coulomb_width[0]': friction.coulomb_width has no fields or elements"
    )


def test_a_yaml_key_given_twice_is_refused_at_any_depth_and_an_alias_is_no_repeat(tmp_path):
    """Probe A5: a YAML loader keeps a repeated key's last value silently (TOML refuses)."""
    from fara_drake.config.documents import read_table_file

    path = tmp_path / "d.yaml"
    nested = "a:\n  - b: 1\n  - c:\n      d: [1, 2]\n      e: 3\n      d: [3]\n"
    path.write_text(nested)
    assert refused(read_table_file, path) == (
        f"{path}: line 6: key 'd' is given twice (first on line 4); give each key once"
    )
    shared = "x: &s {p: 1, q: 2}\ny: *s\nz: [*s, *s]\nw: {p: 1}\n"  # same keys, other maps
    path.write_text(shared)
    assert read_table_file(path) == {
        "x": {"p": 1, "q": 2},
        "y": {"p": 1, "q": 2},
        "z": [{"p": 1, "q": 2}] * 2,
        "w": {"p": 1},
    }
