"""Shared fixtures: the paper's closed-loop runs are simulated once per test session."""

from __future__ import annotations

import functools

import pytest

from fara_drake.cli.main import preload_workers
from fara_drake.config.scenario import PAPER_CASES
from fara_drake.sim.simulation import simulate


@functools.cache
def paper_run(case: str, controller: str):
    """The 15 s paper run (cached: several tests look at the same run)."""
    return simulate(PAPER_CASES[case], controller)


@pytest.fixture(scope="session")
def run_paper():
    return paper_run


# The modules whose tests run longest (tens of seconds each) go first, so that on two
# xdist workers neither ends the run alone on one of them (docs/testing.md, "Suite time").
LONGEST_FIRST = (
    "tests/sim/test_golden.py",  # with the other paper-run tests: one xdist group, ~100 s
    "tests/sim/test_paper_runs.py",
    "tests/optimize/",
    "tests/studies/",
    "tests/reproduce/",
    "tests/plant/test_a1_on_published_arms.py",
    "tests/plant/test_any_arm.py",
    "tests/sim/test_initial_conditions.py",
)


def pytest_collection_modifyitems(config, items):
    def rank(item) -> int:
        path = item.nodeid.split("::")[0]
        return 0 if path.startswith(LONGEST_FIRST) else 1

    items.sort(key=rank)  # stable: the order within each module is kept


# The suite starts its pools from xdist workers, which run threads: their workers come from
# the fork server, preloaded as the command line preloads its own (cli/main.py).
preload_workers()
