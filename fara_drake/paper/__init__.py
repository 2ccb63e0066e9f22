"""What the paper states, as code: its published numbers (Tables 2-5) and its fixed-time
systems with their settling-time bounds (Lemmas 1-2, Theorem 1, eqs 25, 43, 44)."""

from .fixed_time import (
    A5SettlingBounds,
    a5_settling_bounds,
    lemma1_bound,
    lemma2_bound,
    theorem1_bound,
)
from .values import PAPER_IAE, PAPER_RMSE

__all__ = [
    "PAPER_IAE",
    "PAPER_RMSE",
    "A5SettlingBounds",
    "a5_settling_bounds",
    "lemma1_bound",
    "lemma2_bound",
    "theorem1_bound",
]
