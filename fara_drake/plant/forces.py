"""The paper's external disturbance d(t) and joint friction f(qdot) (section 4.3).

d and the Coulomb part of f enter eq (1) on the plant's applied-generalized-force port;
the viscous part of f is the plant's own joint damping (Drake's URDF joint friction is
not supported).

The damping rule (docs/paper-notes.md, "URDF damping"): a URDF's `<dynamics damping>` is
the arm's own, part of the model like its inertias, so the simulated plant and the nominal
model of A1-A4 and CTC both have it (unscaled by the model-error factor, which is the
paper's on H, V and g). The scenario's f(qdot) is the paper's extra, unmodelled friction:
the plant's damping is the URDF's plus `friction.viscous`, and no model knows that part.
The shipped arms give no damping, so the paper's cases are unchanged.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from pydrake.systems.framework import BasicVector, DiagramBuilder, LeafSystem, OutputPort
from pydrake.systems.primitives import MatrixGain, Multiplexer, Saturation, Sine

from ..errors import ScenarioError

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
            raise ScenarioError(
                f"disturbance.amplitudes = {self.amplitudes}: each joint needs one amplitude "
                f"per frequency ({len(self.frequencies)})"
            )

    def value(self, t: float) -> np.ndarray:
        A = np.asarray(self.amplitudes, dtype=float)
        return self.enabled * self.scale * A @ np.sin(np.asarray(self.frequencies) * t)


@dataclass(frozen=True)
class FrictionSpec:
    """f(qdot) = viscous qdot + coulomb sign(qdot); paper: 2 qdot + 0.01 sign(qdot).
    `viscous` and `coulomb` are one number for every joint or one per joint.

    sign is computed as sat(qdot / coulomb_width) by native Drake systems (a Python sign
    would run at every integrator stage). At the default 1e-7 rad/s every metric equals the
    exact sign's within the runs' own noise floor (docs/integration.md); wider widths smooth
    the friction and change A4's and A5's RMSE by up to 28 %. `coulomb_width = 0` uses the
    exact sign in a Python system (slower)."""

    enabled: bool = True
    viscous: float | tuple = 2.0
    coulomb: float | tuple = 0.01
    coulomb_width: float = 1e-7

    def __post_init__(self):
        for name in ("viscous", "coulomb", "coulomb_width"):
            value = getattr(self, name)
            if isinstance(value, (list, tuple)) and name != "coulomb_width":
                value = tuple(value)
                object.__setattr__(self, name, value)
                if not value:
                    raise ScenarioError(f"friction.{name} = []: give one number or one per joint")
            for x in value if isinstance(value, tuple) else (value,):
                if isinstance(x, bool) or not isinstance(x, (int, float, np.integer, np.floating)):
                    raise ScenarioError(
                        f"friction.{name} = {value!r}: expected a number (or one per joint)"
                    )
                if not (np.isfinite(x) and x >= 0):
                    raise ScenarioError(f"friction.{name} = {value}: must be >= 0")

    def per_joint(self, name: str, n: int) -> np.ndarray:
        """`viscous` or `coulomb` as n values; a list of another length is refused."""
        value = np.atleast_1d(np.asarray(getattr(self, name), dtype=float))
        if value.size not in (1, n):
            raise ScenarioError(
                f"friction.{name} has {value.size} values; the arm has {n} joints (give 1 or {n})"
            )
        return np.broadcast_to(value, (n,)).copy()

    def value(self, qdot: np.ndarray) -> np.ndarray:
        """The friction torque f(qdot) as simulated."""
        if self.coulomb_width > 0:
            sign = np.clip(qdot / self.coulomb_width, -1.0, 1.0)
        else:
            sign = np.sign(qdot)
        viscous, coulomb = np.asarray(self.viscous), np.asarray(self.coulomb)
        return self.enabled * (viscous * qdot + coulomb * sign)


def set_viscous_friction(plant, spec: FrictionSpec) -> None:
    """The viscous part of f(qdot) as joint damping inside the plant (native, and exact),
    added to the URDF's own damping (the module's rule). Call before plant.Finalize()."""
    from pydrake.multibody.tree import JointActuatorIndex

    joints = [
        plant.get_joint_actuator(JointActuatorIndex(k)).joint()
        for k in range(plant.num_actuators())
    ]
    viscous = spec.per_joint("viscous", len(joints)) if spec.enabled else np.zeros(len(joints))
    for joint, b in zip(joints, viscous):
        if joint.num_velocities() == 1:
            joint.set_default_damping(joint.default_damping() + float(b))


def add_applied_forces(
    builder: DiagramBuilder, plant, disturbance: DisturbanceSpec, friction: FrictionSpec
) -> None:
    """d(t) - coulomb sign(qdot) into the plant's applied generalized force port.

    One native MatrixGain maps [sin(w_k t); sign(qdot)] to the joint forces, so nothing
    but a few native systems runs at every integrator stage."""
    n = plant.num_velocities()
    blocks, ports = [], []
    if disturbance.enabled:
        A = disturbance.scale * np.asarray(disturbance.amplitudes, dtype=float)
        if A.shape[0] != n:
            raise ScenarioError(
                f"disturbance.amplitudes has {A.shape[0]} rows; the arm has {n} joints"
            )
        k = len(disturbance.frequencies)
        sines = builder.AddNamedSystem(
            "disturbance_sines",
            Sine(np.ones(k), np.asarray(disturbance.frequencies, dtype=float), np.zeros(k)),
        )
        blocks.append(A)
        ports.append(sines.get_output_port(0))
    if friction.enabled and np.any(np.asarray(friction.coulomb) > 0):
        blocks.append(-np.diag(friction.per_joint("coulomb", n)))
        ports.append(_add_sign(builder, plant.get_state_output_port(), friction, n))
    if not ports:
        return
    gain = builder.AddNamedSystem("applied_force", MatrixGain(np.hstack(blocks)))
    if len(ports) == 1:
        builder.Connect(ports[0], gain.get_input_port())
    else:
        mux = builder.AddNamedSystem(
            "applied_force_sources", Multiplexer([p.size() for p in ports])
        )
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
    scaled = builder.AddNamedSystem(
        "friction_velocity_scaled",
        MatrixGain(np.hstack([np.zeros((n, n)), np.eye(n) / friction.coulomb_width])),
    )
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
        output.SetFromVector(np.sign(self.get_input_port().Eval(context)[self._n :]))
