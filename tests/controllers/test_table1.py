"""Table 1 and the admissible ranges, transcribed from the paper (section 4.2, below each
method's equations; A5 below eqs (24), (34) and (38) and in Remark 5), checked against the
parameter classes from the outside: defaults compared with the printed values, and a value
just inside and just outside every printed bound tried on the class (no rule is read
back from the code)."""

import math

import pytest

from fara_drake.controllers import get_method
from fara_drake.controllers.params import ParameterError

# (low, low closed, high, high closed); None = unbounded.
POS = (0.0, False, None, False)  # "positive", "> 0"
UNIT = (0.0, False, 1.0, False)  # "0 < x < 1"
ABOVE_ONE = (1.0, False, None, False)  # "> 1"
AT_LEAST_ONE = (1.0, True, None, False)  # ">= 1"

# method -> paper symbol -> (Table 1 value, range as printed, where it is printed)
TABLE1 = {
    "A1": {
        "C0": (6.0, POS, "positive diagonal, below (46)"),
        "M0": (10.0, POS, "positive diagonal, below (46)"),
        "M1": (6.0, POS, "positive diagonal, below (46)"),
    },
    "A2": {
        "C1": (6.0, POS, "not printed; a surface gain, taken > 0"),
        "C2": (0.8, POS, "not printed; divides phi2, taken > 0"),
        "theta1": (1.1, None, "theta1 > theta2, below (48): a relation only"),
        "theta2": (1.08, (1.0, False, 2.0, False), "1 < theta2 < 2, below (48)"),
        "M0": (10.0, POS, "as in A1"),
        "M1": (6.0, POS, "as in A1"),
    },
    "A3": {
        "C3": (6.0, POS, "C3, C4 > 0"),
        "C4": (6.0, POS, "C3, C4 > 0"),
        "theta3": (0.8, UNIT, "0 < theta3 < 1"),
        "theta4": (1.1, ABOVE_ONE, "theta4 > 1"),
        "zeta": (0.002, UNIT, "0 < zeta < 1"),
        "M0": (10.0, POS, "as in A1"),
        "M2": (6.0, POS, "positive diagonal"),
        "chi2": (1.1, ABOVE_ONE, "chi2 > 1"),
    },
    "A4": {
        "C5": (6.0, POS, "C5, C6, C7 > 0"),
        "C6": (6.0, POS, "C5, C6, C7 > 0"),
        "C7": (6.0, POS, "C5, C6, C7 > 0"),
        "theta5": (1.1, ABOVE_ONE, "theta5 > 1"),
        "theta7": (0.8, (0.5, False, 1.0, False), "0.5 < theta7 < 1"),
        "l": (0.002, UNIT, "0 < l < 1"),
        "M3": (0.05, POS, "positive diagonal"),
        "M4": (3.0, POS, "positive diagonal"),
        "M5": (3.0, POS, "positive diagonal"),
        "M6": (3.0, POS, "positive diagonal"),
        "chi4": (1.1, ABOVE_ONE, "chi4 > 1"),
        "chi6": (0.8, UNIT, "0 < chi6 < 1"),
        "C8": (2.0 * math.sqrt(6.0), POS, "C8 > 0, C8 >= 2 sqrt(C9), below (52)"),
        "C9": (5.0, POS, "C9 > 0"),
        # printed 0 < theta8 < 1; taken 0.5 < theta8 < 1 (paper-notes reading 14), below
        "theta8": (0.8, UNIT, "0 < theta8 < 1"),
        "theta9": (1.2, (1.0, False, 1.5, False), "1 < theta9 < 1.5"),
        "o": (0.01, UNIT, "0 < o < 1"),
    },
    "A5": {
        "a": (6.0, POS, "a > 0, below (24)"),
        "vartheta": (0.5, UNIT, "0 < vartheta < 1, below (24)"),
        # Table 1 prints "zeta_i = 6": the varsigma of eq (24) (paper-notes reading 3)
        "varsigma": (6.0, AT_LEAST_ONE, "varsigma >= 1, below (24)"),
        "alpha": (1.25, (1.0, False, 2.0, False), "1 < alpha < 2, below (24)"),
        "phi_bar": (0.01, POS, "phi_bar > 0, Remark 5"),
        "b": (6.0, POS, "b > 0, below (38)"),
        "mu": (0.5, UNIT, "0 < mu < 1, below (38)"),
        "epsilon": (6.0, AT_LEAST_ONE, "epsilon >= 1, below (38)"),
        "lambda": (1.25, ABOVE_ONE, "lambda > 1, below (38)"),
        # Table 1 prints "H_hat": the Hbar of eq (2), positive definite diagonal (reading 4)
        "Hbar": ((0.4, 0.8, 0.2), POS, "positive definite diagonal, below (2)"),
        "j": (0.001, POS, "a time delay, below (33)"),
        "P": (0.002, POS, "P >= 2j, below (34)"),
    },
}

# The project's documented departures from a printed range (docs/paper-notes.md).
TAKEN = {("A4", "theta8"): (0.5, False, 1.0, False)}  # reading 14

