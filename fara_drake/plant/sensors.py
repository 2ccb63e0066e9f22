"""Sensors as scenario data: what the controllers see of the arm's state [q; qdot]. Every
effect is off by default, so the paper's cases are unchanged.

The chain, sampled at the control period T like the controllers:

    [q; qdot] -> + noise -> quantize q -> velocity -> delay -> controller

- noise: Gaussian, `perturbations.noise_q` / `noise_v` (rad, rad/s), new every sample;
- quantization: an encoder of `sensors.encoder_counts` counts per joint revolution
  reports q as a whole number of counts, Delta = 2 pi / counts (rounded to the nearest
  count, i.e. an encoder whose zero is calibrated half a count off its first edge);
- velocity: "true" passes the (noisy) plant velocity; "difference" replaces it by the
  backward difference of the measured positions, (q_k - q_k-1) / T (0 at the first
  sample); either is then low-pass filtered if `sensors.velocity_filter` > 0 (time
  constant, s; the exact sampling of a first-order lag);
- delay: the measurement the controller receives at t_k is the one taken at t_k-d,
  d = `sensors.delay` whole periods (before the start it is the first one).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from pydrake.common import RandomDistribution
from pydrake.systems.framework import BasicVector, LeafSystem
from pydrake.systems.primitives import Adder, MatrixGain, RandomSource

from ..errors import ScenarioError

VELOCITY_SOURCES = ("true", "difference")


class SensorError(ScenarioError):
    """A bad sensor field; the message names it, its value and the rule."""


@dataclass(frozen=True)
class SensorSpec:
    """- encoder_counts: counts per joint revolution, one value for all joints or one each;
      () for an ideal (unquantized) position;
    - velocity: "true" or "difference" (see the module docstring);
    - velocity_filter: time constant (s) of a first-order filter on the velocity; 0 for none;
    - delay: sensor delay in whole control periods, >= 0."""

    encoder_counts: tuple[int, ...] = ()
    velocity: str = "true"
    velocity_filter: float = 0.0
    delay: int = 0

    def __post_init__(self):
        if not isinstance(self.encoder_counts, tuple):
            raise SensorError(
                f"sensors.encoder_counts = {self.encoder_counts!r}: expected a "
                f"list of whole numbers"
            )
        for i, counts in enumerate(self.encoder_counts):
            if isinstance(counts, bool) or not isinstance(counts, int) or counts < 1:
                raise SensorError(
                    f"sensors.encoder_counts[{i}] = {counts!r}: must be a whole number >= 1"
                )
        if self.velocity not in VELOCITY_SOURCES:
            raise SensorError(
                f"sensors.velocity = {self.velocity!r}: must be one of "
                f"{', '.join(VELOCITY_SOURCES)}"
            )
        f = self.velocity_filter
        if (
            isinstance(f, bool)
            or not isinstance(f, (int, float))
            or not (math.isfinite(f) and f >= 0)
        ):
            raise SensorError(f"sensors.velocity_filter = {f!r}: must be a number >= 0 (s)")
        if isinstance(self.delay, bool) or not isinstance(self.delay, int) or self.delay < 0:
            raise SensorError(
                f"sensors.delay = {self.delay!r}: must be a whole number of control periods >= 0"
            )

    @property
    def active(self) -> bool:
        return bool(
            self.encoder_counts or self.velocity != "true" or self.velocity_filter or self.delay
        )


def add_sensors(
    builder, state_port, spec: SensorSpec, noise_q: float, noise_v: float, n: int, period: float
):
    """Adds the chain after the plant's `state_port`; returns the port the controllers
    read (`state_port` itself when nothing is on)."""
    if noise_v > 0 and spec.velocity == "difference":
        raise SensorError(
            f"perturbations.noise_v = {noise_v!r} has no effect with "
            f"sensors.velocity = 'difference' (the velocity then comes from "
            f"the measured positions); set one of them to its default"
        )
    port = state_port
    if noise_q > 0 or noise_v > 0:
        port = _add_noise(builder, port, noise_q, noise_v, n, period)
    if spec.active:
        encoder = builder.AddNamedSystem("sensors", Sensors(spec, n, period))
        builder.Connect(port, encoder.get_input_port())
        port = encoder.get_output_port()
    return port


def _add_noise(builder, state, noise_q, noise_v, n, period):
    """Gaussian noise of std noise_q, noise_v on [q; qdot], redrawn every period (native)."""
    noise = builder.AddNamedSystem(
        "measurement_noise", RandomSource(RandomDistribution.kGaussian, 2 * n, period)
    )
    scale = builder.AddNamedSystem(
        "measurement_noise_std", MatrixGain(np.diag([noise_q] * n + [noise_v] * n))
    )
    total = builder.AddNamedSystem("measured_state", Adder(2, 2 * n))
    builder.Connect(noise.get_output_port(), scale.get_input_port())
    builder.Connect(state, total.get_input_port(0))
    builder.Connect(scale.get_output_port(), total.get_input_port(1))
    return total.get_output_port()


def quantize(q: float, step: float) -> float:
    """The position an encoder of count `step` (rad) reports: the nearest whole count."""
    return step * math.floor(q / step + 0.5)


class Sensors(LeafSystem):
    """Input `state` ([q; qdot], noisy or not), output `measured` ([q; qdot] as the
    controllers see it).

    The output at t_k is computed from the input at t_k and the stored past (feedthrough,
    so no sample of delay is added unless asked for); a periodic update at every t_k
    stores what the past needs: the last measured q, the filtered velocity and the last
    `delay` measurements. Only the controllers' sampling reads the output."""

    def __init__(self, spec: SensorSpec, n: int, period: float):
        super().__init__()
        self.n, self.period, self.spec = n, period, spec
        steps = []
        if spec.encoder_counts:
            counts = spec.encoder_counts
            if len(counts) not in (1, n):
                raise SensorError(
                    f"sensors.encoder_counts has {len(counts)} values; give 1 "
                    f"or {n} (one per joint)"
                )
            steps = [2.0 * math.pi / c for c in np.broadcast_to(counts, (n,)).tolist()]
        self._steps = steps
        f = spec.velocity_filter
        self._beta = 1.0 - math.exp(-period / f) if f > 0 else 0.0
        self._state = self.DeclareVectorInputPort("state", 2 * n)
        # past = [q_(k-1) measured; velocity filter state; d past measurements, newest first]
        self._past = self.DeclareDiscreteState(2 * n + 2 * n * spec.delay)
        self.DeclareVectorOutputPort("measured", 2 * n, self._calc_output)
        self.DeclarePeriodicDiscreteUpdateEvent(period, 0.0, self._update)

    def measure(self, t: float, x: list, past: list):
        """(delivered [q; qdot], new past) for one sample, lists of floats."""
        n, first = self.n, t < 0.5 * self.period
        q, v = x[:n], x[n:]
        if self._steps:
            q = [quantize(a, s) for a, s in zip(q, self._steps)]
        if self.spec.velocity == "difference":
            v = [0.0] * n if first else [(a - b) / self.period for a, b in zip(q, past[:n])]
        if self._beta:
            if not first:
                v = [a + self._beta * (b - a) for a, b in zip(past[n : 2 * n], v)]
        now = q + v
        buffer = past[2 * n :]
        if first:
            buffer = now * self.spec.delay
        delivered = buffer[-2 * n :] if self.spec.delay else now
        return delivered, q + v + (now + buffer[: -2 * n] if self.spec.delay else [])

    def _calc_output(self, context, output: BasicVector):
        delivered, _ = self.measure(
            context.get_time(),
            self._state.Eval(context).tolist(),
            context.get_discrete_state(self._past).get_value().tolist(),
        )
        output.SetFromVector(delivered)

    def _update(self, context, discrete_state):
        _, past = self.measure(
            context.get_time(),
            self._state.Eval(context).tolist(),
            context.get_discrete_state(self._past).get_value().tolist(),
        )
        discrete_state.get_mutable_vector(self._past).SetFromVector(past)
