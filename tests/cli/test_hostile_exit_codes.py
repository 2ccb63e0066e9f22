"""Issue 18, section 2: the exit status says what happened (2 bad input, 1 divergence,
3 a controller's bug, 4 fara-drake's own), in one line.

Controllers that end their process run in a real `fara-drake` subprocess: one that calls
os._exit or segfaults would otherwise end the test run itself. The bad inputs of the table
run in process, each in a fresh working folder that must stay as it was.
"""

from __future__ import annotations

import ast
import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

from fara_drake.cli import main
from fara_drake.studies.sweep import read_table

REPO = Path(__file__).resolve().parents[2]
EXAMPLE = (REPO / "examples" / "pd_gravity.py").read_text()
URDF = (REPO / "models" / "fara_at2.urdf").read_text()
LINK2 = 'ixx="0.0375" ixy="0" ixz="0" iyy="0.0375" iyz="0" izz="0.0284"'
RUN = ["run", "--case", "exponential", "--controller", "A5", "--duration", "2"]


def plugin(folder: Path, where: str, code: str) -> str:
    """examples/pd_gravity.py with `code` run at import, in its factory or in its law."""
    source = "import ctypes, os, sys\n" + EXAMPLE.replace(
        "from __future__ import annotations\n", ""
    )
    if where == "import":
        source = source.replace("import ctypes, os, sys\n", f"import ctypes, os, sys\n{code}\n")
    elif where == "factory":
        source = source.replace(
            "    assert nominal.num_joints == num_joints\n",
            f"    assert nominal.num_joints == num_joints\n    {code}\n",
        )
    else:
        source = source.replace(
            "        n = len(self._kp)\n", f"        n = len(self._kp)\n        {code}\n"
        )
    path = folder / f"ctl_{where}_{abs(hash(code)) % 10**6}.py"
    path.write_text(source)
    return f"{path}:make_controller"


def fara_drake(*argv, cwd) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, "-m", "fara_drake.cli", *argv],
        cwd=cwd,
        capture_output=True,
        text=True,
        timeout=600,
    )


def one_line(err: str) -> str:
    assert err.count("\n") == 1 and "Traceback" not in err, err
    return err


# ------------------------------------------------------------------ controllers' bugs


def test_a_runtime_error_in_a_law_is_the_controllers_bug_not_a_divergence(tmp_path):
    """Probe: `raise RuntimeError` in a law exited 1, "diverged ... integrator failed"."""
    name = plugin(tmp_path, "law", "raise RuntimeError('boom')")
    done = fara_drake(
        *RUN[:3], "--controller", name, "--duration", "2", "--out", "o", cwd=tmp_path
    )
    assert done.returncode == 3, done.stderr
    err = one_line(done.stderr)
    assert "failed at t = 0.0000 s with RuntimeError: boom" in err and "diverged" not in err


CANCELLED = "raise type('Cancelled', (BaseException,), {})('custom')"  # a library's own kind
BASE_EXCEPTIONS = [
    ("law", CANCELLED, "failed at t = 0.0000 s with Cancelled: custom"),
    ("law", "raise GeneratorExit('g')", "failed at t = 0.0000 s with GeneratorExit: g"),
    ("factory", CANCELLED, "failed at t = 0.0000 s with Cancelled: custom"),
]


@pytest.mark.parametrize(
    "where, code, message", BASE_EXCEPTIONS, ids=["law-Cancelled", "law-GeneratorExit", "factory"]
)
def test_a_base_exception_from_a_plugin_is_the_controllers_bug(
    tmp_path, monkeypatch, capsys, where, code, message
):
    """Probe B1: a BaseException that is neither Exception, SystemExit nor
    KeyboardInterrupt, raised in a law or a factory, exited 1 with a 58-line traceback."""
    monkeypatch.chdir(tmp_path)
    name = plugin(tmp_path, where, code)
    assert main([*RUN[:3], "--controller", name, *RUN[5:], "--out", "o"]) == 3
    err = one_line(capsys.readouterr().err)
    assert message in err and "a bug in the control law" in err, err
    assert not (tmp_path / "o").exists()


