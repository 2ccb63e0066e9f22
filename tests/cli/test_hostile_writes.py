"""Issue 18, section 2: no data loss, nothing written outside the output folder, and a
refusal writes nothing.

Each test reproduces one probe of the hostile pass through the command line (in process,
in a temporary working folder) and checks the files on disk afterwards.
"""

from __future__ import annotations

import json
import os
import re
import tomllib
from pathlib import Path

import pytest

from fara_drake.cli import main
from fara_drake.errors import InputError
from fara_drake.output.results import check_output_dir

REPO = Path(__file__).resolve().parents[2]
EXAMPLE = REPO / "examples" / "pd_gravity.py"
SWEEP = (
    'base = "sinusoidal"\nmethods = ["A5"]\nduration = 2.0\n'
    '[[axis]]\nname = "q0[0]"\nvalues = [-0.2]\n'
)
TUNE = (
    'name = "t"\nmethods = ["A5"]\ntrials = 2\nobjectives = ["iae"]\n'
    'train = ["exponential"]\nduration = 2.0\n'
)
CALIBRATE = REPO / "scenarios" / "calibrate" / "lag.toml"


def tree(folder: Path) -> dict:
    """Every file below `folder` with its bytes (symlinks as their target)."""
    out = {}
    for path in sorted(folder.rglob("*")):
        if path.is_symlink():
            out[str(path.relative_to(folder))] = f"-> {os.readlink(path)}"
        elif path.is_file():
            out[str(path.relative_to(folder))] = path.read_bytes()
    return out


def one_line(capsys) -> str:
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "Traceback" not in err, err
    return err


# ------------------------------------------------------------------ reproduce, subfolders


def _reproduced(out: Path, tmp_path: Path) -> None:
    """`out` as reproduce leaves it: its parts moved in by reproduce's own swap."""
    from fara_drake.reproduce import _swap

    stage = tmp_path / "stage"
    for rel in (
        "REPORT.md",
        "tables/table2_rmse_exponential.csv",
        "figures/fig04_tracking_exponential.png",
        "runs/exponential-A5/metrics.json",
    ):
        (stage / rel).parent.mkdir(parents=True, exist_ok=True)
        (stage / rel).write_text(f"made by reproduce: {rel}\n")
    _swap(stage, out)


@pytest.mark.parametrize("sub", ["tables", "figures", "runs", "runs/exponential-A5"])
def test_reproduce_refuses_a_folder_whose_subfolder_holds_a_users_file(tmp_path, sub, capsys):
    """Probe: `reproduce --out rq` run twice deleted the user's rq/tables/mine.csv (and in
    figures/ and runs/); only a top-level file survived."""
    from fara_drake.reproduce import check_reproduce_dir

    out = tmp_path / "rq"
    _reproduced(out, tmp_path)
    (out / sub / "mine.csv").write_text("the user's own\n")
    before = tree(out)
    with pytest.raises(InputError, match=f"{sub}/mine.csv there was not made by reproduce"):
        check_reproduce_dir(out)
    assert main(["reproduce", "--quick", "--no-recordings", "--out", str(out)]) == 2
    assert "mine.csv" in one_line(capsys)
    assert tree(out) == before


def test_reproduce_lists_every_file_it_made_and_replaces_only_those(tmp_path):
    from fara_drake.reproduce import MANIFEST, _swap, check_reproduce_dir

    out = tmp_path / "rq"
    _reproduced(out, tmp_path)
    (out / "notes.txt").write_text("mine, at the top")
    listed = json.loads((out / MANIFEST).read_text())["files"]
    assert "tables/table2_rmse_exponential.csv" in listed
    assert "runs/exponential-A5/metrics.json" in listed
    check_reproduce_dir(out)  # only its own files in its folders: accepted
    stage = tmp_path / "stage2"
    (stage / "tables").mkdir(parents=True)
    (stage / "tables" / "new.csv").write_text("new\n")
    _swap(stage, out)
    assert sorted(p.name for p in (out / "tables").iterdir()) == ["new.csv"]
    assert (out / "notes.txt").read_text() == "mine, at the top"
    files = json.loads((out / MANIFEST).read_text())["files"]
    assert "tables/new.csv" in files and "tables/table2_rmse_exponential.csv" not in files
    assert "runs/exponential-A5/metrics.json" in files  # runs/ was not replaced
    check_reproduce_dir(out)


# ------------------------------------------------------------------ folders fara-drake made


