"""Shared fixtures: the paper's closed-loop runs are simulated once per test session."""

from __future__ import annotations

import functools

import pytest

from fara_drake.config.scenario import PAPER_CASES
from fara_drake.sim.simulation import simulate


@functools.cache
def paper_run(case: str, controller: str):
    """The 15 s paper run (cached: several tests look at the same run)."""
    return simulate(PAPER_CASES[case], controller)


@pytest.fixture(scope="session")
def run_paper():
    return paper_run