# Settings that are not in the paper (numerical choices, documented in the class).
EXTRAS = {
    "A4": {"observer_scaling": "time_scaled", "observer_max_substeps": 32},
    "A5": {"tde_torque": "commanded"},
}  # issue 12: eq (33) read for saturated actuators

# Values of the other parameters that keep a relation out of the way of the bound tried.
COMPANIONS = {
    ("A2", "theta2"): {"theta1": 3.0},
    ("A4", "C8"): {"C9": 1e-30},
    ("A4", "C9"): {"C8": 1e4},
    ("A5", "j"): {"P": 1e7},
    ("A5", "P"): {"j": 1e-13},
}


def table_rows(ranged_only=False):
    return [
        (m, sym)
        for m, fields in TABLE1.items()
        for sym in fields
        if not ranged_only or fields[sym][1] is not None
    ]


@pytest.mark.parametrize("method", TABLE1)
def test_defaults_are_table1(method):
    defaults = get_method(method).params().as_dict()
    printed = {sym: value for sym, (value, _, _) in TABLE1[method].items()}
    assert set(defaults) == set(printed) | set(EXTRAS.get(method, {}))
    for sym, value in printed.items():
        assert defaults[sym] == pytest.approx(value, rel=1e-15, abs=0), sym
    for name, value in EXTRAS.get(method, {}).items():
        assert defaults[name] == value


def make(method, sym, value):
    overrides = dict(COMPANIONS.get((method, sym), {}))
    overrides[sym] = value
    return get_method(method).params().with_overrides(overrides)


def nudge(x, up):
    """A value a relative hair (1e-9) to one side of x."""
    step = 1e-9 * max(abs(x), 1e-3)
    return x + step if up else x - step


def rejected(method, sym, value):
    with pytest.raises(
        ParameterError,
        match=rf"^{method}: parameter {sym} = .* out of range "
        r"\(the paper requires",
    ):
        make(method, sym, value)


@pytest.mark.parametrize("method, sym", table_rows(ranged_only=True))
def test_each_bound_just_inside_and_just_outside(method, sym):
    low, low_closed, high, high_closed = TAKEN.get((method, sym), TABLE1[method][sym][1])
    if low is not None:
        inside = low if low_closed else nudge(low, up=True)
        assert make(method, sym, inside) is not None
        rejected(method, sym, nudge(low, up=False) if low_closed else low)
    if high is not None:
        inside = high if high_closed else nudge(high, up=False)
        assert make(method, sym, inside) is not None
        rejected(method, sym, nudge(high, up=True) if high_closed else high)
    else:
        assert make(method, sym, 1e6) is not None


@pytest.mark.parametrize("method, sym", table_rows())
def test_every_joint_is_checked(method, sym):
    """A per-joint value with one joint outside the range is rejected; j and P (a delay and
    a time, eq 34) are one number for the whole arm."""
    if sym in ("j", "P"):
        default = TABLE1[method][sym][0]
        with pytest.raises(ParameterError, match=f"{sym} is one number for all joints"):
            make(method, sym, (default, default, default))
        return
    rule = TAKEN.get((method, sym), TABLE1[method][sym][1])
    low, _, high, _ = rule if rule is not None else (None, False, None, False)
    bad = low - 1.0 if low is not None else (high + 1.0 if high is not None else 1.0)
    default = TABLE1[method][sym][0]
    good = default[0] if isinstance(default, tuple) else default
    rejected(method, sym, (good, bad, good))


@pytest.mark.parametrize(
    "method, sym, companions, edge, relation",
    [
        ("A2", "theta1", {"theta2": 1.3}, 1.3, "theta1 > theta2"),
        ("A4", "C8", {"C9": 7.0}, 2.0 * math.sqrt(7.0), r"C8 >= 2 sqrt\(C9\)"),
        ("A5", "P", {"j": 0.003}, 0.006, "P >= 2 j"),
    ],
)
def test_relations_between_parameters(method, sym, companions, edge, relation):
    """theta1 > theta2 (below 48), C8 >= 2 sqrt(C9) (below 52), P >= 2j (below 34): the edge
    itself is accepted where the relation is closed, and a hair beyond it rejected."""
    cls = get_method(method).params
    closed = ">=" in relation
    if closed:
        assert cls().with_overrides({**companions, sym: edge}) is not None
    else:
        with pytest.raises(ParameterError, match=relation):
            cls().with_overrides({**companions, sym: edge})
    assert cls().with_overrides({**companions, sym: nudge(edge, up=True)}) is not None
    with pytest.raises(ParameterError, match=rf"{method}: parameter {sym} = .*{relation}"):
        cls().with_overrides({**companions, sym: nudge(edge, up=False)})


def test_theta8_departs_from_the_printed_range_as_documented():
    """Printed 0 < theta8 < 1; at theta8 <= 0.5 the Xi_hat channel's exponent 2 theta8 - 1 is
    not positive, so the project takes 0.5 < theta8 < 1 (paper-notes reading 14)."""
    for value in (0.3, 0.5):
        rejected("A4", "theta8", value)
    assert make("A4", "theta8", 0.51).theta8 == 0.51
