"""`fara-drake tune` end to end: a small tuning into an Optuna SQLite study, its resume,
the same on a Dask cluster, and the pieces (space, choice, spec errors) by hand."""

import json
import math
import re
from pathlib import Path

import numpy as np
import optuna
import pytest

from fara_drake.cli.main import main
from fara_drake.config.scenario import load_scenario
from fara_drake.controllers.params import ABOVE_ONE, AT_LEAST_ONE, POSITIVE, UNIT_OPEN, Rule
from fara_drake.errors import InputError
from fara_drake.optimize.tune.run import choose, load_spec, run_tune, spec_from_dict
from fara_drake.optimize.tune.space import default_bounds
from fara_drake.sim.simulation import simulate, simulate_stages

SMALL = """
name = "small"
methods = ["A1", "A5"]
trials = 4
objectives = ["iae"]
train = ["exponential"]
validate = ["sinusoidal"]
duration = 2.0
seed = 1
prune_at = [1.6]

[space.A5]
Hbar = [0.1, 2.0]
"""


def write(folder: Path, text=SMALL) -> Path:
    path = folder / "spec.toml"
    path.write_text(text)
    return path


def trials_of(db: Path, name: str):
    storage = f"sqlite:///{db}"
    return optuna.load_study(study_name=name, storage=storage).get_trials()


def counted(trials) -> int:
    return sum(
        t.state in (optuna.trial.TrialState.COMPLETE, optuna.trial.TrialState.PRUNED)
        for t in trials
    )


def snapshot(trials):
    return [
        (t.number, t.state.name, t.params, t.values, t.user_attrs.get("failure")) for t in trials
    ]


def iae_sum(out: Path) -> float:
    return float(np.sum(json.loads((out / "metrics.json").read_text())["iae"]))


def test_a_small_tuning_writes_a_study_runnable_gains_and_a_summary_then_resumes(tmp_path):
    spec, out = write(tmp_path), tmp_path / "out"
    assert main(["tune", str(spec), "--out", str(out), "--jobs", "2"]) == 0
    db = out / "study.db"
    before = {}
    for m in ("A1", "A5"):
        trials = trials_of(db, f"small-{m}")
        assert counted(trials) == 4
        assert trials[0].user_attrs["table1"] and trials[0].state.name == "COMPLETE"
        assert trials[0].params["C0" if m == "A1" else "Hbar[1]"] == (6.0 if m == "A1" else 0.8)
        before[m] = snapshot(trials)
    # Every best/<method>.toml runs from the command line, and its gains do at least as well
    # on train (faithfully, at the tuned horizon) as Table 1's.
    for m in ("A1", "A5"):
        best = out / "best" / f"{m}.toml"
        assert (
            main(
                [
                    "run",
                    "--case",
                    str(best),
                    "--controller",
                    m,
                    "--out",
                    str(tmp_path / f"best-{m}"),
                ]
            )
            == 0
        )
        assert (
            main(
                [
                    "run",
                    "--case",
                    "exponential",
                    "--controller",
                    m,
                    "--duration",
                    "2",
                    "--out",
                    str(tmp_path / f"table1-{m}"),
                ]
            )
            == 0
        )
        assert iae_sum(tmp_path / f"best-{m}") <= iae_sum(tmp_path / f"table1-{m}")
    summary = (out / "SUMMARY.md").read_text()
    figures = re.findall(r"!\[[^]]*\]\(([^)]+)\)", summary)
    assert figures and all((out / f).is_file() for f in figures)
    assert "ranking on the held-out scenario sinusoidal" in summary
    # A trial left running by an interrupted process is failed and queued again.
    study = optuna.load_study(study_name="small-A1", storage=f"sqlite:///{db}")
    stale = study.ask()
    stale.suggest_float("C0", 0.6, 60.0, log=True)
    assert main(["tune", str(spec), "--out", str(out), "--jobs", "2", "--trials", "6"]) == 0
    for m in ("A1", "A5"):
        trials = trials_of(db, f"small-{m}")
        assert counted(trials) == 6
        assert snapshot(trials)[: len(before[m])] == before[m]  # finished trials untouched
    a1 = trials_of(db, "small-A1")
    assert a1[stale.number].state.name == "FAIL"
    assert any(
        t.params.get("C0") == stale.params["C0"] and t.state.name != "FAIL"
        for t in a1[stale.number + 1 :]
    )


