"""The shipped studies run from the command line and summarize what they measured."""

import numpy as np
import pytest

from fara_drake.cli import main
from fara_drake.controllers.a5_mf_nfxtsmc import A5Params
from fara_drake.fixed_time import a5_settling_bounds
from fara_drake.sweep import read_table
from fara_drake.sweep_plots import worst


def test_initial_conditions_study_small(tmp_path):
    out = tmp_path / "ic"
    assert main(["study", "initial-conditions", "--samples", "2", "--out", str(out)]) == 0
    rows = read_table(out / "results.csv")
    assert len(rows) == 10 and {r["method"] for r in rows} == {"A1", "A2", "A3", "A4", "A5"}
    summary = (out / "SUMMARY.md").read_text()
    assert "T_max (eq 44) = 1.1675 s" in summary
    assert (out / "plots" / "convergence_vs_initial_error.png").is_file()


@pytest.mark.slow
def test_initial_conditions_study_full_a5_converges_within_its_bound(tmp_path):
    """The fixed-time claim on 200 random initial errors up to 1.5 rad per joint
    (about 8 minutes on 2 cores; run with -m slow)."""
    out = tmp_path / "ic"
    assert main(["study", "initial-conditions", "--out", str(out)]) == 0
    rows = [r for r in read_table(out / "results.csv") if r["method"] == "A5"]
    conv = worst(rows, "convergence_time")
    assert len(rows) == 200 and np.all(np.isfinite(conv))
    assert conv.max() < a5_settling_bounds(A5Params(), 3).t_max
