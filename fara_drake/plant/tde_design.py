"""The TDE condition of Remark 5, ||I - H(q)^-1 Hbar||_2 < 1, designed and checked with a
margin.

A5's time-delay estimate phi_hat(t) = phi(t - j) (eqs 32-34) has an error that the next
sample multiplies by I - H(q)^-1 Hbar (the usual TDE error recursion behind Remark 5): the
estimate converges only where the norm stays below 1, and the closer to 1, the slower. A
norm just below 1 is no design: Hbar -> 0 gives ||I - H^-1 Hbar|| -> 1 from below on every
arm while the estimate stops doing anything. So fara-drake asks for a margin:

    max over the visited q of ||I - H(q)^-1 Hbar||_2 <= TDE_MARGIN = 0.9

At 0.9 the estimation error falls tenfold within ln(0.1) / ln(0.9) = 22 control periods
(22 ms at the paper's 1 ms); at 0.9998 it would take 11 500 (docs/paper-notes.md). The
shipped arm has 0.712 on the paper's cases (0.875 with the calibrated model).

The visited configurations (`tde_configurations`) are the reference q_d(t) sampled over
the run, and each sample moved by the initial error band |q0 - q_d(0)| in a set of sign
patterns (every pattern up to 4 joints, 16 seeded ones beyond), and q0 itself. H(q) is the
simulated plant's: the scenario's [arm] parameters and its payload included.

`design_hbar` picks the diagonal Hbar (the paper's form) minimising the worst norm: the
best multiple of the mean diagonal of H, then a coordinate search on log Hbar. Where even
that misses the margin, `explain_shortfall` says why and what would fix it: a URDF that
omits its gearboxes' reflected rotor inertia k^2 J_rotor (`[arm] reflected_inertia`).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

TDE_MARGIN = 0.9
REFERENCE_SAMPLES = 201
SIGN_PATTERNS = 16
DESIGN_SAMPLES = 41  # reference samples the search uses; the result is checked on all


@dataclass(frozen=True)
class TdeCheck:
    """The worst ||I - H(q)^-1 Hbar||_2 over the visited configurations, where (q, and t
    on the reference) and whether it is within the margin."""

    worst: float
    q: tuple[float, ...]
    t: float

    @property
    def meets_margin(self) -> bool:
        return self.worst <= TDE_MARGIN

    def where(self) -> str:
        return f"q = ({', '.join(f'{x:.3g}' for x in self.q)}) near t = {self.t:.3g} s"


@dataclass(frozen=True)
class TdeDesign:
    """A designed diagonal Hbar and its check."""

    hbar: tuple[float, ...]
    check: TdeCheck


@dataclass
class VisitedDynamics:
    """H(q) and H(q)^-1 at the visited configurations, with their times on the reference."""

    q: np.ndarray  # (m, n)
    t: np.ndarray  # (m,)
    H: np.ndarray  # (m, n, n)
    H_inv: np.ndarray  # (m, n, n)

    def with_added_inertia(self, J) -> VisitedDynamics:
        """The same configurations with diag(J) added to every H (a rotor's k^2 J_rotor)."""
        H = self.H + np.diag(np.asarray(J, dtype=float))
        return VisitedDynamics(self.q, self.t, H, np.linalg.inv(H))


def tde_configurations(scenario) -> tuple[np.ndarray, np.ndarray]:
    """(q, t): the configurations the scenario visits (module docstring)."""
    t = np.linspace(0.0, scenario.duration, REFERENCE_SAMPLES)
    q_d = np.atleast_2d(scenario.reference.evaluate(t[:, None])[0])
    q_d = np.broadcast_to(q_d, (len(t), scenario.num_joints))
    band = np.abs(np.asarray(scenario.q0) - q_d[0])
    n = scenario.num_joints
    if n <= 4:
        signs = np.array(np.meshgrid(*[[-1.0, 1.0]] * n, indexing="ij")).reshape(n, -1).T
    else:
        signs = np.random.default_rng(0).choice([-1.0, 1.0], size=(SIGN_PATTERNS, n))
    moved = [q_d] + [q_d + band * s for s in signs]
    q = np.concatenate(moved + [np.asarray(scenario.q0, dtype=float)[None, :]])
    times = np.concatenate([t] * len(moved) + [[0.0]])
    return q, times


def visited_dynamics(scenario) -> VisitedDynamics:
    """H(q) of the simulated plant (arm parameters and payload) at the visited q."""
    from pydrake.multibody.plant import MultibodyPlant

    from .model import add_arm, add_payload, apply_arm_parameters

    plant = MultibodyPlant(0.0)
    add_arm(plant, scenario.arm)
    add_payload(plant, scenario.arm, scenario.perturbations.payload)
    plant.Finalize()
    context = plant.CreateDefaultContext()
    apply_arm_parameters(plant, context, scenario.arm)
    q, t = tde_configurations(scenario)
    H = np.empty((len(q), q.shape[1], q.shape[1]))
    for k, qk in enumerate(q):
        plant.SetPositions(context, qk)
        H[k] = plant.CalcMassMatrix(context)
    return VisitedDynamics(q, t, H, np.linalg.inv(H))


def tde_norms(H_inv: np.ndarray, hbar) -> np.ndarray:
    """||I - H^-1 Hbar||_2 for each H^-1 of the stack, Hbar = diag(hbar) (Remark 5)."""
    n = H_inv.shape[-1]
    A = np.eye(n) - H_inv * np.asarray(hbar, dtype=float)
    # The largest singular value, as the root of the largest eigenvalue of A^T A.
    gram = np.einsum("...ki,...kj->...ij", A, A)
    return np.sqrt(np.maximum(np.linalg.eigvalsh(gram)[..., -1], 0.0))


def check_hbar(dynamics: VisitedDynamics, hbar) -> TdeCheck:
    """The worst norm for a given diagonal Hbar, and where it occurs."""
    norms = tde_norms(dynamics.H_inv, hbar)
    k = int(np.argmax(norms))
    return TdeCheck(float(norms[k]), tuple(float(x) for x in dynamics.q[k]), float(dynamics.t[k]))


def design_hbar(dynamics: VisitedDynamics) -> TdeDesign:
    """The diagonal Hbar with the smallest worst norm that the search finds."""
    H_inv = _subset(dynamics)
    worst = lambda h: float(tde_norms(H_inv, h).max())  # noqa: E731
    diag = np.mean(np.diagonal(dynamics.H, axis1=1, axis2=2), axis=0)
    scales = np.geomspace(0.02, 2.0, 60)
    h = diag * scales[int(np.argmin([worst(c * diag) for c in scales]))]
    h = _coordinate_search(worst, h)
    return TdeDesign(tuple(float(x) for x in h), check_hbar(dynamics, h))


def _subset(dynamics: VisitedDynamics) -> np.ndarray:
    """Every REFERENCE_SAMPLES / DESIGN_SAMPLES-th reference time of each pattern."""
    step = max(1, (REFERENCE_SAMPLES - 1) // (DESIGN_SAMPLES - 1))
    picks = np.arange(len(dynamics.t)) % REFERENCE_SAMPLES % step == 0
    picks[-1] = True  # q0
    return dynamics.H_inv[picks]


def _coordinate_search(
    worst, h: np.ndarray, step: float = 0.5, tol: float = 4e-3, max_evaluations: int = 300
) -> np.ndarray:
    """A compass search on log h: each joint's value times e^(+-step) while the worst
    norm falls, the step halved when no move helps."""
    x, best, evaluations = np.log(h), worst(h), 0
    while step > tol and evaluations < max_evaluations:
        improved = False
        for i in range(len(x)):
            for move in (step, -step):
                y = x.copy()
                y[i] += move
                value = worst(np.exp(y))
                evaluations += 1
                if value < best - 1e-12:
                    x, best, improved = y, value, True
                    break
        if not improved:
            step /= 2.0
    return np.exp(x)


@dataclass(frozen=True)
class Shortfall:
    """Why no diagonal Hbar meets the margin, and what an added rotor inertia would do."""

    reflected_inertia: tuple[float, ...]  # the arm's own, per joint (kg m^2)
    trial_inertia: tuple[float, ...]  # what was tried: k^2 J_rotor per joint
    trial_worst: float  # the design's worst norm with it
    multiple: float  # trial_inertia / each joint's largest H_ii

    def text(self) -> str:
        own = (
            "gives no rotor inertia"
            if not any(self.reflected_inertia)
            else f"gives reflected rotor inertias ({_list(self.reflected_inertia)}) kg m^2"
        )
        return (
            f"the arm's model {own}, so H(q) changes by a large part of itself over the "
            f"motion and no constant diagonal Hbar follows it. A gearbox adds k^2 J_rotor "
            f"to H_ii: give it as [arm] reflected_inertia (with ({_list(self.trial_inertia)})"
            f" kg m^2, {self.multiple:g} x each joint's largest H_ii, the design would "
            f"reach {self.trial_worst:.3f}), or use a method that does not rely on TDE"
        )


def _list(values) -> str:
    return ", ".join(f"{x:.3g}" for x in values)


WHAT_IF_MULTIPLES = (1.0, 3.0, 10.0, 30.0)


def explain_shortfall(dynamics: VisitedDynamics, reflected) -> Shortfall:
    """The what-if of an added reflected inertia of r x each joint's largest H_ii, for the
    smallest r of WHAT_IF_MULTIPLES whose design meets the margin (or the largest)."""
    J = np.max(np.diagonal(dynamics.H, axis1=1, axis2=2), axis=0)
    for r in WHAT_IF_MULTIPLES:
        trial = design_hbar(dynamics.with_added_inertia(r * J))
        if trial.check.meets_margin:
            break
    return Shortfall(
        tuple(float(x) for x in reflected), tuple(float(x) for x in r * J), trial.check.worst, r
    )
