"""The fixed-time claim on every push: A5 from 20 initial errors up to 1.5 rad per joint
(the corners of that box included) converges before its bound T_max of eq (44), and to the
micro-radian. The full 200-run study is scenarios/studies/initial-conditions.toml."""

import itertools

import numpy as np
import pytest

from fara_drake.config.scenario import PAPER_CASES
from fara_drake.controllers.a5_mf_nfxtsmc import A5Params
from fara_drake.paper.fixed_time import a5_settling_bounds
from fara_drake.sim import metrics
from fara_drake.sim.simulation import simulate

# Its 20 runs are simulated once per worker: keep their users on one.
pytestmark = pytest.mark.xdist_group("initial_conditions")

CASE = PAPER_CASES["sinusoidal"]
T_MAX = a5_settling_bounds(A5Params(), 3).t_max  # 1.1675 s
CORNERS = [np.array(c) for c in itertools.product((-1.5, 1.5), repeat=3)]
RANDOM = list(np.random.default_rng(1).uniform(-1.5, 1.5, size=(12, 3)))
INITIAL_ERRORS = CORNERS + RANDOM  # 8 + 12 = 20


@pytest.fixture(scope="module")
def runs():
    q_d0 = CASE.reference.evaluate(0.0)[0]
    return [
        simulate(CASE.replace(q0=tuple(q_d0 - e0), duration=2.0), "A5") for e0 in INITIAL_ERRORS
    ]


@pytest.mark.parametrize("threshold", [1e-3, 1e-6])
def test_a5_converges_before_its_fixed_time_bound_from_every_initial_error(runs, threshold):
    slowest = []
    for e0, run in zip(INITIAL_ERRORS, runs):
        np.testing.assert_allclose(run.e[0], e0, atol=1e-12)
        conv = metrics.convergence_time(run.t, run.e, threshold)
        assert np.all(np.isfinite(conv)), (e0, conv)
        slowest.append(conv.max())
    print(
        f"|e| < {threshold:g} rad for good after {min(slowest):.3f}-{max(slowest):.3f} s; "
        f"T_max = {T_MAX:.4f} s"
    )
    assert max(slowest) < T_MAX