def test_sweep_refuses_a_folder_it_did_not_make(tmp_path, monkeypatch, capsys):
    """Probe: `sweep s.toml --out mine` overwrote the user's mine/results.csv, exit 0."""
    monkeypatch.chdir(tmp_path)
    Path("s.toml").write_text(SWEEP)
    Path("mine").mkdir()
    Path("mine/results.csv").write_text("the user's own table\n")
    assert main(["sweep", "s.toml", "--out", "mine", "--jobs", "1"]) == 2
    assert "was not made by `fara-drake sweep`" in one_line(capsys)
    assert tree(tmp_path / "mine") == {"results.csv": b"the user's own table\n"}
    # Its own folder, or an empty one, is written (and a second run resumes it).
    Path("empty").mkdir()
    assert main(["sweep", "s.toml", "--out", "empty", "--jobs", "1"]) == 0
    assert main(["sweep", "s.toml", "--out", "empty", "--jobs", "1"]) == 0
    assert "1 already done" in capsys.readouterr().out


def test_tune_and_study_refuse_another_commands_folder(tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    Path("s.toml").write_text(SWEEP)
    Path("t.toml").write_text(TUNE)
    assert main(["sweep", "s.toml", "--out", "made", "--jobs", "1"]) == 0
    before = tree(tmp_path / "made")
    capsys.readouterr()
    assert main(["tune", "t.toml", "--out", "made", "--jobs", "1"]) == 2
    assert "was made by `fara-drake sweep`" in one_line(capsys)
    assert main(["study", "noise", "--out", "made"]) == 2
    assert "was made by `fara-drake sweep`" in one_line(capsys)
    assert tree(tmp_path / "made") == before


SAME_VALUE = [
    ("same-path", "q0[0]", "q0[0]", "q0[0]"),
    ("initial-error", "q0[0]", "initial_error[0]", "q0[0]"),
    ("list-and-element", "q0", "q0[1]", "q0"),
    ("parameter-and-element", "params.Hbar", "params.Hbar[1]", "params.A5.Hbar"),
    ("alias", "params.lambda", "params.lambda_", "params.A5.lambda_"),
    ("tde-delay-and-j", "perturbations.tde_delay", "params.j", "params.A5.j"),
]


@pytest.mark.parametrize(
    "first, second, shown", [c[1:] for c in SAME_VALUE], ids=[c[0] for c in SAME_VALUE]
)
def test_a_sweep_refuses_two_axes_that_set_one_value(
    tmp_path, monkeypatch, capsys, first, second, shown
):
    """Probe: with the same axis twice, or q0[0] beside initial_error[0], the first axis
    was silently dropped and the CSV labelled the wrong values."""
    monkeypatch.chdir(tmp_path)
    values = {
        "q0": ["[[-0.2, -0.1, 0.0]]"],
        "perturbations.tde_delay": ["[0.002]"],
        "params.j": ["[0.001]"],
        "params.lambda": ["[1.5]"],
        "params.lambda_": ["[1.6]"],
        "params.Hbar": ["[0.5]"],
    }
    axes = [
        f'[[axis]]\nname = "{name}"\nvalues = {values.get(name, [v])[0]}\n'
        for name, v in ((first, "[0.1, 0.2]"), (second, "[0.3]"))
    ]
    Path("s.toml").write_text(
        'base = "sinusoidal"\nmethods = ["A5"]\nduration = 2.0\n' + "".join(axes)
    )
    assert main(["sweep", "s.toml", "--out", "o", "--jobs", "1"]) == 2
    err = one_line(capsys)
    assert f"axis[1] {second!r}" in err and f"axis[0] {first!r}" in err and shown in err, err
    assert not Path("o").exists()


def test_a_plugin_named_by_its_path_is_tuned_inside_its_folder(tmp_path, monkeypatch, capsys):
    """Probe: tuning `/abs/ctl.py:make_controller` wrote `/abs/ctl.py:make_controller.toml`
    beside the plugin, outside its output folder, as invalid TOML (`[params./abs/...]`)."""
    work = tmp_path / "work"
    work.mkdir()
    monkeypatch.chdir(work)
    plugin = tmp_path / "plugins" / "ctl.py"
    plugin.parent.mkdir()
    plugin.write_text(EXAMPLE.read_text())
    name = f"{plugin}:make_controller"
    Path("t.toml").write_text(TUNE.replace('["A5"]', json.dumps([name, "A1"])))
    assert main(["tune", "t.toml", "--out", "o", "--jobs", "1"]) == 0
    assert sorted(p.name for p in plugin.parent.iterdir()) == ["ctl.py"]
    best = sorted((work / "o" / "best").iterdir())
    assert [p.name for p in best][0] == "A1.toml"
    assert re.fullmatch(r"ctl\.py_make_controller-[0-9a-f]{8}\.toml", best[1].name), best
    for path, method in zip(best, ["A1", name]):
        data = tomllib.loads(path.read_text())  # valid TOML, with the method's own table
        assert method in data["params"]
        capsys.readouterr()
        assert (
            main(
                [
                    "run",
                    "--case",
                    str(path),
                    "--controller",
                    method,
                    "--out",
                    str(work / "runs" / path.stem),
                ]
            )
            == 0
        ), capsys.readouterr().err
    outside = {p for p in tmp_path.rglob("*") if p.is_file()} - set(work.rglob("*"))
    assert outside == {plugin}


# ------------------------------------------------------------------ --out /


def test_the_root_folder_is_never_an_output():
    """Probe: sweep, tune, calibrate and study accepted `--out /`; only run refused it
    (because the root holds other files)."""
    with pytest.raises(InputError, match="is the file system's root"):
        check_output_dir("/", "--out")


@pytest.mark.parametrize(
    "argv",
    [
        ["sweep", "s.toml"],
        ["study", "noise"],
        ["tune", "t.toml"],
        ["calibrate", str(CALIBRATE)],
        ["run", "--case", "sinusoidal", "--controller", "A5"],
        ["reproduce", "--quick"],
    ],
    ids=lambda a: a[0],
)
def test_every_command_refuses_the_root_folder(tmp_path, monkeypatch, capsys, argv):
    with pytest.raises(InputError):
        check_output_dir("/", "--out")  # without this rule, the command below writes in /
    monkeypatch.chdir(tmp_path)
    Path("s.toml").write_text(SWEEP)
    Path("t.toml").write_text(TUNE)
    before = sorted(os.listdir("/"))
    assert main(argv + ["--out", "/"]) == 2
    assert "--out '/'" in one_line(capsys)
    assert sorted(os.listdir("/")) == before


# ------------------------------------------------------------------ a refusal writes nothing


@pytest.mark.parametrize("command, spec", [("tune", "t.toml"), ("calibrate", str(CALIBRATE))])
def test_a_refused_storage_leaves_no_output_folder(tmp_path, monkeypatch, capsys, command, spec):
    """Probe: a bad --storage left an empty results/tune/t (or results/calibrate/k)."""
    monkeypatch.chdir(tmp_path)
    Path("t.toml").write_text(TUNE)
    before = tree(tmp_path)
    assert main([command, spec, "--storage", "nosuch://host/db"]) == 2
    assert "--storage 'nosuch://host/db'" in one_line(capsys)
    assert (
        main(
            [
                command,
                spec,
                "--out",
                "given",
                "--storage",
                f"sqlite:///{tmp_path}/no/such/folder/x.db",
            ]
        )
        == 2
    )
    assert "--storage" in one_line(capsys)
    assert tree(tmp_path) == before and sorted(os.listdir(tmp_path)) == ["t.toml"]


def test_the_storage_check_of_a_new_file_creates_nothing(tmp_path):
    """B2: the check tries a file in the new database's folder (/proc refused it only when
    Optuna opened the database, after the --out folder was made) and leaves none."""
    from fara_drake.optimize.storage import check_storage

    check_storage(f"sqlite:///{tmp_path}/new.db")
    assert os.listdir(tmp_path) == []
    for url in ("sqlite:///:memory:", "sqlite:///", ""):  # A6, D6: they keep nothing
        with pytest.raises(InputError) as err:
            check_storage(url)
        assert str(err.value).startswith(f"--storage {url!r}: an ")


@pytest.mark.parametrize(
    "argv",
    [
        ["run", "--case", "sinusoidal", "--controller", "A5", "--duration", "2"],
        ["sweep", "s.toml", "--jobs", "1"],
    ],
    ids=lambda a: a[0],
)
def test_an_out_through_a_missing_folder_leaves_no_stray_folder(tmp_path, monkeypatch, argv):
    """Probe: `--out nonexist/../x` left a stray nonexist/."""
    monkeypatch.chdir(tmp_path)
    Path("s.toml").write_text(SWEEP)
    assert main(argv + ["--out", "nonexist/../x"]) == 0
    assert sorted(os.listdir(tmp_path)) == ["s.toml", "x"]


def test_an_out_that_is_a_symlink_is_written_through_and_kept(tmp_path, monkeypatch):
    """Probe: an --out that is a symlink left `.link.staging-*` beside it after success
    (the link itself was swapped out for a folder)."""
    monkeypatch.chdir(tmp_path)
    Path("real").mkdir()
    Path("link").symlink_to("real")
    run = ["run", "--case", "sinusoidal", "--controller", "A5", "--duration", "2", "--out", "link"]
    for _ in range(2):  # into an empty folder, then replacing the first run
        assert main(run) == 0
        assert sorted(os.listdir(tmp_path)) == ["link", "real"]
        assert Path("link").is_symlink() and os.readlink("link") == "real"
        names = set(os.listdir("real"))
        assert {"metrics.json", "timeseries.csv"} <= names, names
        assert not [n for n in names if n.startswith(".")], names  # no staging leftovers
