"""The paper's external disturbance d(t) and joint friction f(qdot) (section 4.3).

d and the Coulomb part of f enter eq (1) on the plant's applied-generalized-force port;
the viscous part of f is the plant's own joint damping (Drake's URDF joint friction is
not supported, and the damping is set here from the scenario, not in the URDF, so the
nominal model of A1-A4 does not know it).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from pydrake.systems.framework import BasicVector, DiagramBuilder, LeafSystem, OutputPort
from pydrake.systems.primitives import MatrixGain, Multiplexer, Saturation, Sine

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


def set_viscous_friction(plant, spec: FrictionSpec) -> None:
    """The viscous part of f(qdot) as joint damping inside the plant (native, and exact).
    Call before plant.Finalize()."""
    for i in plant.GetJointIndices():
        joint = plant.get_joint(i)
        if joint.num_velocities() == 1:
            joint.set_default_damping(spec.viscous if spec.enabled else 0.0)


def add_applied_forces(builder: DiagramBuilder, plant, disturbance: DisturbanceSpec,
                       friction: FrictionSpec) -> None:
    """d(t) - coulomb sign(qdot) into the plant's applied generalized force port.

    One native MatrixGain maps [sin(w_k t); sign(qdot)] to the joint forces, so nothing
    but a few native systems runs at every integrator stage."""
    n = plant.num_velocities()
    blocks, ports = [], []
    if disturbance.enabled:
        A = disturbance.scale * np.asarray(disturbance.amplitudes, dtype=float)
        if A.shape[0] != n:
            raise ValueError(f"disturbance.amplitudes has {A.shape[0]} rows; the arm has {n} joints")
        k = len(disturbance.frequencies)
        sines = builder.AddNamedSystem("disturbance_sines", Sine(
            np.ones(k), np.asarray(disturbance.frequencies, dtype=float), np.zeros(k)))
        blocks.append(A)
        ports.append(sines.get_output_port(0))
    if friction.enabled and friction.coulomb > 0:
        blocks.append(-friction.coulomb * np.eye(n))
        ports.append(_add_sign(builder, plant.get_state_output_port(), friction, n))
    if not ports:
        return
    gain = builder.AddNamedSystem("applied_force", MatrixGain(np.hstack(blocks)))
    if len(ports) == 1:
        builder.Connect(ports[0], gain.get_input_port())
    else:
        mux = builder.AddNamedSystem("applied_force_sources",
                                     Multiplexer([p.size() for p in ports]))
        for i, port in enumerate(ports):
            builder.Connect(port, mux.get_input_port(i))
        builder.Connect(mux.get_output_port(), gain.get_input_port())
    builder.Connect(gain.get_output_port(), plant.get_applied_generalized_force_input_port())


def _add_sign(builder, state: OutputPort, friction: FrictionSpec, n: int) -> OutputPort:
    """sign(qdot), as sat(qdot / width) natively, or exactly (Python) for width 0."""
    if friction.coulomb_width == 0:
        exact = builder.AddNamedSystem("friction_sign", VelocitySign(n))
        builder.Connect(state, exact.get_input_port())
        return exact.get_output_port()
    scaled = builder.AddNamedSystem("friction_velocity_scaled", MatrixGain(
        np.hstack([np.zeros((n, n)), np.eye(n) / friction.coulomb_width])))
    sign = builder.AddNamedSystem("friction_sign", Saturation(-np.ones(n), np.ones(n)))
    builder.Connect(state, scaled.get_input_port())
    builder.Connect(scaled.get_output_port(), sign.get_input_port())
    return sign.get_output_port()


class VelocitySign(LeafSystem):
    """sign(qdot) from the plant state [q; qdot], exactly (a Python system: slower)."""

    def __init__(self, n: int):
        super().__init__()
        self._n = n
        self.DeclareVectorInputPort("state", 2 * n)
        self.DeclareVectorOutputPort("sign", n, self._calc)

    def _calc(self, context, output: BasicVector):
        output.SetFromVector(np.sign(self.get_input_port().Eval(context)[self._n:]))
