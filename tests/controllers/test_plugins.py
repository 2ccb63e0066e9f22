"""Your own controller: `module.path:factory`, `file.py:factory` and the entry-point group
`fara_drake.controllers`, through run, sweep and the Python API, beside A5."""

import json
import sys
import textwrap
from pathlib import Path

import numpy as np
import pytest

from fara_drake.cli.main import main
from fara_drake.config.scenario import PAPER_CASES
from fara_drake.controllers import get_method
from fara_drake.sim.simulation import simulate
from fara_drake.studies.sweep import load_spec, run_sweep

EXAMPLE = Path(__file__).resolve().parents[2] / "examples" / "pd_gravity.py"
FILE_NAME = f"{EXAMPLE}:make_controller"


def test_the_example_runs_from_the_command_line_with_its_parameters(tmp_path, capsys):
    out = tmp_path / "run"
    assert (
        main(
            [
                "run",
                "--case",
                "sinusoidal",
                "--controller",
                FILE_NAME,
                "--duration",
                "3",
                "--param",
                "kp=900",
                "--param",
                "kd=60",
                "--out",
                str(out),
            ]
        )
        == 0
    )
    record = json.loads((out / "metrics.json").read_text())
    assert record["params"] == {"kp": 900.0, "kd": 60.0}
    # PD + gravity compensation leaves an error set by d(t), friction and the 10 % model
    # error: a few mrad, far above A5's and far below an unstable loop's.
    assert 1e-4 < max(record["rmse"]) < 5e-3


def test_a_plugin_parameter_out_of_range_is_named(tmp_path, capsys):
    assert (
        main(
            [
                "run",
                "--case",
                "sinusoidal",
                "--controller",
                FILE_NAME,
                "--param",
                "kp=-1",
                "--out",
                str(tmp_path / "o"),
            ]
        )
        == 2
    )
    assert "PD+g: parameter kp = -1 is out of range" in capsys.readouterr().err


def test_a_plugin_beside_a5_in_a_sweep(tmp_path):
    spec_file = tmp_path / "spec.toml"
    spec_file.write_text(
        textwrap.dedent(f"""
        base = "exponential"
        methods = ["A5", "{FILE_NAME}"]
        duration = 2.0
        [[axis]]
        name = "disturbance.scale"
        values = [1.0, 2.0]
    """)
    )
    rows = run_sweep(load_spec(spec_file), tmp_path / "out", jobs=2)
    assert [r["status"] for r in rows] == ["ok"] * 4, [r["error"] for r in rows]
    by = {(r["method"], r["disturbance.scale"]): r for r in rows}
    # A doubled disturbance costs the PD loop, which has no disturbance estimate, more
    # than A5, whose TDE cancels it.
    pd = [by[(FILE_NAME, s)]["rmse1"] for s in (1.0, 2.0)]
    a5 = [by[("A5", s)]["rmse1"] for s in (1.0, 2.0)]
    assert pd[1] > 1.5 * pd[0] and max(a5) < 1e-3 * min(pd)


def test_a_module_path_and_the_python_api(monkeypatch):
    monkeypatch.syspath_prepend(str(EXAMPLE.parent.parent))
    run = simulate(
        PAPER_CASES["exponential"].replace(duration=2.0), "examples.pd_gravity:make_controller"
    )
    assert run.tau.shape == (2001, 3) and np.abs(run.e[-1]).max() < 1e-2


def test_an_entry_point_adds_a_method_by_name(tmp_path, monkeypatch):
    # An installed distribution, as pip would lay it out, registering the example.
    package = tmp_path / "pdg_plugin"
    package.mkdir()
    (package / "__init__.py").write_text(EXAMPLE.read_text())
    info = tmp_path / "pdg_plugin-1.0.dist-info"
    info.mkdir()
    (info / "METADATA").write_text("Metadata-Version: 2.1\nName: pdg-plugin\nVersion: 1.0\n")
    (info / "entry_points.txt").write_text(
        "[fara_drake.controllers]\nPDG = pdg_plugin:make_controller\n"
    )
    monkeypatch.syspath_prepend(str(tmp_path))
    assert get_method("PDG").params.__name__ == "PDGravityParams"
    assert (
        main(
            [
                "run",
                "--case",
                "exponential",
                "--controller",
                "PDG",
                "--duration",
                "2",
                "--out",
                str(tmp_path / "o"),
            ]
        )
        == 0
    )


@pytest.mark.parametrize(
    "source, message",
    [
        ("def make(**kw):\n    return 5\n", "returned int, not a Drake System"),
        (
            "from pydrake.systems.primitives import ConstantVectorSource\n"
            "def make(*, num_joints, **kw):\n"
            "    return ConstantVectorSource([0.0] * num_joints)\n",
            "needs an output port 'torque'",
        ),
        ("import no_such_module_anywhere\n", "cannot import"),
        ("x = 1\n", "has no 'make'"),
    ],
)
def test_a_broken_plugin_is_bad_input_with_one_line(tmp_path, source, message, capsys):
    plugin = tmp_path / "broken.py"
    plugin.write_text(source)
    assert (
        main(
            [
                "run",
                "--case",
                "exponential",
                "--controller",
                f"{plugin}:make",
                "--duration",
                "2",
                "--out",
                str(tmp_path / "o"),
            ]
        )
        == 2
    )
    err = capsys.readouterr().err
    assert message in err and err.count("\n") == 1, err
    assert not (tmp_path / "o").exists()


def test_a_bug_in_a_control_law_is_neither_divergence_nor_bad_input(tmp_path, capsys):
    plugin = tmp_path / "buggy.py"
    plugin.write_text(
        EXAMPLE.read_text().replace("tau = self._kp", "tau = self._kp * int('typo') + self._kp")
    )
    assert (
        main(
            [
                "run",
                "--case",
                "exponential",
                "--controller",
                f"{plugin}:make_controller",
                "--duration",
                "2",
                "--out",
                str(tmp_path / "o"),
            ]
        )
        == 3
    )
    err = capsys.readouterr().err
    assert "failed at t = 0.0000 s with ValueError" in err and "not a divergence" in err
    assert err.count("\n") == 1
    sys.modules.pop("fara_drake_user_buggy", None)


def test_code_digest_is_the_plugin_files_content_and_empty_for_the_built_ins(monkeypatch):
    import hashlib

    from fara_drake.controllers import METHODS, code_digest

    monkeypatch.syspath_prepend(str(EXAMPLE.parent.parent))
    expected = hashlib.sha256(EXAMPLE.read_bytes()).hexdigest()[:16]
    assert code_digest(FILE_NAME) == expected
    assert code_digest("examples.pd_gravity:make_controller") == expected
    assert {code_digest(m) for m in METHODS} == {""}
    assert code_digest("json:dumps") != expected and len(code_digest("json:dumps")) == 16
