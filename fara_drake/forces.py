"""The paper's external disturbance d(t) and joint friction f(qdot) (section 4.3).

Both enter eq (1) on the plant's applied-generalized-force port as d - f.
Drake's URDF joint friction is not supported, so friction is a system of its own.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from pydrake.systems.framework import BasicVector, DiagramBuilder, LeafSystem, OutputPort
from pydrake.systems.primitives import Adder, Gain, MatrixGain, Saturation, Sine

PAPER_DISTURBANCE_AMPLITUDES = ((2.0, 1.0), (-1.0, -1.0), (0.5, -0.5))


@dataclass(frozen=True)
class DisturbanceSpec:
    """d_i(t) = scale * sum_k amplitudes[i][k] sin(frequencies[k] t).

    Defaults: d(t) = [2 sin t + sin 2t, -sin t - sin 2t, 0.5 sin t - 0.5 sin 2t]."""

    enabled: bool = True
    amplitudes: tuple[tuple[float, ...], ...] = PAPER_DISTURBANCE_AMPLITUDES
    frequencies: tuple[float, ...] = (1.0, 2.0)
    scale: float = 1.0

    def __post_init__(self):
        widths = {len(row) for row in self.amplitudes}
        if widths != {len(self.frequencies)}:
            raise ValueError(
                f"disturbance.amplitudes = {self.amplitudes}: each joint needs one amplitude "
                f"per frequency ({len(self.frequencies)})")

    def value(self, t: float) -> np.ndarray:
        A = np.asarray(self.amplitudes, dtype=float)
        return self.enabled * self.scale * A @ np.sin(np.asarray(self.frequencies) * t)


@dataclass(frozen=True)
class FrictionSpec:
    """f(qdot) = viscous qdot + coulomb sign(qdot); paper: 2 qdot + 0.01 sign(qdot).

    sign is computed as sat(qdot / coulomb_width) by native Drake systems (a Python sign
    would run at every integrator stage). At the default 1e-7 rad/s every metric equals the
    exact sign's within the runs' own noise floor (docs/integration.md); wider widths smooth
    the friction and change A4's and A5's RMSE by up to 28 %. `coulomb_width = 0` uses the
    exact sign in a Python system (slower)."""

    enabled: bool = True
    viscous: float = 2.0
    coulomb: float = 0.01
    coulomb_width: float = 1e-7

    def __post_init__(self):
        for name in ("viscous", "coulomb", "coulomb_width"):
            value = getattr(self, name)
            if not (np.isfinite(value) and value >= 0):
                raise ValueError(f"friction.{name} = {value}: must be >= 0")

    def value(self, qdot: np.ndarray) -> np.ndarray:
        """The friction torque f(qdot) as simulated."""
        if self.coulomb_width > 0:
            sign = np.clip(qdot / self.coulomb_width, -1.0, 1.0)
        else:
            sign = np.sign(qdot)
        return self.enabled * (self.viscous * qdot + self.coulomb * sign)


def add_disturbance(builder: DiagramBuilder, spec: DisturbanceSpec, n: int) -> OutputPort:
    """d(t) from native Sine sources (no Python in the integrator's loop)."""
    A = spec.scale * np.asarray(spec.amplitudes, dtype=float)
    if A.shape[0] != n:
        raise ValueError(f"disturbance.amplitudes has {A.shape[0]} rows; the arm has {n} joints")
    adder = builder.AddNamedSystem("disturbance", Adder(len(spec.frequencies), n))
    for k, w in enumerate(spec.frequencies):
        sine = builder.AddNamedSystem(
            f"disturbance_sin{k}", Sine(A[:, k], np.full(n, w), np.zeros(n)))
        builder.Connect(sine.get_output_port(0), adder.get_input_port(k))
    return adder.get_output_port()


def add_friction(builder: DiagramBuilder, spec: FrictionSpec, state: OutputPort,
                 n: int) -> OutputPort:
    """-f(qdot) from the plant state [q; qdot], from native systems when regularized."""
    if spec.coulomb_width == 0:
        exact = builder.AddNamedSystem("friction", JointFriction(spec, n))
        builder.Connect(state, exact.get_input_port())
        return exact.get_output_port()
    zero, eye = np.zeros((n, n)), np.eye(n)
    viscous = builder.AddNamedSystem(
        "friction_viscous", MatrixGain(np.hstack([zero, -spec.viscous * eye])))
    scaled = builder.AddNamedSystem(
        "friction_velocity_scaled", MatrixGain(np.hstack([zero, eye / spec.coulomb_width])))
    sign = builder.AddNamedSystem("friction_sign", Saturation(-np.ones(n), np.ones(n)))
    coulomb = builder.AddNamedSystem("friction_coulomb", Gain(-spec.coulomb, n))
    total = builder.AddNamedSystem("friction", Adder(2, n))
    builder.Connect(state, viscous.get_input_port())
    builder.Connect(state, scaled.get_input_port())
    builder.Connect(scaled.get_output_port(), sign.get_input_port())
    builder.Connect(sign.get_output_port(), coulomb.get_input_port())
    builder.Connect(viscous.get_output_port(), total.get_input_port(0))
    builder.Connect(coulomb.get_output_port(), total.get_input_port(1))
    return total.get_output_port()


class JointFriction(LeafSystem):
    """Generalized force -f(qdot) with the exact sign (a Python system: slow)."""

    def __init__(self, spec: FrictionSpec, n: int):
        super().__init__()
        self._spec = spec
        self._n = n
        self.DeclareVectorInputPort("state", 2 * n)
        self.DeclareVectorOutputPort("generalized_force", n, self._calc)

    def _calc(self, context, output: BasicVector):
        qdot = self.get_input_port().Eval(context)[self._n:]
        output.SetFromVector(-self._spec.value(qdot))