def test_sweep_and_tune_record_a_base_exception_as_a_failure_and_go_on(tmp_path):
    """Probe B1: the same plugin aborted a sweep (no results.csv) and a tune with exit 1
    and a traceback; now a failed point and a failed, penalised trial."""
    name = plugin(tmp_path, "law", CANCELLED)
    (tmp_path / "s.toml").write_text(
        f'methods = ["A4", "{name}"]\nduration = 2.0\n'
        '[[axis]]\nname = "perturbations.noise_q"\nvalues = [0.0]\n'
    )
    done = fara_drake("sweep", "s.toml", "--out", "o", "--jobs", "1", cwd=tmp_path)
    assert done.returncode == 0 and "Traceback" not in done.stderr, done.stderr
    rows = {r["method"]: r for r in read_table(tmp_path / "o" / "results.csv")}
    assert rows["A4"]["status"] == "ok" and rows[name]["status"] == "error"
    assert "with Cancelled: custom" in rows[name]["error"]
    (tmp_path / "t.toml").write_text(
        f'methods = ["{name}"]\ntrials = 2\nobjectives = ["iae"]\ntrain = ["exponential"]\n'
        "duration = 2.0\n"
    )
    done = fara_drake("tune", "t.toml", "--out", "t", "--jobs", "1", cwd=tmp_path)
    assert done.returncode == 0 and "Traceback" not in done.stderr, done.stderr
    assert "failed ControllerFailure" in done.stdout + done.stderr
    summary = json.loads((tmp_path / "t" / "summary.json").read_text())
    assert summary["methods"][name]["counts"]["failed"] == 2


EXITS = [
    ("import", "sys.exit(0)", "called sys.exit(0) while its module was imported"),
    ("factory", "sys.exit(0)", "called sys.exit(0) while its factory ran"),
    ("law", "sys.exit(0)", "called sys.exit(0) while its law ran at t = 0.0000 s"),
    ("law", "os._exit(0)", "ended its process with exit status 0"),
    ("law", "ctypes.string_at(0)", "killed its process with SIGSEGV"),
]


@pytest.mark.parametrize(
    "where, code, message", EXITS, ids=[f"{w}-{c.split('(')[0]}" for w, c, _ in EXITS]
)
def test_a_controller_that_ends_its_process_exits_3_with_a_message(tmp_path, where, code, message):
    """Probe: sys.exit(0) at import, in the factory or in the law, and os._exit(0) in the
    law, exited 0 with no output; a SIGSEGV in the law gave -11 with no message."""
    name = plugin(tmp_path, where, code)
    done = fara_drake(
        *RUN[:3], "--controller", name, "--duration", "2", "--out", "o", cwd=tmp_path
    )
    assert done.returncode == 3, (done.returncode, done.stderr)
    assert message in one_line(done.stderr) and "never end the process" in done.stderr
    assert not (tmp_path / "o").exists()


def test_a_built_in_run_is_unchanged_by_its_own_process(tmp_path):
    """`run` simulates in a child process; what it writes is the in-process result."""
    from fara_drake.config.scenario import PAPER_CASES
    from fara_drake.sim import metrics
    from fara_drake.sim.simulation import simulate

    assert main(RUN + ["--out", str(tmp_path / "o")]) == 0

    record = json.loads((tmp_path / "o" / "metrics.json").read_text())
    here = metrics.compute(simulate(PAPER_CASES["exponential"].replace(duration=2.0), "A5"))
    assert record["rmse"] == list(here.rmse) and record["iae"] == list(here.iae)


