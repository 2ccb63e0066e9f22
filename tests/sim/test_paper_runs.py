"""System checks on the ten 15 s paper runs (two cases x A1-A5): closed loops in Drake."""

import numpy as np
import pytest

from fara_drake.controllers import PAPER_METHODS
from fara_drake.sim import metrics

# The paper runs are simulated once per worker: keep their users on one (make test).
pytestmark = pytest.mark.xdist_group("paper_runs")

CASES = ("exponential", "sinusoidal")

# Largest |e| after 2 s, measured over both cases and all joints (Drake 1.51.1, RK3 at
# 0.25 ms): A1 8.7e-4, A2 7.1e-4, A3 2.4e-4, A4 9.1e-7, A5 2.7e-7 rad. The bounds are about
# three times that: far above the percent-level run-to-run noise of the sign-switching runs
# (docs/integration.md), and an order of magnitude below what a lost observer or TDE term
# gives (A4 with the as-printed observer stalls near 1e-2 rad).
AFTER_2S = {"A1": 3e-3, "A2": 3e-3, "A3": 8e-4, "A4": 3e-6, "A5": 1e-6}


@pytest.mark.parametrize("case", CASES)
@pytest.mark.parametrize("method", PAPER_METHODS)
def test_every_method_converges(run_paper, case, method):
    run = run_paper(case, method)
    assert np.all(np.isfinite(run.q)) and np.all(np.isfinite(run.tau))
    worst = np.abs(run.e[run.t >= 2.0]).max(axis=0)
    assert np.all(worst < AFTER_2S[method]), f"{case} {method}: max |e| after 2 s = {worst}"


@pytest.mark.parametrize("case", CASES)
def test_a5_has_the_lowest_rmse_and_iae_on_every_joint(run_paper, case):
    """The paper's headline claim (Tables 2-5), as measured in this model."""
    table = {m: metrics.compute(run_paper(case, m)) for m in PAPER_METHODS}
    for key in ("rmse", "iae"):
        values = np.array([getattr(table[m], key) for m in PAPER_METHODS])
        best = [PAPER_METHODS[i] for i in np.argmin(values, axis=0)]
        assert best == ["A5"] * 3, f"{case} {key}: best per joint {best}\n{values}"


@pytest.mark.parametrize("case", CASES)
def test_a5_startup_torque_peaks_early_and_inside_the_effort_limits(run_paper, case):
    """With the delayed acceleration zero for t <= P (eq 34), A5's torque builds up over
    the first samples; the peak is real and must stay below the URDF effort limit."""
    m = metrics.compute(run_paper(case, "A5"))
    print(
        f"{case}: A5 peak |tau| = {np.round(m.max_abs_torque, 1)} N m at t = {m.max_torque_time} s"
    )
    assert max(m.max_torque_time) <= 0.01
    assert max(m.max_abs_torque) < 1500.0


@pytest.mark.parametrize("case", CASES)
def test_fixed_time_methods_converge_within_the_a5_bound(run_paper, case):
    """A5's measured convergence (|e| < 1e-3 rad) comes before T_max of eq (44)."""
    from fara_drake.controllers.a5_mf_nfxtsmc import A5Params
    from fara_drake.paper.fixed_time import a5_settling_bounds

    t_max = a5_settling_bounds(A5Params(), 3).t_max
    run = run_paper(case, "A5")
    m = metrics.compute(run)
    assert max(m.convergence_time) < t_max
    # and to the micro-radian (measured: 0.30-0.38 s; T_max = 1.17 s)
    assert max(metrics.convergence_time(run.t, run.e, threshold=1e-6)) < t_max


def test_tde_estimate_tracks_the_lumped_term(run_paper):
    """phi_hat(t_k) = tau_(k-1) - Hbar (q_k - 2 q_(k-1) + q_(k-2)) / j^2 (eqs 33-34) against
    the true phi = tau - Hbar qddot of eq (2), qddot from the plant's forward dynamics."""
    from fara_drake.plant.model import make_plant

    run = run_paper("sinusoidal", "A5")
    plant = make_plant()
    context = plant.CreateDefaultContext()
    hbar, j = np.array([0.4, 0.8, 0.2]), 1e-3
    scenario = run.scenario
    errors, scale = [], []
    for k in range(1000, 15000, 250):  # t > P, on a smooth part of the motion
        phi_hat = run.tau[k - 1] - hbar * (run.q[k] - 2 * run.q[k - 1] + run.q[k - 2]) / j**2
        t = run.t[k - 1]
        plant.SetPositionsAndVelocities(context, np.r_[run.q[k - 1], run.v[k - 1]])
        H = plant.CalcMassMatrix(context)
        rhs = (
            run.tau[k - 1]
            + scenario.disturbance.value(t)
            - scenario.friction.value(run.v[k - 1])
            - plant.CalcBiasTerm(context)
            + plant.CalcGravityGeneralizedForces(context)
        )
        phi = run.tau[k - 1] - hbar * np.linalg.solve(H, rhs)
        errors.append(np.abs(phi_hat - phi))
        scale.append(np.abs(phi))
    errors, scale = np.array(errors), np.array(scale)
    print(f"max |phi_hat - phi| = {errors.max(axis=0)} N m; max |phi| = {scale.max(axis=0)}")
    assert np.all(errors.max(axis=0) < 0.01 * scale.max(axis=0) + 0.02)