@pytest.mark.slow  # 33 s; Dask stays in the suite through the sweep (docs/testing.md)
def test_a_two_objective_tuning_on_a_dask_cluster(tmp_path):
    distributed = pytest.importorskip("dask.distributed")
    spec = write(
        tmp_path,
        SMALL.replace('["iae"]', '["iae", "chattering"]').replace(
            "prune_at = [1.6]\n", "population = 4\n"
        ),
    )
    out = tmp_path / "out"
    with distributed.LocalCluster(
        n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None
    ) as cluster:
        assert (
            main(["tune", str(spec), "--out", str(out), "--scheduler", cluster.scheduler_address])
            == 0
        )
    for m in ("A1", "A5"):
        trials = trials_of(out / "study.db", f"small-{m}")
        assert counted(trials) == 6 and all(
            len(t.values) == 2 for t in trials if t.state.name == "COMPLETE"
        )
        assert (out / "figures" / f"pareto_{m}.png").is_file()
        best = (out / "best" / f"{m}.toml").read_text()
        assert 'base = "exponential"' in best and f"[params.{m}]" in best
    assert (out / "figures" / "history.png").is_file()


def test_failed_runs_are_penalised_trials_not_a_crash(tmp_path):
    spec = spec_from_dict(
        {
            "name": "limits",
            "methods": ["A1"],
            "trials": 3,
            "duration": 2.0,
            "torque_limit": 1.0,
            "prune_at": [1.6],
        },
        source="limits",
    )
    result = run_tune(spec, tmp_path, jobs=1)
    r = result.methods["A1"]
    assert r.counts["failed"] == 3 and r.chosen_trial is None
    trials = trials_of(tmp_path / "study.db", "limits-A1")
    assert all(
        t.values == [math.inf] and "beyond the limit 1 N m" in t.user_attrs["failure"]
        for t in trials
    )


def test_paused_runs_equal_unpaused_ones():
    scenario = load_scenario("exponential").replace(duration=1.8)
    full = simulate(scenario, "A5")
    *parts, last = simulate_stages(scenario, "A5", horizons=[0.4, 1.6])
    assert [p.t[-1] for p in parts] == pytest.approx([0.4, 1.6])
    for key in ("t", "q", "v", "tau", "s"):
        assert np.array_equal(getattr(last, key), getattr(full, key))
        assert np.array_equal(getattr(parts[1], key), getattr(full, key)[:1601])


@pytest.mark.parametrize(
    "rule, d, expected",
    [
        (POSITIVE, 6.0, (0.6, 60.0, True)),  # a gain: a decade either side
        (ABOVE_ONE, 1.25, (1.025, 3.5, True)),  # 1 + (0.25/10 .. 0.25*10)
        (AT_LEAST_ONE, 6.0, (1.5, 51.0, True)),
        (UNIT_OPEN, 0.002, (0.0002, 0.02, True)),  # a width
        (UNIT_OPEN, 0.5, (0.05, 0.999, True)),  # capped below the open bound 1
        (Rule(low=1.0, high=2.0), 1.25, (1.001, 1.999, False)),  # an exponent: uniform
        (Rule(low=0.0, low_closed=True), 0.0, None),  # at its bound: not tuned
    ],
)
def test_default_bounds_follow_the_rules(rule, d, expected):
    bounds = default_bounds(rule, d)
    assert bounds == (None if expected is None else pytest.approx(expected))


def test_a_space_narrows_fixes_and_assembles_per_joint_gains():
    spec = spec_from_dict(
        {
            "methods": ["A5"],
            "space": {
                "A5": {"Hbar": [0.1, 2.0], "Hbar[2]": [0.1, 0.5], "a": 4.0, "lambda": [1.1, 2.0]}
            },
        }
    )
    space = spec.spaces["A5"]
    dims = {d.name: d for d in space.dimensions}
    assert (dims["Hbar[0]"].low, dims["Hbar[0]"].high) == (0.1, 2.0)
    assert (dims["Hbar[2]"].low, dims["Hbar[2]"].high) == (0.1, 0.5)
    assert "a" not in dims and space.fixed == {"a": 4.0}
    assert "j" not in dims and "P" not in dims  # timing, not gains
    values = {**space.table1(), "Hbar[1]": 1.5, "lambda": 1.7}
    overrides = space.overrides(values)
    assert overrides["Hbar"] == (0.4, 1.5, 0.2) and overrides["a"] == 4.0
    assert overrides["lambda"] == 1.7
    assert space.overrides(values, table1=True) == {}  # Table 1's trial runs the defaults