def test_sweep_and_calibrate_report_a_controller_that_exits(tmp_path):
    """Probe: the same plugins exited 0 with no output in sweep and in calibrate."""
    at_import = plugin(tmp_path, "import", "sys.exit(0)")
    in_law = plugin(tmp_path, "law", "sys.exit(0)")
    axis = '[[axis]]\nname = "q0[0]"\nvalues = [-0.2]\n'
    for name in (at_import, in_law):
        (tmp_path / "s.toml").write_text(
            f'base = "exponential"\nmethods = ["{name}", "A5"]\nduration = 2.0\n{axis}'
        )
        done = fara_drake("sweep", "s.toml", "--out", "o", "--jobs", "1", cwd=tmp_path)
        if name == at_import:  # loading the spec imports the plugin: the sweep stops
            assert done.returncode == 3 and "while its module was imported" in done.stderr
            assert not (tmp_path / "o").exists()
            continue
        assert done.returncode == 0, done.stderr  # a failed point, recorded; the sweep goes on
        rows = {r["method"]: r for r in read_table(tmp_path / "o" / "results.csv")}
        assert rows["A5"]["status"] == "ok" and rows[name]["status"] == "error"
        assert "called sys.exit(0) while its law ran" in rows[name]["error"]
    (tmp_path / "c.toml").write_text(
        f'name = "k"\ntrials = 2\n[fit]\ncases = ["sinusoidal"]\n'
        f'methods = ["{at_import}"]\n[unknowns]\n'
        f'"actuators.lag[0]" = {{log = [0.0001, 0.1]}}\n'
    )
    done = fara_drake("calibrate", "c.toml", "--out", "k", cwd=tmp_path)
    assert done.returncode == 3 and "while its module was imported" in one_line(done.stderr)
    assert not (tmp_path / "k").exists()


# ------------------------------------------------------------------ bad input: exit 2


BIG = "1" + "0" * 400
SEED = 'base = "sinusoidal"\n[perturbations]\nnoise_q = 1e-5\nseed = {}\n'


def case(name, argv, *rest):
    """(name, argv, expect[, files]), or (name, argv, files, expect) after scenario()."""
    files, expect = rest if isinstance(rest[0], dict) else (rest[1:] or ({},)) + rest[:1]
    return pytest.param(argv, expect, files, id=name)


def scenario(text, *extra):
    return case_run("c.toml", *extra), {"c.toml": text}


def case_run(case_name, *extra):
    return ["run", "--case", case_name, "--controller", "A5", "--out", "o", *extra]


def urdf(text):
    return (
        case_run(
            "sinusoidal",
            "--duration",
            "2",
            "--urdf",
            "arm.urdf",
            "--joints",
            "joint1,joint2,joint3",
        ),
        {"arm.urdf": text},
    )


TUNE_NO_PARAMS = (
    'methods = ["noparams.py:make_controller"]\ntrials = 2\n'
    'objectives = ["iae"]\ntrain = ["exponential"]\nduration = 2.0\n'
)
NO_PARAMS = EXAMPLE.replace("make_controller.params = PDGravityParams\n", "")

