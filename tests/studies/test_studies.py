"""The shipped studies run from the command line and summarize what they measured."""

from pathlib import Path

import numpy as np
import pytest

from fara_drake.cli.main import main
from fara_drake.config.scenario import load_scenario, to_toml
from fara_drake.controllers.a5_mf_nfxtsmc import A5Params
from fara_drake.paper.fixed_time import a5_settling_bounds
from fara_drake.studies.plots import worst
from fara_drake.studies.shipped import STUDIES, STUDIES_DIR, a5_t_max
from fara_drake.studies.sweep import read_table, spec_from_dict

SIX_JOINT_CASE = Path(__file__).resolve().parents[2] / "scenarios" / "fara_at2_6dof.toml"


def test_every_shipped_study_is_registered():
    """Each spec file is a study, or one part of the realworld study (realworld-PART)."""
    from fara_drake.studies.realworld import PARTS

    specs = sorted(p.stem for p in STUDIES_DIR.glob("*.toml"))
    parts = sorted(f"realworld-{part}" for part in PARTS)
    assert sorted([*(set(STUDIES) - {"realworld"}), *parts]) == specs


def test_initial_conditions_study_small(tmp_path):
    out = tmp_path / "ic"
    assert main(["study", "initial-conditions", "--samples", "1", "--out", str(out)]) == 0
    rows = read_table(out / "results.csv")
    assert len(rows) == 5 and {r["method"] for r in rows} == {"A1", "A2", "A3", "A4", "A5"}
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


def test_t_max_comes_from_the_base_scenarios_a5_parameters_and_joints(tmp_path):
    """A base scenario whose [params.A5] changes the gains changes the T_max the study
    reports; it is eq (44) on the scenario's own six joints."""
    six = load_scenario(SIX_JOINT_CASE)
    tuned = six.params["A5"].with_overrides({"a": 3.0, "b": (6.0, 6.0, 6.0, 4.0, 4.0, 4.0)})
    (tmp_path / "six.toml").write_text(to_toml(six.replace(params={"A5": tuned})))
    spec = spec_from_dict({"base": "six.toml", "methods": ["A5"]}, tmp_path)
    t_max, n = a5_t_max(spec)
    expected = a5_settling_bounds(A5Params(a=3.0, b=tuned.b, Hbar=tuned.Hbar), 6)
    assert n == 6 and t_max == pytest.approx(expected.t_max, rel=1e-12)
    assert t_max > a5_settling_bounds(A5Params(), 3).t_max + 0.1  # smaller gains, later


@pytest.mark.slow  # 40 s; the three-joint study stays in the suite (docs/testing.md)
def test_initial_conditions_study_on_the_six_joint_arm(tmp_path):
    out = tmp_path / "ic6"
    assert (
        main(
            [
                "study",
                "initial-conditions-6dof",
                "--samples",
                "2",
                "--jobs",
                "1",
                "--out",
                str(out),
            ]
        )
        == 0
    )
    rows = read_table(out / "results.csv")
    assert len(rows) == 10 and "rmse6" in rows[0] and "initial_error[5]" in rows[0]
    assert all(r["status"] == "ok" for r in rows)
    six = load_scenario(SIX_JOINT_CASE)
    t_max = a5_settling_bounds(six.params["A5"], 6).t_max
    summary = (out / "SUMMARY.md").read_text()
    assert (
        f"T_max (eq 44) = {t_max:.4f} s, from the base scenario's A5 parameters on its 6 joints"
        in summary
    )
    a5 = [r for r in rows if r["method"] == "A5"]
    assert all(abs(r[f"initial_error[{i}]"]) > 0 for r in a5 for i in range(6))
    assert np.all(worst(a5, "convergence_time") < t_max)  # the fixed-time claim, six joints
