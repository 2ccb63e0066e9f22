"""Every parameter outside the paper's admissible range is rejected with a message naming
it; in-range values are accepted. Also the per-joint broadcasting and overrides."""

import dataclasses
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from fara_drake.controllers import METHODS, get_method
from fara_drake.controllers.params import ParameterError, parse_override
from fara_drake.errors import InputError

RULED = [
    (name, f.name, f.metadata["rule"])
    for name, m in METHODS.items()
    for f in dataclasses.fields(m.params)
    if "rule" in f.metadata
]

# Relations between parameters, given as the in-range value a draw must respect.
RELATIONS = {
    ("A2", "theta1"): lambda p: (p.theta2, None),  # theta1 > theta2
    ("A2", "theta2"): lambda p: (None, p.theta1),
    ("A4", "C8"): lambda p: (2 * math.sqrt(p.C9), None),  # C8 >= 2 sqrt(C9)
    ("A4", "C9"): lambda p: (None, (p.C8 / 2) ** 2),  # the same, solved for C9
    ("A5", "P"): lambda p: (2 * p.j, None),  # P >= 2 j
    ("A5", "j"): lambda p: (None, p.P / 2),
    ("A5R", "P"): lambda p: (2 * p.j, None),  # A5R inherits A5's P >= 2 j
    ("A5R", "j"): lambda p: (None, p.P / 2),
}


def bounds(method, field_name, rule):
    low = rule.low if rule.low is not None else -1e6
    high = rule.high if rule.high is not None else 1e3
    relation = RELATIONS.get((method, field_name))
    if relation:
        r_low, r_high = relation(get_method(method).params())
        low = max(low, r_low) if r_low is not None else low
        high = min(high, r_high) if r_high is not None else high
    return low, high


@pytest.mark.parametrize("method, field_name, rule", RULED, ids=[f"{m}-{f}" for m, f, _ in RULED])
@settings(max_examples=25, deadline=None)
@given(fraction=st.floats(0.0, 1.0))
def test_in_range_values_are_accepted(method, field_name, rule, fraction):
    low, high = bounds(method, field_name, rule)
    value = low + (high - low) * (0.001 + 0.998 * fraction)
    params = get_method(method).params().with_overrides({field_name: value})
    assert getattr(params, field_name) == pytest.approx(value)


@pytest.mark.parametrize("method, field_name, rule", RULED, ids=[f"{m}-{f}" for m, f, _ in RULED])
@settings(max_examples=25, deadline=None)
@given(distance=st.floats(1e-6, 1e3), above=st.booleans())
def test_out_of_range_values_are_rejected_by_name(method, field_name, rule, distance, above):
    if above and rule.high is None or not above and rule.low is None:
        above = not above
    edge = rule.high if above else rule.low
    closed = rule.high_closed if above else rule.low_closed
    value = edge + distance if above else edge - distance
    params_cls = get_method(method).params
    symbol = params_cls.symbol(field_name)
    with pytest.raises(ParameterError, match=rf"{method}: parameter {symbol} = "):
        params_cls().with_overrides({field_name: value})
    if not closed:  # the open edge itself is out of range too
        with pytest.raises(ParameterError, match=rf"parameter {symbol} = .* out of range"):
            params_cls().with_overrides({field_name: edge})


@pytest.mark.parametrize(
    "method, overrides, message",
    [
        ("A2", {"theta1": 1.05}, "theta1 > theta2"),
        ("A4", {"C8": 4.0}, r"C8 >= 2 sqrt\(C9\)"),
        ("A5", {"P": 0.0015}, "P >= 2 j"),
        ("A5", {"Hbar": (0.4, -0.8, 0.2)}, r"Hbar = \(0.4, -0.8, 0.2\)"),
        ("A5", {"a": float("nan")}, "a = nan is not finite"),
        ("A5", {"a": "big"}, "a = 'big' is not a number"),
        ("A5", {"gamma": 1.0}, "unknown parameter 'gamma'"),
        ("A4", {"observer_scaling": "fast"}, "observer_scaling = 'fast'"),
    ],
)
def test_relations_and_bad_types(method, overrides, message):
    with pytest.raises(InputError, match=message):
        get_method(method).params().with_overrides(overrides)


def test_lambda_is_spelled_as_in_the_paper():
    params = get_method("A5").params().with_overrides({"lambda": 1.5})
    assert params.lambda_ == 1.5 and params.as_dict()["lambda"] == 1.5
    with pytest.raises(ParameterError, match="parameter lambda = 1"):
        params.with_overrides({"lambda": 1.0})


def test_per_joint_values_and_broadcasting():
    params = get_method("A1").params().with_overrides({"C0": (5.0, 6.0, 7.0)})
    np.testing.assert_array_equal(params.per_joint("C0", 3), [5, 6, 7])
    np.testing.assert_array_equal(params.per_joint("M0", 3), [10, 10, 10])
    with pytest.raises(ParameterError, match="C0 = .* has 3 values; the arm has 6 joints"):
        params.per_joint("C0", 6)