BAD = [
    case(
        "400-digit-duration",
        *scenario(f'base = "sinusoidal"\nduration = {BIG}\n'),
        "duration = a 401-digit number: too large for a float",
    ),
    case("400-digit-q0", *scenario(f'base = "sinusoidal"\nq0 = [{BIG}, 0, 0]\n'), "q0[0]"),
    case(
        "400-digit-delay",
        *scenario(f'base = "sinusoidal"\n[sensors]\ndelay = {BIG}\n'),
        "sensors.delay = a 401-digit number: too large for a whole number field",
    ),
    case(
        "400-digit-param",
        case_run("sinusoidal", "--param", f"a={BIG}"),
        "A5: parameter a = a 401-digit number is too large",
    ),
    case(
        "400-digit-set",
        case_run("sinusoidal", "--set", f"disturbance.scale={BIG}"),
        "disturbance.scale",
    ),
    case(
        "5000-digit-integer",
        *scenario(f'base = "sinusoidal"\nduration = 1{"0" * 5000}\n'),
        "c.toml: not valid TOML here (Exceeds the limit (4300 digits)",
    ),
    case(
        "delay-1e20",
        *scenario('base = "sinusoidal"\n[sensors]\ndelay = 1e20\n'),
        "sensors.delay = a 21-digit number: too large for a whole number field",
    ),
    case(
        "delay-longer-than-the-run",
        *scenario('base = "sinusoidal"\n[sensors]\ndelay = 15001\n'),
        "sensors.delay = 15001 control periods: must be fewer than",
    ),
    case("sensor-delay-flag", case_run("sinusoidal", "--sensor-delay", BIG), "sensors.delay"),
    case(
        "control-period-1e-320",
        *scenario('base = "sinusoidal"\ncontrol_period = 1e-320\n'),
        "control_period = 1e-320: gives inf samples",
    ),
    case("seed-minus-1", *scenario(SEED.format(-1)), "perturbations.seed = -1: must be a whole"),
    case("seed-1e20", *scenario(SEED.format("1e20")), "perturbations.seed = a 21-digit number"),
    case("seed-2^64+1", *scenario(SEED.format(2**64 + 1)), "perturbations.seed"),
    case(
        "seed-2^32",
        *scenario(SEED.format(2**32)),
        "perturbations.seed = 4294967296: must be a whole number from 0 to 4294967295",
    ),
    case(
        "seed-flag",
        case_run("sinusoidal", "--noise-q", "1e-5", "--seed", "-1"),
        "perturbations.seed = -1",
    ),
    case(
        "seed-flag-big",
        case_run("sinusoidal", "--noise-q", "1e-5", "--seed", BIG),
        "perturbations.seed",
    ),
    case(
        "mass-scale-1e308",
        *scenario('base = "sinusoidal"\n[arm]\nmass_scale = [1e308]\n'),
        "arm.mass_scale[0] = 1e+308",
    ),
    case(
        "nested-arrays-4000",
        *scenario(f'base = "sinusoidal"\nx = {"[" * 4000}{"]" * 4000}\n'),
        "nested too deeply",
    ),
    case(
        "nested-tables-3000",
        *scenario('base = "sinusoidal"\nx = ' + "{a = " * 3000 + "1" + "}" * 3000 + "\n"),
        "nested too deeply",
    ),
    case("base-a-list", *scenario('base = ["sinusoidal"]\n'), "base = ['sinusoidal'] must be"),
    case(
        "tuned-plugin-without-params",
        ["tune", "t.toml", "--out", "o"],
        "takes no parameters (its factory has no `params` attribute), so it has nothing to tune",
        {"t.toml": TUNE_NO_PARAMS, "noparams.py": NO_PARAMS},
    ),
    case("out-is-the-working-folder", RUN + ["--out", "."], "--out '.': is the working folder"),
    case("out-holds-the-working-folder", RUN + ["--out", ".."], "--out '..': is the working"),
    case(
        "urdf-massless",
        *urdf(
            URDF.replace('<mass value="7.0"/>', '<mass value="0"/>').replace(
                LINK2, 'ixx="0" ixy="0" ixz="0" iyy="0" iyz="0" izz="0"'
            )
        ),
        "link 'link1' is moved by a joint, so its mass must be a finite number > 0 (kg), not 0",
    ),
    case(
        "urdf-lower-above-upper",
        *urdf(URDF.replace('lower="-2.0" upper="2.0"', 'lower="2.0" upper="-2.0"')),
        "joint 'joint2': limit lower = 2 exceeds upper = -2",
    ),
    case(
        "urdf-negative-mass",
        *urdf(URDF.replace('<mass value="7.0"/>', '<mass value="-7"/>')),
        "link 'link1' is moved by a joint, so its mass must be",
    ),
    case(
        "urdf-triangle",
        *urdf(URDF.replace(LINK2, 'ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.5"')),
        "break the triangle inequality",
    ),
    case(
        "urdf-negative-moment",
        *urdf(URDF.replace(LINK2, 'ixx="-0.01" ixy="0" ixz="0" iyy="0.02" iyz="0" izz="0.02"')),
        "negative principal moment",
    ),
]


@pytest.mark.parametrize("argv, expect, files", BAD)
def test_bad_input_exits_2_in_one_line_and_writes_nothing(
    tmp_path, monkeypatch, capsys, argv, expect, files
):
    """Probe: each of these exited 4 (an overflow inside numpy, Python or Drake), or 0 or
    1 with Drake's raw text for a URDF."""
    work = tmp_path / "work"
    work.mkdir()
    monkeypatch.chdir(work)
    for name, text in files.items():
        (work / name).write_text(text)
    before = sorted(os.listdir(tmp_path)), sorted(os.listdir(work))
    assert main(argv) == 2
    err = one_line(capsys.readouterr().err)
    assert err.startswith("fara-drake: error: ") and expect in err, err
    assert (sorted(os.listdir(tmp_path)), sorted(os.listdir(work))) == before


