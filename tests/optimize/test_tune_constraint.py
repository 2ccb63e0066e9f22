"""`fara-drake tune` with the realistic preset and the torque limit as a constraint
(`preset`, `torque_constraint`): a short tuning whose every reported trial carries its
constraint, the chosen gains feasible, an over-limit trial infeasible with its measured
objectives (not penalised); the constraint by hand; the spec fields' errors."""

import json
import math
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import optuna
import pytest

from fara_drake.cli.main import main
from fara_drake.config.presets import preset_overrides
from fara_drake.config.scenario import apply_overrides, load_scenario
from fara_drake.optimize.tune.constraint import is_feasible, torque_constraint
from fara_drake.optimize.tune.run import MethodResult, candidates, load_spec, spec_from_dict
from fara_drake.sim.simulation import simulate

ROOT = Path(__file__).resolve().parent.parent.parent
LIMITS = (65.0, 65.0, 18.0)  # scenarios/realistic.toml

SPEC = """
name = "fr"
methods = ["A1", "A5"]
trials = 4
population = 2
objectives = ["iae", "chattering"]
train = ["exponential"]
validate = ["sinusoidal"]
duration = 2.0
seed = 1
preset = "realistic"
torque_constraint = true
"""


def write(folder: Path, text: str) -> Path:
    path = folder / "spec.toml"
    path.write_text(text)
    return path


def realistic(case: str, duration: float):
    return apply_overrides(
        load_scenario(case), {**preset_overrides("realistic"), "duration": duration}
    )


def test_torque_constraint_by_hand():
    """c_j = max_k |u_j(t_k)| / L_j - 1, the maximum over the runs of one set of gains."""

    def run(name, tau):
        tau = np.asarray(tau, dtype=float)
        return SimpleNamespace(
            tau=tau, t=np.arange(len(tau)) * 1e-3, scenario=SimpleNamespace(name=name)
        )

    first = run("a", [[1.0, -30.0, 2.0], [-13.0, 10.0, 20.0]])
    second = run("b", [[6.5, 0.0, -9.0], [0.0, 0.0, 0.0]])
    c = torque_constraint([first, second], [LIMITS, LIMITS])
    # joint 1: 13/65 - 1 = -0.8; joint 2: 30/65 - 1 = -7/13; joint 3: 20/18 - 1 = 1/9
    assert c["values"] == pytest.approx([-0.8, -7.0 / 13.0, 1.0 / 9.0], rel=1e-12)
    assert (c["peak"], c["limit"], c["joint"], c["scenario"]) == (20.0, 18.0, 3, "a")
    assert c["t"] == pytest.approx(1e-3)
    assert not is_feasible(c)
    # At the limit exactly is feasible (c = 0): a command the actuator delivers in full.
    at = torque_constraint([run("a", [[65.0, -65.0, 18.0]])], [LIMITS])
    assert at["values"] == [0.0, 0.0, 0.0] and is_feasible(at)


@pytest.mark.slow  # 32 s; the constraint by hand stays in the suite (docs/testing.md)
def test_a_short_realistic_tuning_reports_every_trial_with_its_constraint(tmp_path):
    out = tmp_path / "out"
    assert main(["tune", str(write(tmp_path, SPEC)), "--out", str(out), "--jobs", "2"]) == 0
    record = json.loads((out / "summary.json").read_text())
    assert record["preset"] == "realistic" and record["torque_constraint"] is True
    storage = f"sqlite:///{out / 'study.db'}"
    for m in ("A1", "A5"):
        r = record["methods"][m]
        study = optuna.load_study(study_name=f"fr-{m}", storage=storage)
        stored = {t.number: t for t in study.trials}
        counted = [t for t in r["trials"] if t["kind"] in ("complete", "failed")]
        assert len(counted) == 4
        for t in counted:  # the report's constraint is the one the sampler saw
            values = [stored[t["number"]].constraints[f"torque_j{j}"] for j in (1, 2, 3)]
            # summary.json writes a failed run's inf as null
            assert [None if math.isinf(v) else v for v in values] == t["constraint"]["values"]
            assert t["feasible"] == all(v <= 0 for v in values)
        pareto = {t.number for t in study.best_trials}
        assert all(r["trials"][n]["feasible"] for n in pareto)
        chosen = r["chosen_trial"]
        if chosen is not None:  # chosen gains meet the constraint, trial and faithful re-run
            assert r["trials"][chosen]["feasible"]
            assert max(r["train_constraint"]["tuned"]["values"]) <= 0.0
    # A1's Table 1 stays within 65 / 65 / 18 N m on train: feasible, and chosen or beaten.
    assert record["methods"]["A1"]["trials"][0]["feasible"]
    assert record["methods"]["A1"]["chosen_trial"] is not None
    # A5's Table 1 commands more than joint 3's 18 N m at its start: infeasible, not
    # penalised. Its objectives are measured, and its constraint is the command's peak.
    a5 = record["methods"]["A5"]
    first = a5["trials"][0]
    assert first["table1"] and first["kind"] == "complete" and not first["feasible"]
    assert all(math.isfinite(v) for v in first["values"])
    assert (
        "failure"
        not in optuna.load_study(study_name="fr-A5", storage=storage).trials[0].user_attrs
    )
    run = simulate(realistic("exponential", 2.0), "A5")  # faithful, independently
    peak = np.max(np.abs(run.tau), axis=0)
    assert a5["train_constraint"]["table1"]["values"] == pytest.approx(
        list(peak / np.array(LIMITS) - 1.0), rel=1e-9
    )
    assert peak[2] > LIMITS[2]
    summary = (out / "SUMMARY.md").read_text()
    assert "## The torque constraint" in summary and "realistic preset" in summary
    # best/<method>.toml carries the preset: the run it gives has the preset's limits.
    if record["methods"]["A1"]["chosen_trial"] is not None:
        best = load_scenario(str(out / "best" / "A1.toml"))
        assert best.perturbations.torque_limit == LIMITS
        assert best.sensors.delay == 1


