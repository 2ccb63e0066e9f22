"""Metrics on synthetic signals whose answers are known in closed form."""

import numpy as np
import pytest

from fara_drake.errors import InputError
from fara_drake.sim import metrics

T = np.linspace(0.0, 15.0, 15001)


def test_rmse_of_a_constant_and_a_sine_over_the_window():
    e = np.column_stack([np.full_like(T, 2e-3), 1e-3 * np.sin(2 * np.pi * T)])
    e[T < 1.5] = 5.0  # outside the window: must not count
    r = metrics.rmse(T, e)
    np.testing.assert_allclose(r, [2e-3, 1e-3 / np.sqrt(2)], rtol=1e-3)


def test_iae_of_an_exponential():
    e = (0.2 * np.exp(-T))[:, None]
    np.testing.assert_allclose(metrics.iae(T, e), [0.2 * (1 - np.exp(-15))], rtol=1e-6)


def test_convergence_time_is_the_last_exit_from_the_band():
    e = (0.1 * np.exp(-T))[:, None].copy()
    e[(T > 5.0) & (T < 5.2), 0] = 2e-3  # a late excursion resets convergence
    expected = T[np.flatnonzero(T >= 5.2)[0]]
    assert metrics.convergence_time(T, e)[0] == pytest.approx(expected)
    never = np.full((len(T), 1), 1.0)
    assert np.isnan(metrics.convergence_time(T, never)[0])
    always = np.zeros((len(T), 1))
    assert metrics.convergence_time(T, always)[0] == 0.0


def test_chattering_of_a_square_wave():
    tau = np.where(np.arange(len(T)) % 2 == 0, 1.0, -1.0)[:, None]  # flips every sample
    np.testing.assert_allclose(metrics.chattering(T, tau), [2.0])
    smooth = np.sin(T)[:, None]
    assert metrics.chattering(T, smooth)[0] < 1e-3


def test_empty_window_is_an_error():
    short = np.linspace(0, 1.0, 11)
    with pytest.raises(InputError, match="RMSE window"):
        metrics.rmse(short, np.zeros((11, 1)))