def test_the_choice_rule():
    # One objective: the lowest; a tie keeps Table 1 (key 0).
    assert choose({0: [2.0], 3: [1.0], 5: [1.5]}, 0, False) == 3
    assert choose({0: [1.0], 3: [1.0]}, 0, False) == 0
    # Several: the lowest first objective among points no worse than Table 1 on the others.
    points = {0: [2.0, 5.0], 1: [1.0, 6.0], 2: [1.5, 5.0], 3: [1.8, 1.0], 4: None}
    assert choose(points, 0, True) == 2
    assert choose({0: [2.0, 5.0], 1: [1.0, 6.0]}, 0, True) == 0
    assert choose({0: None, 1: None}, 0, True) is None


@pytest.mark.parametrize(
    "text, message",
    [
        ('methods = ["A9"]\n', "methods: controller = 'A9'"),
        ("speed = 1\n", "unknown field 'speed'"),
        ('objectives = ["rmse", "energy"]\n', "objectives: 'energy' is not one of"),
        ("trials = 0\n", "trials = 0: expected a whole number >= 1"),
        ("train = []\n", "train = []: expected a non-empty list"),
        ('train = ["nowhere.toml"]\n', "train: case = "),
        (
            'train = ["exponential"]\nvalidate = ["sinusoidal", "exponential"]\n',
            "'exponential' is also a train scenario; a held-out scenario must not be trained on",
        ),
        ("duration = 1.0\n", "duration = 1.0: must be a number of seconds above 1.5"),
        (
            'sampler = "nsga2"\n',
            "sampler = 'nsga2': with 1 objective it must be one of tpe, cmaes",
        ),
        ('objectives = ["iae", "rmse"]\npruner = "median"\n', "pruner = 'median'"),
        (
            "duration = 3.0\nprune_at = [1.0]\n",
            "prune_at = [1.0]: expected horizons (s) in [1.51, 3)",
        ),
        (
            'methods = ["A5"]\n[space.A5]\nHbar = [0.5, 2.0]\n',
            "space.A5.Hbar = [0.5, 2.0]: must contain Table 1's value 0.4",
        ),
        (
            'methods = ["A5"]\n[space.A5]\nalpha = [0.5, 1.5]\n',
            "0.5 breaks the rule 1 < alpha < 2",
        ),
        (
            'methods = ["A5"]\n[space.A5]\nzeta = [0.1, 1.0]\n',
            "A5 has no tunable parameter 'zeta'",
        ),
        ('methods = ["A5"]\n[space.A5]\nj = 0.002\n', "A5 has no tunable parameter 'j'"),
        ('methods = ["A1"]\n[space.A5]\na = 1.0\n', "space.A5: 'A5' is not one of the methods A1"),
        ('methods = ["A1"]\n[space.A1]\nC0 = -1.0\n', "A1: parameter C0 = -1 is out of range"),
    ],
)
def test_bad_specs_are_named(tmp_path, text, message, capsys):
    assert main(["tune", str(write(tmp_path, text)), "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err
    assert message in err and err.count("\n") == 1, err


def test_a_resumed_study_must_come_from_the_same_spec(tmp_path):
    spec = load_spec(write(tmp_path, 'methods = ["A1"]\nduration = 2.0\n'))
    other = load_spec(write(tmp_path, 'methods = ["A1"]\nduration = 2.5\n'))
    from fara_drake.optimize.tune.run import _MethodState, default_storage

    storage = default_storage(tmp_path)
    _MethodState.open(spec, "A1", storage)
    with pytest.raises(InputError, match=r"different spec \(duration.* changed\)"):
        _MethodState.open(other, "A1", storage)


def test_cma_es_samples_the_space(tmp_path):
    spec = spec_from_dict({"methods": ["A1"], "sampler": "cmaes"})
    from fara_drake.optimize.tune.run import _sampler

    study = optuna.create_study(sampler=_sampler(spec))
    dims = spec.spaces["A1"].dimensions
    for _ in range(4):
        trial = study.ask()
        x = [trial.suggest_float(d.name, d.low, d.high, log=d.log) for d in dims]
        study.tell(trial, float(np.sum(np.log(x) ** 2)))
    assert len(study.trials) == 4 and all(
        d.low <= v <= d.high for t in study.trials for d, v in zip(dims, t.params.values())
    )


def test_a_bad_storage_is_named_without_its_password(tmp_path, capsys):
    spec = str(write(tmp_path, 'methods = ["A1"]\nduration = 2.0\n'))
    assert main(["tune", spec, "--out", str(tmp_path / "o"), "--storage", "foo://bar"]) == 2
    assert "--storage 'foo://bar'" in capsys.readouterr().err
    url = "postgresql://user:secret@127.0.0.1:1/db"
    assert main(["tune", spec, "--out", str(tmp_path / "o"), "--storage", url]) == 2
    err = capsys.readouterr().err
    assert "--storage 'postgresql://user:***@127.0.0.1:1/db'" in err and "secret" not in err