def test_candidates_skip_infeasible_trials_and_an_infeasible_table1_is_no_reference():
    trials = [
        (0, "complete", [1.0, 1.0], True),
        (1, "complete", [0.5, 0.9], False),
        (2, "complete", [0.6, 2.0], False),
        (3, "complete", [0.1, 0.1], False),
    ]
    feasible, over = {"values": [-0.5, -0.1, 0.0]}, {"values": [-0.5, 0.2, -1.0]}

    def result(constraints, pareto):
        return MethodResult(
            "A1", "s", None, {}, {}, None, 0, trials, pareto, {}, {}, constraints=constraints
        )

    # Trial 3 would dominate, but it is infeasible; trial 2 is worse than Table 1 on
    # chattering, so only trial 1 joins Table 1.
    r = result({0: feasible, 1: feasible, 2: feasible, 3: over}, [1, 2, 3])
    assert candidates(r, multi=True) == [0, 1]
    # Table 1 infeasible: re-run for the report, but the other objectives are not held to it.
    r = result({0: over, 1: feasible, 2: feasible, 3: over}, [1, 2])
    assert candidates(r, multi=True) == [0, 1, 2]


@pytest.mark.parametrize(
    "text, message",
    [
        ('preset = "fast"\n', "spec.toml: preset = 'fast': must be one of realistic"),
        ("preset = 3\n", "spec.toml: preset = 3: must be one of realistic"),
        ('torque_constraint = "yes"\n', "torque_constraint = 'yes': expected true or false"),
        (
            'torque_constraint = true\nsampler = "cmaes"\n',
            "torque_constraint = true with sampler = 'cmaes': the cmaes sampler ignores "
            "constraints; use sampler = 'tpe', or leave torque_constraint out",
        ),
        (
            f'train = ["{ROOT / "scenarios" / "fara_at2_6dof.toml"}"]\npreset = "realistic"\n',
            "preset = 'realistic' does not fit a scenario: "
            "perturbations.torque_limit has 3 values",
        ),
    ],
)
def test_bad_preset_and_constraint_fields_are_named(tmp_path, text, message, capsys):
    out = tmp_path / "o"
    assert (
        main(["tune", str(write(tmp_path, 'methods = ["A1"]\n' + text)), "--out", str(out)]) == 2
    )
    err = capsys.readouterr().err
    assert message in err and err.count("\n") == 1, err
    assert not out.exists()


def test_the_preset_reaches_every_scenario_and_the_resume_check():
    spec = spec_from_dict(
        {
            "methods": ["A1"],
            "validate": ["sinusoidal"],
            "preset": "realistic",
            "torque_constraint": True,
        }
    )
    for s in spec.train + spec.validate:
        assert s.perturbations.torque_limit == LIMITS and s.sensors.encoder_counts
        assert s.actuators.lag and s.actuators.slew_rate
    assert spec.fingerprint()["preset"] == "realistic"
    assert spec.fingerprint()["torque_constraint"] is True
    # A spec without the new fields keeps its old fingerprint (its studies still resume).
    plain = spec_from_dict({"methods": ["A1"]})
    assert "preset" not in plain.fingerprint() and "torque_constraint" not in plain.fingerprint()


def test_the_shipped_fair_realistic_spec_gives_every_method_the_same_constrained_budget():
    spec = load_spec(ROOT / "scenarios" / "tune" / "fair-realistic.toml")
    assert spec.methods == ("A1", "A2", "A3", "A4", "A5", "A5R")
    assert spec.preset == "realistic" and spec.torque_constraint and spec.sampler == "nsga2"
    assert spec.objectives == ("iae", "chattering")
    assert [s.name for s in spec.train] == ["exponential"]
    assert [s.name for s in spec.validate] == ["sinusoidal"]
    for s in spec.train + spec.validate:
        assert s.perturbations.torque_limit == LIMITS