@pytest.mark.parametrize(
    "text, expected",
    [
        ("a=4", ("a", 4)),
        ("lambda=1.3", ("lambda", 1.3)),
        ("Hbar=0.5,0.9,0.3", ("Hbar", (0.5, 0.9, 0.3))),
        ("observer_scaling=as_printed", ("observer_scaling", "as_printed")),
    ],
)
def test_parse_override(text, expected):
    assert parse_override(text) == expected


@pytest.mark.parametrize("text", ["a", "=4", "a=", "Hbar=0.5,x"])
def test_parse_override_rejects_malformed_text(text):
    with pytest.raises(ParameterError, match="--param"):
        parse_override(text)


def test_a_value_containing_an_equals_sign_is_refused_by_name():
    """`--param a=4=5` splits at the first '=' only, so the check names a and its value."""
    name, value = parse_override("a=4=5")
    assert (name, value) == ("a", "4=5")
    with pytest.raises(ParameterError, match="A5: parameter a = '4=5' is not a number"):
        get_method("A5").params().with_overrides({name: value})


def test_rule_edges_open_and_closed():
    from fara_drake.controllers.params import Rule

    closed = Rule(low=0.0, high=1.0, low_closed=True, high_closed=True)
    assert closed.holds(0.0) and closed.holds(1.0) and not closed.holds(1.0 + 1e-12)
    assert not closed.holds(-1e-12) and closed.text("x") == "0 <= x <= 1"
    opened = Rule(low=0.0, high=1.0)
    assert not opened.holds(0.0) and not opened.holds(1.0) and opened.holds(0.5)
    assert opened.text("x") == "0 < x < 1" and Rule(high=2.0).text("y") == "y < 2"
    assert Rule(high=2.0, high_closed=True).text("y") == "y <= 2"
    assert Rule(low=1.0, low_closed=True).text("z") == "z >= 1"


# Issue 17: bad input is an InputError (the command line's exit 2), never a ValueError (which
# the command line reports as fara-drake's own bug, exit 4). One sample per controller, over
# the places a parameter is refused: a rule of params.py, a relation or a setting checked in
# check_relations (A2, A4, A5R; A4's two settings were ValueErrors before).
BAD_PARAMETERS = [
    ("A1", {"C0": -6.0}, r"A1: parameter C0 = -6 is out of range \(the paper requires C0 > 0\)"),
    ("A2", {"theta1": 1.05}, "theta1 > theta2"),
    ("A3", {"zeta": 1.0}, r"A3: parameter zeta = 1 is out of range \(.* 0 < zeta < 1\)"),
    ("A4", {"observer_max_substeps": 0}, "observer_max_substeps = 0 must be a whole number >= 1"),
    ("A4", {"observer_scaling": "fast"}, "observer_scaling = 'fast' must be one of"),
    ("A5", {"alpha": 2.0}, r"A5: parameter alpha = 2 is out of range \(.* 1 < alpha < 2\)"),
    ("A5R", {"tde_estimator": "median"}, "A5R: parameter tde_estimator = 'median' must be"),
    ("A5R", {"tde_filter_order": 5}, "tde_filter_order = 5 must be a whole number from 1 to 4"),
    ("CTC", {"ki": -1.0}, r"CTC: parameter ki = -1 is out of range \(.* ki >= 0\)"),
]


@pytest.mark.parametrize(
    "method, overrides, message",
    BAD_PARAMETERS,
    ids=[f"{m}-{next(iter(o))}" for m, o, _ in BAD_PARAMETERS],
)
def test_a_bad_parameter_is_an_input_error_not_a_value_error(method, overrides, message):
    with pytest.raises(InputError, match=message) as raised:
        get_method(method).params().with_overrides(overrides)
    assert isinstance(raised.value, ParameterError) and not isinstance(raised.value, ValueError)


def test_a_parameter_refused_when_the_controller_is_built_is_an_input_error():
    """A5's and A5R's j must be a whole number of control periods (eq 33's delay), checked
    only once the period is known; these were ValueErrors before."""
    from fara_drake.config.scenario import PAPER_CASES, apply_overrides
    from fara_drake.controllers import make_controller
    from fara_drake.controllers.a5r_robust import A5RController, A5RParams

    scenario = apply_overrides(PAPER_CASES["exponential"], {"control_period": 0.002})
    for method in ("A5", "A5R"):
        params = get_method(method).params()  # j = 1 ms: half a period of 2 ms
        with pytest.raises(ParameterError, match=rf"{method}: parameter j = 0.001 must be a wh"):
            make_controller(method, params, scenario=scenario)
    with pytest.raises(InputError, match="A5R: sensor_delay = -1 must be a whole number") as err:
        A5RController(A5RParams(), 3, 1e-3, sensor_delay=-1)
    assert not isinstance(err.value, ValueError)
