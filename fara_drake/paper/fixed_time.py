"""The paper's fixed-time results as code: settling-time bounds, the scalar systems
they bound, and a Drake simulation that measures how long each system really takes.

- Lemma 1, eqs (5)-(6): r' = -q1 [r]^w1 - q2 [r]^w2                       ("L1")
- Lemma 2, eqs (7)-(8): the same with self-adaptive exponents m1, m2       ("L2")
- Theorem 1, eqs (9)-(11): r' = -2q / y(r) [r]^m, m = w^sign(|r|-1)        ("T1")
- Theorem 2 eq (25), Theorem 3 eq (43) and eq (44): A5's per-joint bounds.

Remark 3's comparison (Figure 1) is `REMARK3`. Its "m1 = m2 = m = 1" can only mean the
gains q1 = q2 = q = 1 (the exponents are set by w1, w2, w); with that reading the
bounds come out as the printed 4.167, 2.888 and 1.417 s.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from types import MappingProxyType
from typing import NamedTuple

import numpy as np
from pydrake.systems.analysis import ApplySimulatorConfig, Simulator, SimulatorConfig
from pydrake.systems.framework import BasicVector, DiagramBuilder, LeafSystem
from pydrake.systems.primitives import LogVectorOutput

from ..controllers.a5_mf_nfxtsmc import A5Params
from ..controllers.params import ABOVE_ONE, AT_LEAST_ONE, POSITIVE, UNIT_OPEN, Rule, show_value
from ..controllers.shaping import adaptive_exponent, gain_shape, gain_shape_bar, sig
from ..errors import InputError

# The conditions the lemmas and theorems state on their parameters.
_ALPHA = Rule(low=1.0, high=2.0)  # 1 < alpha_i < 2, below eq (24)


def _check(where: str, **named: tuple[object, Rule]) -> None:
    """Raise InputError naming the first parameter whose value (any element) breaks its rule."""
    for name, (value, rule) in named.items():
        try:
            flat = np.ravel(np.asarray(value, dtype=float))
        except (TypeError, ValueError):
            raise InputError(f"{where}: {name} = {value!r} is not a number") from None
        if flat.size == 0 or not np.all(np.isfinite(flat)):
            raise InputError(f"{where}: {name} = {value!r} is not a finite number")
        if not all(rule.holds(float(x)) for x in flat):
            raise InputError(
                f"{where}: {name} = {show_value(value)} is out of range "
                f"(requires {rule.text(name)})"
            )


# ---------------------------------------------------------------- settling-time bounds


def _check_lemma(where: str, q1, q2, w1, w2) -> None:
    """The conditions Lemmas 1 and 2 share: q1, q2 > 0, w1 > 1, 0 < w2 < 1."""
    _check(where, q1=(q1, POSITIVE), q2=(q2, POSITIVE), w1=(w1, ABOVE_ONE), w2=(w2, UNIT_OPEN))


def lemma1_bound(q1, q2, w1, w2):
    """T_max^L1 <= 1/(q1 (w1 - 1)) + 1/(q2 (1 - w2)), eq (6)."""
    _check_lemma("lemma1_bound", q1, q2, w1, w2)
    return 1.0 / (q1 * (w1 - 1.0)) + 1.0 / (q2 * (1.0 - w2))


def lemma2_bound(q1, q2, w1, w2):
    """T_max^L2 <= ln(1 + q2/q1)/(q2 (w1 - 1)) + ln(1 + q1/q2)/(q1 (1 - w2)), eq (8)."""
    _check_lemma("lemma2_bound", q1, q2, w1, w2)
    return np.log1p(q2 / q1) / (q2 * (w1 - 1.0)) + np.log1p(q1 / q2) / (q1 * (1.0 - w2))


def _shaped_bound(gain, floor, rate, power):
    """(shape_bar + power) / (2 gain (power - 1)): the common form of eqs (11), (25), (43);
    inf where a tiny gain makes it overflow (the bound's limit as the gain goes to 0)."""
    with np.errstate(over="ignore"):
        return (gain_shape_bar(floor, rate) + power) / (2.0 * gain * (power - 1.0))


def theorem1_bound(q, w, sigma, gamma):
    """T_max^T1 <= (sigma_bar + w) / (2 q (w - 1)), sigma_bar = y(1), eq (11)."""
    _check(
        "theorem1_bound",
        q=(q, POSITIVE),
        w=(w, ABOVE_ONE),
        sigma=(sigma, UNIT_OPEN),
        gamma=(gamma, AT_LEAST_ONE),
    )
    return _shaped_bound(q, sigma, gamma, w)


def sliding_phase_bound(a, vartheta, varsigma, alpha):
    """T_si <= (vartheta_bar + alpha) / (2 a (alpha - 1)), eq (25); element-wise per joint.

    Conditions below eq (24): a > 0, 0 < vartheta < 1, varsigma >= 1, 1 < alpha < 2."""
    _check(
        "sliding_phase_bound",
        a=(a, POSITIVE),
        vartheta=(vartheta, UNIT_OPEN),
        varsigma=(varsigma, AT_LEAST_ONE),
        alpha=(alpha, _ALPHA),
    )
    return _shaped_bound(np.asarray(a, float), vartheta, varsigma, np.asarray(alpha, float))


def reaching_phase_bound(b, mu, epsilon, lambda_):
    """T_ri <= (mu_bar + lambda) / (2 b (lambda - 1)), eq (43); element-wise per joint.

    Conditions below eq (38): b > 0, 0 < mu < 1, epsilon >= 1, lambda > 1."""
    _check(
        "reaching_phase_bound",
        b=(b, POSITIVE),
        mu=(mu, UNIT_OPEN),
        epsilon=(epsilon, AT_LEAST_ONE),
        **{"lambda": (lambda_, ABOVE_ONE)},
    )
    return _shaped_bound(np.asarray(b, float), mu, epsilon, np.asarray(lambda_, float))


@dataclass(frozen=True)
class A5SettlingBounds:
    """Per-joint T_si (25), T_ri (43), T_ci = T_si + T_ri, and t_max = max_i T_ci (44)."""

    sliding: np.ndarray
    reaching: np.ndarray
    total: np.ndarray
    t_max: float


def a5_settling_bounds(params: A5Params, num_joints: int) -> A5SettlingBounds:
    """A5's guaranteed convergence times per joint, Theorems 2-3 and eq (44)."""
    if not isinstance(num_joints, (int, np.integer)) or num_joints < 1:
        raise InputError(
            f"a5_settling_bounds: num_joints = {num_joints!r} is out of range "
            f"(requires a whole number >= 1)"
        )
    p = {
        name: params.per_joint(name, num_joints)
        for name in ("a", "vartheta", "varsigma", "alpha", "b", "mu", "epsilon", "lambda_")
    }
    sliding = sliding_phase_bound(p["a"], p["vartheta"], p["varsigma"], p["alpha"])
    reaching = reaching_phase_bound(p["b"], p["mu"], p["epsilon"], p["lambda_"])
    total = sliding + reaching
    return A5SettlingBounds(sliding, reaching, total, float(np.max(total)))


# ---------------------------------------------------------------- the scalar systems
# Plain math, no argument checks: these run inside the integrator. FixedTimeSystem
# checks its parameters once, at construction.


def lemma1_rate(r, q1, q2, w1, w2):
    """r' = -q1 [r]^w1 - q2 [r]^w2, eq (5)."""
    return -q1 * sig(r, w1) - q2 * sig(r, w2)


def lemma2_rate(r, q1, q2, w1, w2):
    """r' = -q1 [r]^m1 - q2 [r]^m2, m1 = w1^sign(|r|-1), m2 = w2^sign(1-|r|), eq (7).

    w2^sign(1-|r|) = (1/w2)^sign(|r|-1), so both exponents are adaptive_exponent's."""
    return -q1 * sig(r, adaptive_exponent(r, w1)) - q2 * sig(r, adaptive_exponent(r, 1.0 / w2))


def theorem1_rate(r, q, w, sigma, gamma):
    """r' = -2q / y(r) [r]^m, y = eq (10), m = w^sign(|r|-1), eq (9)."""
    return -2.0 * q / gain_shape(r, sigma, gamma) * sig(r, adaptive_exponent(r, w))


class ScalarFixedTimeSystem(LeafSystem):
    """r' = rate_fn(r) as a Drake system: one continuous state r, output port "r"."""

    def __init__(self, rate_fn: Callable[[float], float], r0: float = 0.0):
        super().__init__()
        self._rate_fn = rate_fn
        self.DeclareContinuousState(BasicVector([float(r0)]))  # one misc state z = r
        self.DeclareVectorOutputPort("r", 1, self._output)

    def DoCalcTimeDerivatives(self, context, derivatives):
        r = context.get_continuous_state_vector().GetAtIndex(0)
        derivatives.get_mutable_vector().SetAtIndex(0, float(self._rate_fn(r)))

    def _output(self, context, output):
        output.SetAtIndex(0, context.get_continuous_state_vector().GetAtIndex(0))


class SettlingRun(NamedTuple):
    """A logged run: sample times, r at those times, and the measured settling time
    (first time |r| <= threshold, inf if it never got there before t_end)."""

    t: np.ndarray
    r: np.ndarray
    settling_time: float


# kind -> (rate, bound, parameter names in the order both take them)
_KINDS: dict[str, tuple[Callable, Callable, tuple[str, ...]]] = {
    "L1": (lemma1_rate, lemma1_bound, ("q1", "q2", "w1", "w2")),
    "L2": (lemma2_rate, lemma2_bound, ("q1", "q2", "w1", "w2")),
    "T1": (theorem1_rate, theorem1_bound, ("q", "w", "sigma", "gamma")),
}


@dataclass(frozen=True)
class FixedTimeSystem:
    """One of the paper's scalar fixed-time systems: kind "L1" (eq 5), "L2" (eq 7) or
    "T1" (eq 9), with its parameters by the paper's names (checked on construction)."""

    kind: str
    params: Mapping[str, float]

    def __post_init__(self):
        if self.kind not in _KINDS:
            raise InputError(
                f"FixedTimeSystem: kind = {self.kind!r} is unknown "
                f"(requires one of {', '.join(_KINDS)})"
            )
        names = _KINDS[self.kind][2]
        if set(self.params) != set(names):
            raise InputError(
                f"FixedTimeSystem {self.kind}: params {sorted(self.params)} "
                f"must be exactly {list(names)}"
            )
        object.__setattr__(
            self, "params", MappingProxyType({name: float(self.params[name]) for name in names})
        )
        self.bound()  # the range checks live in the bound functions

    def _args(self) -> tuple[float, ...]:
        return tuple(self.params[name] for name in _KINDS[self.kind][2])

    def rate(self, r):
        """r' at r."""
        return _KINDS[self.kind][0](r, *self._args())

    def bound(self) -> float:
        """The guaranteed settling time, eq (6), (8) or (11)."""
        return float(_KINDS[self.kind][1](*self._args()))

    def simulate(
        self,
        r0: float,
        t_end: float | None = None,
        threshold: float = 1e-8,
        *,
        accuracy: float = 1e-8,
        publish_period: float = 1e-3,
        min_step: float = 1e-7,
    ) -> SettlingRun:
        """Integrate from r0 to t_end (default: the bound) with Drake; see simulate_settling."""
        return simulate_settling(
            self.rate,
            r0,
            self.bound() if t_end is None else t_end,
            threshold,
            accuracy=accuracy,
            publish_period=publish_period,
            min_step=min_step,
        )


def simulate_settling(
    rate_fn: Callable[[float], float],
    r0: float,
    t_end: float,
    threshold: float = 1e-8,
    *,
    accuracy: float = 1e-8,
    publish_period: float = 1e-3,
    min_step: float = 1e-7,
) -> SettlingRun:
    """Run r' = rate_fn(r) from r0 in a Drake Simulator (error-controlled RK3), log r
    every publish_period, and measure the first time |r| <= threshold.

    The fields are non-Lipschitz at r = 0, so the error control would shrink the step
    without end there; the minimum step (not an error) lets it step over instead. The
    crossing is refined between the two logged samples around it by linear interpolation.
    """
    _check(
        "simulate_settling",
        t_end=(t_end, POSITIVE),
        threshold=(threshold, POSITIVE),
        publish_period=(publish_period, POSITIVE),
        min_step=(min_step, POSITIVE),
    )
    simulator, logger = _settling_simulator(rate_fn, r0, accuracy, publish_period, min_step)
    simulator.Initialize()
    simulator.AdvanceTo(t_end)
    log = logger.FindLog(simulator.get_context())
    t, r = log.sample_times().copy(), log.data()[0].copy()
    return SettlingRun(t, r, _first_crossing(t, np.abs(r), threshold))


def _settling_simulator(rate_fn, r0: float, accuracy: float, publish_period: float, min_step):
    """The system in a Diagram with a VectorLogSink of r, and its Simulator on
    error-controlled RK3 that steps over the minimum step instead of throwing."""
    builder = DiagramBuilder()
    plant = builder.AddNamedSystem("fixed_time", ScalarFixedTimeSystem(rate_fn, r0))
    logger = LogVectorOutput(plant.GetOutputPort("r"), builder, publish_period)
    simulator = Simulator(builder.Build())
    ApplySimulatorConfig(
        SimulatorConfig(
            integration_scheme="runge_kutta3", accuracy=accuracy, max_step_size=publish_period
        ),
        simulator,
    )
    integrator = simulator.get_mutable_integrator()
    integrator.set_requested_minimum_step_size(min_step)
    integrator.set_throw_on_minimum_step_size_violation(False)
    return simulator, logger


def _first_crossing(t: np.ndarray, magnitude: np.ndarray, threshold: float) -> float:
    """First time magnitude <= threshold, linearly interpolated between samples."""
    below = np.flatnonzero(magnitude <= threshold)
    if below.size == 0:
        return math.inf
    k = below[0]
    if k == 0:
        return float(t[0])
    m0, m1 = magnitude[k - 1], magnitude[k]
    return float(t[k - 1] + (t[k] - t[k - 1]) * (m0 - threshold) / (m0 - m1))


REMARK3: Mapping[str, FixedTimeSystem] = MappingProxyType(
    {
        "L1": FixedTimeSystem("L1", {"q1": 1.0, "q2": 1.0, "w1": 1.6, "w2": 0.6}),
        "L2": FixedTimeSystem("L2", {"q1": 1.0, "q2": 1.0, "w1": 1.6, "w2": 0.6}),
        "T1": FixedTimeSystem("T1", {"q": 1.0, "w": 1.6, "sigma": 0.1, "gamma": 10.0}),
    }
)
"""Remark 3's comparison (Figure 1): q1 = q2 = q = 1, w1 = w = 1.6, w2 = 0.6,
sigma = 0.1, gamma = 10."""