# ------------------------------------------------------------------ Ctrl-C while starting

# The command line, started as its console script starts it, that sends itself SIGINT
# the moment it begins to import one module: a deterministic early Ctrl-C.
INTERRUPTED_AT_IMPORT = """
import os, signal, sys
MODULE = sys.argv.pop(1)
class Hook:
    def find_spec(self, name, path=None, target=None):
        if name == MODULE:
            os.kill(os.getpid(), signal.SIGINT)
sys.meta_path.insert(0, Hook())
from fara_drake.cli import main
sys.exit(main())
"""
EARLY_RUN = ["run", "--case", "sinusoidal", "--controller", "A4", "--duration", "2"]


def default_sigint():  # a child of a shell's background job inherits SIGINT ignored
    import signal

    signal.signal(signal.SIGINT, signal.SIG_DFL)


def test_ctrl_c_while_the_command_line_starts_exits_130_in_one_line(tmp_path):
    """Probe B10: Ctrl-C in the first ~0.5 s exited 1 with `ImportError: initialization
    failed` (pydrake's import interrupted) or 130 with a KeyboardInterrupt traceback."""
    import signal
    import time

    started = []
    for module in ("fara_drake.cli.main", "pydrake", "pydrake.multibody.plant"):
        argv = [sys.executable, "-c", INTERRUPTED_AT_IMPORT, module, *EARLY_RUN]
        started.append((module, argv))
    script = Path(sys.executable).with_name("fara-drake")  # the console script itself
    if script.exists():
        started.append(("0.3 s after start", [str(script), *EARLY_RUN]))
    children = []
    for what, argv in started:
        out = tmp_path / f"o{len(children)}"
        child = subprocess.Popen(
            [*argv, "--out", str(out), "--no-figure"],
            cwd=tmp_path,
            stdout=subprocess.DEVNULL,
            stderr=subprocess.PIPE,
            text=True,
            preexec_fn=default_sigint,
        )
        children.append((what, child, out))
    time.sleep(0.3)
    if script.exists():
        children[-1][1].send_signal(signal.SIGINT)
    for what, child, out in children:
        err = child.communicate(timeout=120)[1]
        assert child.returncode == 130, (what, child.returncode, err)
        assert one_line(err) == "fara-drake: interrupted\n", (what, err)
        assert not out.exists(), what


def test_the_public_api_imports_on_first_use_and_is_the_same_objects():
    """The hold above needs `import fara_drake` to import no Drake; every name of the API
    is still there, the object of the module it comes from."""
    import importlib

    import fara_drake

    for name in fara_drake.__all__:
        module = importlib.import_module(f"fara_drake.{fara_drake.EXPORTS[name]}")
        expected = module if module.__name__.endswith(f".{name}") else getattr(module, name)
        assert getattr(fara_drake, name) is expected, name
    assert set(fara_drake.__all__) == set(fara_drake.EXPORTS) <= set(dir(fara_drake))
    with pytest.raises(AttributeError, match="no attribute 'nosuch'"):
        fara_drake.nosuch  # noqa: B018
    light = (
        "import sys, fara_drake, fara_drake.errors; "
        "print(sorted(m for m in sys.modules if m.split('.')[0] in ('pydrake', 'numpy')))"
    )
    done = subprocess.run([sys.executable, "-c", light], capture_output=True, text=True)
    assert done.returncode == 0 and done.stdout == "[]\n", done.stdout + done.stderr
    startup = ast.parse((REPO / "fara_drake" / "cli" / "startup.py").read_text())
    imported = {
        alias.name
        for node in ast.walk(startup)
        if isinstance(node, (ast.Import, ast.ImportFrom))
        for alias in node.names
    }
    assert imported == {"annotations", "signal"}  # cli/__init__ holds Ctrl-C right after it
