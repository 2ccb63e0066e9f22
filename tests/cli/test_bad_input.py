"""Every promise kept under bad input and faults (issue 13).

The table: each bad input exits 2 with exactly one line on stderr that names the offending
field, with no traceback and no file written, before any simulation starts. Then one test
per reproduction of the issue's "Found" list: data loss, names that escape, a folder
holding two runs, the umask, leftovers, the divergence guard, sweeps that survive crashes,
Ctrl-C and orphaned processes.
"""

from __future__ import annotations

import json
import os
import re
import signal
import socket
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import numpy as np
import pytest

from fara_drake.cli.main import build_parser, main
from fara_drake.cli.reproduce import reproduce_out
from fara_drake.errors import ParameterError
from fara_drake.output.results import (
    check_output_dir,
    output_path,
    read_timeseries,
    replace_folder,
    safe_name,
)
from fara_drake.studies.sweep import read_table

REPO = Path(__file__).resolve().parents[2]
URDF = (REPO / "models" / "fara_at2.urdf").read_text()
PD = f"{REPO / 'examples' / 'pd_gravity.py'}:make_controller"
RUN = ["run", "--case", "sinusoidal", "--controller", "A5", "--duration", "2"]
RUN_A1 = [("A1" if a == "A5" else a) for a in RUN]
SWEEP = 'base = "sinusoidal"\nmethods = ["A5"]\nduration = 2.0\n'
TUNE = (
    'methods = ["A5"]\ntrials = 2\nobjectives = ["iae"]\ntrain = ["exponential"]\nduration = 2.0\n'
)
BIG_GRID = (
    SWEEP
    + "".join(
        f'[[axis]]\nname = "q0[{j}]"\nvalues = [{", ".join(str(i * 1e-6) for i in range(250))}]\n'
        for j in range(3)
    )
    + (
        f'[[axis]]\nname = "disturbance.scale"\n'
        f"values = [{', '.join(str(1 + i) for i in range(250))}]\n"
    )
)
NO_BASE_URDF = '<robot name="x"><link name="a"/></robot>\n'
UNACTUATED_URDF = URDF[: URDF.index('  <transmission name="joint3_trans">')] + "</robot>\n"
PRISMATIC_URDF = URDF.replace(
    '<joint name="joint3" type="revolute">', '<joint name="joint3" type="floating">'
)
BINARY = bytes(range(256)) * 8
ONE_URDF = (  # one revolute joint, range [-1, 1], actuated
    '<robot name="r"><link name="base"/><link name="l1"><inertial><mass value="1"/>'
    '<origin xyz="0 0 0.5"/><inertia ixx="0.1" iyy="0.1" izz="0.01" ixy="0" ixz="0" iyz="0"/>'
    '</inertial></link><joint name="j1" type="revolute"><parent link="base"/>'
    '<child link="l1"/><axis xyz="0 1 0"/><limit lower="-1" upper="1" effort="50" '
    'velocity="3"/></joint><transmission name="t1"><type>SimpleTransmission</type>'
    '<joint name="j1"/><actuator name="a1"><mechanicalReduction>1</mechanicalReduction>'
    "</actuator></transmission></robot>\n"
)
ARM = ["arm", "one.urdf"]


def case(category, name, argv, expect, files=None):
    return pytest.param(argv, expect, files or {}, id=f"{category}:{name}")


CASES = [
    # ------------------------------------------------------------------ CLI flags
    case("cli", "controller", ["run", "--case", "sinusoidal", "--controller", "A9"], "controller"),
    case("cli", "case", ["run", "--case", "nowhere.toml", "--controller", "A5"], "case"),
    case(
        "cli",
        "case-dir",
        ["run", "--case", "adir", "--controller", "A5"],
        "case",
        {"adir/keep.txt": "x"},
    ),
    case("cli", "duration-negative", RUN[:-1] + ["-3"], "duration"),
    case("cli", "duration-nan", RUN[:-1] + ["nan"], "duration"),
    case("cli", "duration-inf", RUN[:-1] + ["inf"], "duration"),
    case("cli", "duration-short", RUN[:-1] + ["1"], "duration"),
    case("cli", "duration-huge", RUN[:-1] + ["1e9"], "duration"),
    case("cli", "duration-hours", RUN[:-1] + ["5e4"], "duration"),
    case("cli", "param-range", RUN + ["--param", "a=-1"], "parameter a"),
    case("cli", "param-nan", RUN + ["--param", "a=nan"], "parameter a"),
    case("cli", "param-unknown", RUN + ["--param", "nosuch=1"], "nosuch"),
    case(
        "cli",
        "param-overflow",
        RUN + ["--param", "a=1e308"],
        "A5: its first torque (t = 0) on joint 1 is not finite, with a = 1e+308 (default 6)",
    ),
    case("cli", "param-syntax", RUN + ["--param", "a"], "--param"),
    case("cli", "uncertainty-1e308", RUN_A1 + ["--uncertainty", "1e308"], "model_uncertainty"),
    case("cli", "uncertainty-zero", RUN_A1 + ["--uncertainty", "0"], "model_uncertainty"),
    case("cli", "uncertainty-nan", RUN_A1 + ["--uncertainty", "nan"], "model_uncertainty"),
    case("cli", "uncertainty-model-free", RUN + ["--uncertainty", "0.8"], "--uncertainty"),
    case("cli", "tde-delay-without-tde", RUN_A1 + ["--tde-delay", "0.002"], "--tde-delay"),
    case("cli", "noise-negative", RUN + ["--noise-q", "-1"], "perturbations.noise_q"),
    case("cli", "noise-1e308", RUN + ["--noise-q", "1e308"], "perturbations.noise_q"),
    case("cli", "noise-v-inf", RUN + ["--noise-v", "inf"], "perturbations.noise_v"),
    case("cli", "payload-1e308", RUN + ["--payload", "1e308"], "perturbations.payload"),
    case("cli", "torque-limit-zero", RUN + ["--torque-limit", "0"], "perturbations.torque_limit"),
    case(
        "cli", "torque-limit-count", RUN + ["--torque-limit", "1,2"], "perturbations.torque_limit"
    ),
    case("cli", "torque-limit-words", RUN + ["--torque-limit", "a,b"], "--torque-limit"),
    case("cli", "tde-delay-long", RUN + ["--tde-delay", "1e5"], "perturbations.tde_delay"),
    case("cli", "tde-delay-fraction", RUN + ["--tde-delay", "0.0015"], "parameter j"),
    case("cli", "tde-delay-zero", RUN + ["--tde-delay", "0"], "--tde-delay 0: the TDE delay j"),
    case("cli", "disturbance-1e308", RUN + ["--disturbance-scale", "1e308"], "disturbance.scale"),
    case("cli", "seed", RUN + ["--seed", "1.5"], "--seed"),
    case("cli", "joints-empty", RUN + ["--joints", ","], "--joints"),
    case("cli", "jobs-zero", ["sweep", "s.toml", "--jobs", "0"], "--jobs", {"s.toml": SWEEP}),
    case("cli", "jobs-huge", ["sweep", "s.toml", "--jobs", "100000"], "--jobs", {"s.toml": SWEEP}),
    case("cli", "set-syntax", RUN + ["--set", "duration"], "--set"),
    case("cli", "set-unknown", RUN + ["--set", "nosuch=1"], "nosuch"),
    case("cli", "set-index", RUN + ["--set", "q0[5]=0.1"], "q0"),
    case(  # probe B11: exited 1, "diverged at t = 0.0000 s"
        "cli",
        "v0-beyond-guard",
        RUN + ["--set", "v0=[100.0,0,0]"],
        "v0[0] = 100: joint 1's speed is beyond the divergence guard's limit 50 rad/s "
        "(limits.velocity_factor = 10 x its velocity limit 5 rad/s) (the run would stop at once)",
    ),
    case(
        "cli",
        "v0-beyond-fixed-guard",
        RUN + ["--set", "limits.stop=false", "--set", "v0=[0,-2000.0,0]"],
        "v0[1] = -2000: joint 2's speed is beyond the divergence guard's limit 1000 rad/s (the",
    ),
    case(
        "cli",
        "max-step-zero",
        RUN + ["--set", "simulator.max_step_size=0"],
        "simulator.max_step_size",
    ),
    case("cli", "min-step-above-max", RUN + ["--set", "min_step_size=1e-3"], "min_step_size"),
    case(
        "cli",
        "scheme",
        RUN + ["--set", "simulator.integration_scheme=nope"],
        "simulator.integration_scheme",
    ),
    case(
        "cli",
        "error-control-ignored",
        RUN
        + [
            "--set",
            "simulator.use_error_control=true",
            "--set",
            "simulator.integration_scheme=explicit_euler",
        ],
        "simulator.use_error_control",
    ),
    case(
        "cli",
        "accuracy-1e-300",
        RUN + ["--set", "simulator.use_error_control=true", "--set", "simulator.accuracy=1e-300"],
        "simulator.accuracy",
    ),
    case(
        "cli",
        "publish-every-step",
        RUN + ["--set", "simulator.publish_every_time_step=true"],
        "simulator.publish_every_time_step",
    ),
    case(
        "cli",
        "realtime-rate",
        RUN + ["--set", "simulator.target_realtime_rate=1e-6"],
        "simulator.target_realtime_rate",
    ),
    case("cli", "control-period-tiny", RUN + ["--set", "control_period=1e-9"], "control_period"),
    case(
        "cli",
        "control-period-long",
        RUN[:-1] + ["3", "--set", "control_period=5"],
        "control_period",
    ),
    case("cli", "viscous-1e308", RUN + ["--set", "friction.viscous=1e308"], "friction.viscous"),
    case(
        "cli",
        "coulomb-width",
        RUN + ["--set", "friction.coulomb_width=1e-320"],
        "friction.coulomb_width",
    ),
    case("cli", "reference-frequency", RUN + ["--set", "reference.frequency=1e200"], "reference"),
    case(
        "cli",
        "amplitude-rows",
        RUN + ["--set", "disturbance.amplitudes=[[1.0,2.0],[1.0,1.0]]"],
        "disturbance.amplitudes",
    ),
    case("cli", "out-is-a-file", RUN + ["--out", "afile"], "--out", {"afile": "x"}),
    case("cli", "out-under-a-file", RUN + ["--out", "afile/sub"], "--out", {"afile": "x"}),
    case("cli", "out-name-too-long", RUN + ["--out", "x" * 300], "--out"),
    case("cli", "out-path-too-long", RUN + ["--out", "/".join(["y" * 200] * 25)], "--out"),
    case("cli", "out-read-only", RUN + ["--out", "{ro}/x"], "--out"),
    case("cli", "out-foreign-files", RUN + ["--out", "mine"], "--out", {"mine/notes.txt": "x"}),
    case("cli", "urdf-missing", RUN + ["--urdf", "none.urdf"], "arm.urdf"),
    case("cli", "urdf-binary", RUN + ["--urdf", "b.urdf"], "arm.urdf", {"b.urdf": BINARY}),
    case("cli", "urdf-not-xml", RUN + ["--urdf", "t.urdf"], "arm.urdf", {"t.urdf": "not xml\n"}),
    case("cli", "urdf-a-folder", RUN + ["--urdf", "adir"], "arm.urdf", {"adir/keep.txt": "x"}),
    case("cli", "plugin-missing", RUN[:3] + ["--controller", "none.py:f"], "controller"),
    case(
        "cli",
        "plugin-binary",
        RUN[:3] + ["--controller", "b.py:f"],
        "controller",
        {"b.py": BINARY},
    ),
    case(
        "cli",
        "plugin-attribute",
        RUN[:3] + ["--controller", PD.replace(":make", ":nomake")],
        "controller",
    ),
    case("cli", "study-name", ["study", "fly"], "study"),
    case("cli", "study-samples", ["study", "noise", "--samples", "5"], "--samples"),
    case(
        "cli",
        "reproduce-foreign",
        ["reproduce", "--quick", "--out", "results"],
        "--out",
        {"results/runs/exponential-CTC/metrics.json": "{}"},
    ),
    case(
        "cli",
        "reproduce-out-file",
        ["reproduce", "--quick", "--out", "afile"],
        "--out",
        {"afile": "x"},
    ),
    case(
        "cli",
        "update-readme",
        ["reproduce", "--quick", "--out", "r", "--update-readme", "no.md"],
        "--update-readme",
    ),
    *(  # B6: a README without a whole marker block was refused after the 24 s of work
        case(
            "cli",
            f"update-readme-{name}",
            ["reproduce", "--quick", "--no-recordings", "--out", "o4", "--update-readme", "h.md"],
            "--update-readme 'h.md': no <!-- headline:start --> ... <!-- headline:end --> "
            "block to replace",
            {"h.md": text},
        )
        for name, text in [
            ("no-end", "# mine\n<!-- headline:start -->\nno end marker\n"),
            ("end-first", "<!-- headline:end -->\n<!-- headline:start -->\n"),
        ]
    ),
    # B5, D7: every --scheduler refusal comes before the --out folder (and its marker)
    *(
        case("cli", f"{command}-scheduler-{name}", argv + ["--scheduler", address], expect, files)
        for command, argv, files in [
            ("sweep", ["sweep", "s.toml", "--out", "o"], {"s.toml": SWEEP}),
            ("study", ["study", "noise", "--out", "o"], {}),
            ("tune", ["tune", "t.toml", "--out", "o"], {"t.toml": TUNE}),
        ]
        for name, address, expect in [
            (
                "no-port",
                "tcp://localhost",
                "--scheduler 'tcp://localhost': not a scheduler address (missing port number",
            ),
            ("empty", "", "--scheduler '': an empty address is not a Dask scheduler"),
        ]
    ),
    *(
        case(
            "cli",
            f"sweep-scheduler-{address}",
            ["sweep", "s.toml", "--scheduler", address],
            f"--scheduler {address!r}: not a scheduler address (",
            {"s.toml": SWEEP},
        )
        for address in [
            "tcp://",
            "inproc://x",
            "ucx://h:1",
            "http://h:1",
            "tls://h:1",
            "scheduler.json",
        ]
    ),
    # -------------------------------------------------------------- TOML scenarios
    case(
        "toml",
        "not-toml",
        ["run", "--case", "c.toml", "--controller", "A5"],
        "c.toml",
        {"c.toml": "duration = \n"},
    ),
    case(
        "toml",
        "binary",
        ["run", "--case", "c.toml", "--controller", "A5"],
        "c.toml",
        {"c.toml": BINARY},
    ),
    case(
        "toml",
        "unknown-field",
        ["run", "--case", "c.toml", "--controller", "A5"],
        "speed",
        {"c.toml": 'base = "sinusoidal"\nspeed = 1\n'},
    ),
    case(
        "toml",
        "base-link",
        ["run", "--case", "c.toml", "--controller", "A1"],
        "arm.base_link",
        {"c.toml": 'base = "sinusoidal"\nduration = 2.0\n[arm]\nbase_link = "nope"\n'},
    ),
    case(
        "toml",
        "tip-link",
        ["run", "--case", "c.toml", "--controller", "A1"],
        "arm.tip_link",
        {"c.toml": 'base = "sinusoidal"\nduration = 2.0\n[arm]\ntip_link = "nope"\n'},
    ),
    case(
        "toml",
        "disturbance-1e308",
        ["run", "--case", "c.toml", "--controller", "A1"],
        "disturbance.scale",
        {"c.toml": 'base = "sinusoidal"\nduration = 2.0\n[disturbance]\nscale = 1e308\n'},
    ),
    case(
        "toml",
        "duration-true",
        ["run", "--case", "c.toml", "--controller", "A5"],
        "duration",
        {"c.toml": 'base = "sinusoidal"\nduration = true\n'},
    ),
    case(
        "toml",
        "q0-nan",
        ["run", "--case", "c.toml", "--controller", "A5"],
        "q0",
        {"c.toml": 'base = "sinusoidal"\nq0 = [nan, 0.0, 0.0]\n'},
    ),
    case(  # probe A5: the last q0 was taken silently
        "toml",
        "yaml-duplicate-key",
        ["run", "--case", "y.yaml", "--controller", "A5", "--duration", "2"],
        "y.yaml: line 3: key 'q0' is given twice (first on line 2); give each key once",
        {"y.yaml": "base: sinusoidal\nq0: [0.3, -0.2, -0.9]\nq0: [0.1, 0.1, 0.1]\n"},
    ),
    case(
        "toml",
        "yaml-duplicate-nested-key",
        ["run", "--case", "y.yaml", "--controller", "A5", "--duration", "2"],
        "y.yaml: line 4: key 'kind' is given twice (first on line 3)",
        {"y.yaml": "base: sinusoidal\nreference:\n  kind: sinusoidal\n  kind: exponential\n"},
    ),
    case(
        "toml",
        "v0-length",
        ["run", "--case", "c.toml", "--controller", "A5"],
        "v0",
        {"c.toml": 'base = "sinusoidal"\nv0 = [0.0]\n'},
    ),
    case(
        "toml",
        "min-step",
        ["run", "--case", "c.toml", "--controller", "A5"],
        "min_step_size",
        {"c.toml": 'base = "sinusoidal"\nmin_step_size = 0.01\n'},
    ),
    case(
        "toml",
        "accuracy",
        ["run", "--case", "c.toml", "--controller", "A5"],
        "simulator.accuracy",
        {
            "c.toml": 'base = "sinusoidal"\n[simulator]\n'
            "use_error_control = true\naccuracy = 1e-300\n"
        },
    ),
    case(
        "toml",
        "param-range",
        ["run", "--case", "c.toml", "--controller", "A2"],
        "theta2",
        {"c.toml": 'base = "sinusoidal"\n[params.A2]\ntheta2 = 2.5\n'},
    ),
    case(
        "toml",
        "name-empty",
        ["run", "--case", "c.toml", "--controller", "A5"],
        "name",
        {"c.toml": 'base = "sinusoidal"\nname = ""\n'},
    ),
    case(
        "toml",
        "reference-kind",
        ["run", "--case", "c.toml", "--controller", "A5"],
        "reference.kind",
        {"c.toml": 'base = "sinusoidal"\n[reference]\nkind = "x"\n'},
    ),
    case(
        "toml",
        "payload-negative",
        ["run", "--case", "c.toml", "--controller", "A5"],
        "perturbations.payload",
        {"c.toml": 'base = "sinusoidal"\n[perturbations]\npayload = -1\n'},
    ),
    case(
        "toml",
        "rate-unused",
        ["run", "--case", "c.toml", "--controller", "A5"],
        "reference.rate",
        {"c.toml": 'base = "sinusoidal"\n[reference]\nrate = 5.0\n'},
    ),
    case(
        "toml",
        "reference-rate",
        ["run", "--case", "c.toml", "--controller", "A5"],
        "reference",
        {"c.toml": 'base = "exponential"\nduration = 2.0\n[reference]\nrate = -1e3\n'},
    ),
    # ---------------------------------------------------------------------- URDFs
    case(
        "urdf",
        "no-base-link",
        ["run", "--case", "c.toml", "--controller", "A5"],
        "no moving joint",
        {"c.toml": 'base = "sinusoidal"\n[arm]\nurdf = "a.urdf"\n', "a.urdf": NO_BASE_URDF},
    ),
    case(
        "urdf",
        "not-xml",
        ["run", "--case", "c.toml", "--controller", "A5"],
        "arm.urdf",
        {"c.toml": 'base = "sinusoidal"\n[arm]\nurdf = "a.urdf"\n', "a.urdf": "<robot"},
    ),
    case(
        "urdf",
        "binary",
        ["run", "--case", "c.toml", "--controller", "A5"],
        "arm.urdf",
        {"c.toml": 'base = "sinusoidal"\n[arm]\nurdf = "a.urdf"\n', "a.urdf": BINARY},
    ),
    case(
        "urdf",
        "wrong-joints",
        ["run", "--case", "c.toml", "--controller", "A5"],
        "arm.joints",
        {
            "c.toml": 'base = "sinusoidal"\n[arm]\nurdf = "a.urdf"\njoints = ["j1", "j2", "j3"]\n',
            "a.urdf": URDF,
        },
    ),
    case(
        "urdf",
        "six-joints-three-refs",
        RUN + ["--urdf", "package://fara_drake/fara_at2_6dof.urdf"],
        "reference",
    ),
    case("urdf", "empty", RUN + ["--urdf", "e.urdf"], "arm.urdf", {"e.urdf": ""}),
    case("urdf", "a-toml-file", RUN + ["--urdf", "e.toml"], "arm.urdf", {"e.toml": "a = 1\n"}),
    case(
        "urdf",
        "unactuated-joint",
        RUN + ["--urdf", "u.urdf"],
        "arm.urdf",
        {"u.urdf": UNACTUATED_URDF},
    ),
    case(
        "urdf",
        "floating-joint",
        RUN + ["--urdf", "f.urdf"],
        "arm.urdf",
        {"f.urdf": PRISMATIC_URDF},
    ),
    case(
        "urdf",
        "weak-in-a-sweep",
        ["sweep", "s.toml"],
        "no moving joint",
        {
            "s.toml": SWEEP.replace('"sinusoidal"', '"c.toml"'),
            "a.urdf": NO_BASE_URDF,
            "c.toml": 'base = "sinusoidal"\n[arm]\nurdf = "a.urdf"\n',
        },
    ),
    case(
        "urdf",
        "arm-over-a-users-file",
        ARM + ["--write-scenario", "mine.toml"],
        "--write-scenario 'mine.toml': an existing file that `fara-drake arm` did not write",
        {"one.urdf": ONE_URDF, "mine.toml": "my hand-written scenario\n"},
    ),
    case(
        "urdf",
        "arm-scenario-a-folder",
        ARM + ["--write-scenario", "adir"],
        "--write-scenario 'adir': is a folder",
        {"one.urdf": ONE_URDF, "adir/keep.txt": "x"},
    ),
    case("urdf", "arm-no-joint", ["arm", "a.urdf"], "no moving joint", {"a.urdf": NO_BASE_URDF}),
    case(
        "urdf",
        "arm-every-joint-held",
        ARM + ["--hold", "j1=0.1"],
        "no moving joint",
        {"one.urdf": ONE_URDF},
    ),
    case(
        "urdf",
        "arm-held-outside-its-range",
        ARM + ["--hold", "j1=2", "--write-scenario", "s.toml"],
        "arm.hold[0] = 'j1=2': 2 rad is outside the range [-1.00, 1.00] of joint 'j1'",
        {"one.urdf": ONE_URDF},
    ),
    case(
        "urdf",
        "arm-held-twice",
        ARM + ["--hold", "j1=0.1", "--hold", "j1=0.2"],
        "joint 'j1' is listed twice",
        {"one.urdf": ONE_URDF},
    ),
    # ---------------------------------------------------------------- sweep specs
    case("sweep", "axis-5", ["sweep", "s.toml"], "axis", {"s.toml": SWEEP + "axis = 5\n"}),
    case(
        "sweep",
        "axis-name-5",
        ["sweep", "s.toml"],
        "name",
        {"s.toml": SWEEP + "[[axis]]\nname = 5\nvalues = [1]\n"},
    ),
    case(
        "sweep",
        "range-inf",
        ["sweep", "s.toml"],
        "range",
        {
            "s.toml": SWEEP
            + 'samples = 2\n[[axis]]\nname = "disturbance.scale"\nrange = [0, inf]\n'
        },
    ),
    case(
        "sweep",
        "range-reversed",
        ["sweep", "s.toml"],
        "range",
        {"s.toml": SWEEP + 'samples = 2\n[[axis]]\nname = "disturbance.scale"\nrange = [2, 1]\n'},
    ),
    case(
        "sweep",
        "range-overflow",
        ["sweep", "s.toml"],
        "range",
        {"s.toml": SWEEP + 'samples = 2\n[[axis]]\nname = "q0[0]"\nrange = [-1e308, 1e308]\n'},
    ),
    case("sweep", "spec-is-a-folder", ["sweep", "s.toml"], "s.toml", {"s.toml/keep.txt": "x"}),
    case("sweep", "spec-missing", ["sweep", "none.toml"], "none.toml"),
    case("sweep", "spec-binary", ["sweep", "s.toml"], "s.toml", {"s.toml": BINARY}),
    case(
        "sweep",
        "duration-true",
        ["sweep", "s.toml"],
        "duration",
        {"s.toml": SWEEP.replace("duration = 2.0", "duration = true")},
    ),
    case(
        "sweep",
        "methods-string",
        ["sweep", "s.toml"],
        "methods",
        {"s.toml": SWEEP.replace('["A5"]', '"A5"')},
    ),
    case(
        "sweep",
        "methods-unknown",
        ["sweep", "s.toml"],
        "methods",
        {"s.toml": SWEEP.replace('["A5"]', '["A9"]')},
    ),
    case(
        "sweep",
        "samples-1e12",
        ["sweep", "s.toml"],
        "samples",
        {"s.toml": SWEEP + 'samples = 1000000000000\n[[axis]]\nname = "q0[0]"\nrange = [0, 1]\n'},
    ),
    case(
        "sweep",
        "samples-negative",
        ["sweep", "s.toml"],
        "samples",
        {"s.toml": SWEEP + "samples = -1\n"},
    ),
    case("sweep", "grid-4e9", ["sweep", "s.toml"], "disturbance.scale", {"s.toml": BIG_GRID}),
    case(
        "sweep",
        "hours-of-work",
        ["sweep", "s.toml"],
        "--yes",
        {"s.toml": SWEEP + 'samples = 100000\n[[axis]]\nname = "q0[0]"\nrange = [0, 1]\n'},
    ),
    case(
        "sweep",
        "value-nan",
        ["sweep", "s.toml"],
        "disturbance.scale",
        {"s.toml": SWEEP + '[[axis]]\nname = "disturbance.scale"\nvalues = [1.0, nan]\n'},
    ),
    case(
        "sweep",
        "value-string",
        ["sweep", "s.toml"],
        "perturbations.noise_q",
        {"s.toml": SWEEP + '[[axis]]\nname = "perturbations.noise_q"\nvalues = [0.0, "x"]\n'},
    ),
    case(
        "sweep", "unknown-field", ["sweep", "s.toml"], "speed", {"s.toml": SWEEP + "speed = 1\n"}
    ),
    case("sweep", "name-empty", ["sweep", "s.toml"], "name", {"s.toml": SWEEP + 'name = ""\n'}),
    case(
        "sweep",
        "base-number",
        ["sweep", "s.toml"],
        "base",
        {"s.toml": SWEEP.replace('base = "sinusoidal"', "base = 5")},
    ),
    case(
        "sweep",
        "base-link",
        ["sweep", "s.toml"],
        "arm.base_link",
        {
            "s.toml": SWEEP.replace('"sinusoidal"', '"c.toml"'),
            "c.toml": 'base = "sinusoidal"\n[arm]\nbase_link = "nope"\n',
        },
    ),
    case("sweep", "seed-string", ["sweep", "s.toml"], "seed", {"s.toml": SWEEP + 'seed = "x"\n'}),
    case(
        "sweep",
        "out-is-a-file",
        ["sweep", "s.toml", "--out", "afile"],
        "--out",
        {"s.toml": SWEEP, "afile": "x"},
    ),
    # ------------------------------------------------------------------ tuning specs
    case("tune", "unknown-field", ["tune", "t.toml"], "speed", {"t.toml": TUNE + "speed = 1\n"}),
    case(
        "tune",
        "methods-unknown",
        ["tune", "t.toml"],
        "methods",
        {"t.toml": TUNE.replace('["A5"]', '["A9"]')},
    ),
    case(
        "tune",
        "objective-unknown",
        ["tune", "t.toml"],
        "objectives",
        {"t.toml": TUNE.replace('["iae"]', '["speed"]')},
    ),
    case(
        "tune",
        "space-unknown-parameter",
        ["tune", "t.toml"],
        "zz",
        {"t.toml": TUNE + "[space.A5]\nzz = [0.1, 1.0]\n"},
    ),
    case(
        "tune",
        "out-under-a-file",
        ["tune", "t.toml", "--out", "x/../afile/o"],
        "--out",
        {"t.toml": TUNE, "afile": "x"},
    ),
    # B2, A6, D6: a --storage that cannot hold the study is refused before any folder
    *(
        case(
            "tune",
            f"storage-{name}",
            ["tune", "t.toml", "--out", "o", "--storage", url],
            expect,
            {"t.toml": TUNE},
        )
        for name, url, expect in [
            (
                "proc",
                "sqlite:////proc/self/x.db",
                "--storage 'sqlite:////proc/self/x.db': no file can be made in /proc/self (",
            ),
            ("read-only", "sqlite:///{ro}/x.db", "no file can be made in"),
            (
                "memory",
                "sqlite:///:memory:",
                "--storage 'sqlite:///:memory:': an in-memory SQLite database keeps nothing",
            ),
            (
                "no-file",
                "sqlite:///",
                "--storage 'sqlite:///': an in-memory SQLite database keeps nothing",
            ),
            ("empty", "", "--storage '': an empty URL is not a database"),
        ]
    ),
    case(
        "tune",
        "calibrate-storage-proc",
        [
            "calibrate",
            str(REPO / "scenarios" / "calibrate" / "paper.toml"),
            "--out",
            "o",
            "--storage",
            "sqlite:////proc/1/x.db",
        ],
        "--storage 'sqlite:////proc/1/x.db': no file can be made in /proc/1 (",
    ),
    case(
        "tune",
        "hours-of-work",
        ["tune", "t.toml", "--trials", "100000"],
        "--yes",
        {"t.toml": TUNE},
    ),
]


def _tree(root: Path) -> dict:
    return {str(p.relative_to(root)): p.stat().st_mtime_ns for p in sorted(root.rglob("*"))}


def _read_only_dir(tmp_path: Path) -> Path:
    folder = tmp_path / "ro"
    folder.mkdir()
    folder.chmod(0o555)
    if not os.access(folder, os.W_OK):
        return folder
    folder.chmod(0o755)
    folder.rmdir()
    if Path("/sys").is_dir() and not os.access("/sys", os.W_OK):
        return Path("/sys")
    try:  # the super-user writes anywhere, except in /sys
        (Path("/sys") / ".fara-probe").touch()
    except OSError:
        return Path("/sys")
    pytest.skip("no folder here refuses writes")


@pytest.mark.parametrize("argv, expect, files", CASES)
def test_bad_input_exits_2_with_one_line_naming_the_field(
    tmp_path, monkeypatch, capsys, caplog, argv, expect, files
):
    monkeypatch.chdir(tmp_path)
    for name, content in files.items():
        path = tmp_path / name
        path.parent.mkdir(parents=True, exist_ok=True)
        (path.write_bytes if isinstance(content, bytes) else path.write_text)(content)
    if any("{ro}" in a for a in argv):
        argv = [a.replace("{ro}", str(_read_only_dir(tmp_path))) for a in argv]
    before = _tree(tmp_path)
    start = time.perf_counter()
    assert main(argv) == 2
    out, err = capsys.readouterr()
    assert err.startswith("fara-drake: error: ") and err.count("\n") == 1, err
    assert expect in err, err
    assert "Traceback" not in out + err and "simulating" not in out
    assert [r.getMessage() for r in caplog.records if r.levelno >= 30] == []  # no warning lines
    assert _tree(tmp_path) == before  # nothing written
    # Refused at once, never after the work (which takes minutes); loose, for a loaded machine.
    assert time.perf_counter() - start < 60.0


def test_the_table_covers_every_kind_of_input():
    kinds = {}
    for param in CASES:
        kind = param.id.split(":")[0]
        kinds[kind] = kinds.get(kind, 0) + 1
    assert len(CASES) >= 60 and set(kinds) == {"cli", "toml", "urdf", "sweep", "tune"}, kinds


# ------------------------------------------------------------------- data loss, paths


def test_reproduce_never_deletes_what_run_wrote(tmp_path, monkeypatch, capsys):
    """Issue 13: `reproduce --quick` removed results/runs/exponential-CTC."""
    monkeypatch.chdir(tmp_path)
    assert main(["run", "--case", "exponential", "--controller", "CTC", "--duration", "2"]) == 0
    mine = tmp_path / "results" / "runs" / "exponential-CTC"
    before = (mine / "metrics.json").read_text()
    assert reproduce_out(build_parser().parse_args(["reproduce"])) == "results/paper"
    capsys.readouterr()
    assert main(["reproduce", "--quick", "--out", "results"]) == 2  # runs/ is not its own
    assert "runs there was not made by reproduce" in capsys.readouterr().err
    # What reproduce made is replaced; anything else in its folder stays.
    from fara_drake.reproduce import MANIFEST, _swap

    paper = tmp_path / "results" / "paper"
    (paper / "runs" / "old").mkdir(parents=True)
    (paper / MANIFEST).write_text(json.dumps({"items": ["runs", "REPORT.md"]}))
    (paper / "notes.txt").write_text("mine")
    stage = tmp_path / "stage"
    (stage / "runs" / "new").mkdir(parents=True)
    (stage / "REPORT.md").write_text("report")
    _swap(stage, paper)
    assert sorted(p.name for p in (paper / "runs").iterdir()) == ["new"]
    assert (paper / "notes.txt").read_text() == "mine"
    assert (mine / "metrics.json").read_text() == before


@pytest.mark.parametrize(
    "name",
    [
        "../../../../escaped",
        "/etc/passwd",
        "..",
        ".",
        "",
        "a/../../b",
        ".hidden",
        "x" * 500,
        "C:\\Windows",
        "file.py:factory",
    ],
)
def test_no_name_leaves_its_output_root(tmp_path, name):
    folder = safe_name(name)
    assert folder and "/" not in folder and "\\" not in folder and not folder.startswith(".")
    assert len(folder) <= 80
    assert output_path(tmp_path, name).resolve().parent == tmp_path.resolve()


def test_scenario_sweep_and_controller_names_stay_under_results(tmp_path, monkeypatch):
    """Issue 13: name = "../../../../escaped" wrote escaped-A5/ two levels up; a sweep
    spec's name did the same."""
    work = tmp_path / "a" / "b"
    work.mkdir(parents=True)
    monkeypatch.chdir(work)
    (work / "c.toml").write_text(
        'base = "sinusoidal"\nname = "../../../../escaped"\nduration = 1.6\n'
    )
    (work / "s.toml").write_text('name = "../../esc"\n' + SWEEP.replace("2.0", "1.6"))
    assert main(["run", "--case", "c.toml", "--controller", PD]) == 0
    assert main(["sweep", "s.toml", "--jobs", "1"]) == 0
    outside = [p for p in tmp_path.rglob("*") if work not in p.parents and p != work]
    assert outside == [tmp_path / "a"]
    runs = [p.name for p in (work / "results" / "runs").iterdir()]
    assert len(runs) == 1 and runs[0].startswith("escaped-") and "pd_gravity" in runs[0]
    assert [p.name for p in (work / "results" / "sweeps").iterdir()] == ["esc"]


KILL_BETWEEN_RENAMES = """
import os, signal, sys
from functools import partial
from fara_drake.output.results import replace_folder, swap_in
calls = []
def rename(a, b):
    if calls:  # the second rename: killed before it
        os.kill(os.getpid(), signal.SIGKILL)
    calls.append(a)
    os.rename(a, b)
replace_folder(sys.argv[1], {"metrics.json": b"new m", "timeseries.csv": b"new t"},
               swap=partial(swap_in, exchange=lambda a, b: False, rename=rename))
"""


def test_a_kill_between_the_renames_leaves_one_whole_folder(tmp_path):
    """Issue 13: a kill between two renames left the new timeseries.csv beside the old
    metrics.json. Now the folder is swapped as a unit; with no atomic exchange, a kill
    between the two renames leaves the old folder whole, and the next write restores it."""
    target = tmp_path / "run"
    replace_folder(target, {"metrics.json": b"old m", "timeseries.csv": b"old t"})
    done = subprocess.run(
        [sys.executable, "-c", KILL_BETWEEN_RENAMES, str(target)], cwd=REPO, capture_output=True
    )
    assert done.returncode == -signal.SIGKILL
    assert not target.exists()
    wholes = sorted(
        sorted((p / n).read_bytes() for n in ("metrics.json", "timeseries.csv"))
        for p in tmp_path.iterdir()
    )
    assert wholes == [[b"new m", b"new t"], [b"old m", b"old t"]]  # never a mix
    replace_folder(target, {"metrics.json": b"m3", "timeseries.csv": b"t3"})
    assert [p.name for p in tmp_path.iterdir()] == ["run"]  # leftovers cleaned up
    assert (target / "metrics.json").read_bytes() == b"m3"


def test_two_runs_into_one_folder_leave_the_second_whole_and_honour_the_umask(tmp_path, capsys):
    out = tmp_path / "run"
    old = os.umask(0o027)
    try:
        for duration in ("1.6", "2.0"):
            assert main(RUN[:-1] + [duration, "--out", str(out)]) == 0
    finally:
        os.umask(old)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["run"]
    record = json.loads((out / "metrics.json").read_text())
    assert record["duration"] == 2.0 and read_timeseries(out / "timeseries.csv")["t"][-1] == 2.0
    for name in ("metrics.json", "timeseries.csv"):
        assert (out / name).stat().st_mode & 0o777 == 0o640  # 0o666 & ~0o027, not 0600
    assert out.stat().st_mode & 0o777 == 0o750


def _dead_pid() -> int:
    child = subprocess.Popen([sys.executable, "-c", "pass"])
    child.wait()
    return child.pid


def test_leftover_temporary_files_are_cleaned_up_by_the_next_write(tmp_path):
    """Issue 13: hidden .tmp files were never cleaned up."""
    from fara_drake.output.results import atomic_write_text

    dead, live = _dead_pid(), os.getpid()
    leftovers = [f".a.txt.tmp-{dead}-x1", f".run.staging-{dead}-x2", f".run.old-{dead}-x3"]
    for name in leftovers:
        (tmp_path / name).mkdir() if "staging" in name or "old" in name else (
            tmp_path / name
        ).write_text("partial")
    (tmp_path / f".a.txt.tmp-{live}-x4").write_text("being written")
    atomic_write_text(tmp_path / "a.txt", "whole")
    (tmp_path / "run").mkdir()
    replace_folder(tmp_path / "run", {"metrics.json": b"{}"})
    assert sorted(p.name for p in tmp_path.iterdir()) == sorted(
        ["a.txt", "run", f".a.txt.tmp-{live}-x4"]
    )  # a live writer's file is left alone


def test_output_checks_accept_what_they_should(tmp_path):
    check_output_dir(tmp_path / "new" / "deeper")  # not there yet: fine
    run = tmp_path / "run"
    replace_folder(run, {"metrics.json": b"{}", "timeseries.csv": b"t"})
    check_output_dir(run, own_files=("metrics.json", "timeseries.csv"))  # a run's own folder


# ------------------------------------------------------------------ wrong results


def test_a_slow_control_period_cannot_hide_a_divergence(tmp_path, capsys):
    """Issue 13: control_period = 0.2, duration = 3 under A1 took q2 to -215 rad and exited 0."""
    case_file = tmp_path / "c.toml"
    case_file.write_text('base = "sinusoidal"\nduration = 3.0\ncontrol_period = 0.2\n')
    out = tmp_path / "out"
    assert main(["run", "--case", str(case_file), "--controller", "A1", "--out", str(out)]) == 1
    err = capsys.readouterr().err  # first out of the arm's range (issue 19)
    assert re.fullmatch(
        r"fara-drake: joint \d left its range \[\S+, \S+\] at t = \S+ s "
        r"\(q = \S+\)\n",
        err,
    ), err
    assert (
        main(
            [
                "run",
                "--case",
                str(case_file),
                "--controller",
                "A1",
                "--out",
                str(out),
                "--set",
                "limits.stop=false",
            ]
        )
        == 1
    )
    err = capsys.readouterr().err  # without the range: the guard's fixed bound
    assert "diverged at t = " in err and "beyond the limit 100" in err and err.count("\n") == 1
    assert not out.exists()


def test_the_first_sample_check_refuses_only_a_torque_that_is_not_finite():
    """`a = 1e308` overflows A5's law at t = 0: refused, naming the parameters that differ
    from the defaults, with noisy sensors too. A finite torque however large is clipped by
    the actuators and Drake's effort limits, so it runs (and is reported: effort flags)."""
    from fara_drake.config.scenario import PAPER_CASES, apply_overrides
    from fara_drake.sim.preflight import check_buildable
    from fara_drake.sim.simulation import resolve_params, simulate

    case = PAPER_CASES["sinusoidal"].replace(duration=0.01)
    noisy = apply_overrides(
        case,
        {
            "perturbations.noise_q": 1e-3,
            "perturbations.noise_v": 1e-2,
            "perturbations.tde_delay": 0.002,
        },
    )
    for scenario, listed in (
        (case, "a = 1e+308 (default 6)"),
        (noisy, "j = 0.002 (default 0.001)"),
    ):
        params = resolve_params(scenario, "A5", {"a": 1e308})
        with pytest.raises(
            ParameterError,
            match=r"A5: its first torque \(t = 0\) on joint 1 "
            r"is not finite, with .*" + re.escape(listed),
        ):
            check_buildable(scenario, "A5", params)
    for scenario in (
        case,
        apply_overrides(case, {"perturbations.torque_limit": [65.0, 65.0, 18.0]}),
    ):
        params = resolve_params(scenario, "A1", {"M0": 1e300})
        check_buildable(scenario, "A1", params)
        assert np.isfinite(simulate(scenario, "A1", params).q).all()


def test_a_sweep_with_duration_true_is_refused(tmp_path, capsys):
    """Issue 13: duration = true was taken as 1 s; every point failed and the sweep exited 0."""
    spec = tmp_path / "s.toml"
    spec.write_text(SWEEP.replace("duration = 2.0", "duration = true"))
    assert main(["sweep", str(spec), "--out", str(tmp_path / "o")]) == 2
    assert "duration = True: expected a number" in capsys.readouterr().err
    assert not (tmp_path / "o").exists()


def test_torque_beyond_the_effort_limits_is_reported(tmp_path, capsys):
    weak = tmp_path / "weak.urdf"
    weak.write_text(URDF.replace('effort="1500"', 'effort="300"'))
    out = tmp_path / "out"
    assert main(RUN + ["--urdf", str(weak), "--out", str(out)]) == 0
    printed = capsys.readouterr().out
    record = json.loads((out / "metrics.json").read_text())
    assert record["effort_limit"] == [300.0] * 3
    expected = [peak > 300.0 for peak in record["max_abs_torque"]]
    assert record["effort_limit_exceeded"] == expected and any(expected)
    assert "warning: the commanded torque exceeds the arm's effort limit" in printed
    assert printed.count("300!") == sum(expected)


def test_the_paper_arm_is_inside_its_effort_limits(tmp_path, capsys):
    assert main(RUN + ["--out", str(tmp_path / "out")]) == 0
    record = json.loads((tmp_path / "out" / "metrics.json").read_text())
    assert record["effort_limit_exceeded"] == [False] * 3
    assert "effort limit" not in capsys.readouterr().out  # (its velocity limits: test_limits)


def test_work_above_the_threshold_runs_with_yes(tmp_path, monkeypatch, capsys):
    import fara_drake.sim.preflight as preflight

    monkeypatch.setattr(preflight, "MAX_CPU_SECONDS", 0.01)  # so a 2 s run counts as "hours"
    assert main(RUN + ["--out", str(tmp_path / "a")]) == 2
    assert "pass --yes" in capsys.readouterr().err
    assert main(RUN + ["--out", str(tmp_path / "a"), "--yes"]) == 0


# ----------------------------------------------------------------------------- faults


@pytest.mark.parametrize("listening", [False, True], ids=["nothing-listens", "never-speaks"])
def test_an_unreachable_scheduler_fails_within_seconds(tmp_path, capsys, monkeypatch, listening):
    """A port where nothing listens, or one that takes the connection and never answers
    (Dask alone would wait for its handshake forever), is refused in one line."""
    pytest.importorskip("dask.distributed")
    from fara_drake.runtime import pool

    monkeypatch.setattr(pool, "CONNECT_TIMEOUT", 1.0)
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
        if listening:
            s.listen()
        else:
            s.close()
        spec = tmp_path / "s.toml"
        spec.write_text(SWEEP)
        start = time.perf_counter()
        address = f"tcp://127.0.0.1:{port}"
        args = ["sweep", str(spec), "--out", str(tmp_path / "o"), "--scheduler", address]
        assert main(args) == 2
    err = capsys.readouterr().err
    why = "sent no Dask handshake within 1 s" if listening else "connection refused"
    assert why in err and err.count("\n") == 1 and f"--scheduler {address!r}" in err
    assert time.perf_counter() - start < 15 and not (tmp_path / "o").exists()


CRASHY = textwrap.dedent(f"""
    import os, signal, sys
    sys.path.insert(0, {str(REPO / "examples")!r})
    from pd_gravity import make_controller as pd

    def make_controller(*, num_joints, period, nominal, params):
        if abs(nominal.factor - 0.5) < 1e-9:
            os.kill(os.getpid(), signal.SIGSEGV)   # as a crash inside Drake would
        if abs(nominal.factor - 0.6) < 1e-9:
            os.kill(os.getpid(), signal.SIGKILL)   # as the OOM killer would
        return pd(num_joints=num_joints, period=period, nominal=nominal, params=params)

    make_controller.params = pd.params
""")


def test_a_crashing_point_is_recorded_and_the_sweep_completes(tmp_path, capsys):
    """Issue 13: a point that crashed Drake or a killed worker ended the sweep with no
    results.csv, and every rerun died at the same point."""
    (tmp_path / "crashy.py").write_text(CRASHY)
    spec = tmp_path / "s.toml"
    spec.write_text(
        f'base = "sinusoidal"\nmethods = ["{tmp_path / "crashy.py"}:make_controller"]\n'
        f'duration = 1.6\n[[axis]]\nname = "model_uncertainty"\n'
        f"values = [0.9, 0.5, 0.8, 0.6]\n"
    )
    out = tmp_path / "out"
    assert main(["sweep", str(spec), "--out", str(out), "--jobs", "2"]) == 0
    rows = {r["model_uncertainty"]: r for r in read_table(out / "results.csv")}
    assert rows[0.5]["status"] == "error" and "SIGSEGV" in rows[0.5]["error"]
    assert rows[0.6]["status"] == "error" and "SIGKILL" in rows[0.6]["error"]
    assert rows[0.9]["status"] == rows[0.8]["status"] == "ok" and rows[0.9]["rmse1"] > 0
    capsys.readouterr()
    assert main(["sweep", str(spec), "--out", str(out), "--jobs", "2"]) == 0  # the rerun
    assert "4 points, 4 already done, 0 to run" in capsys.readouterr().out


# Enough points that work is left when the first one is on disk, whatever the machine's load.
SMALL_POINTS = 8
SMALL_SWEEP = SWEEP.replace("2.0", "1.6") + (
    '[[axis]]\nname = "disturbance.scale"\nvalues = ['
    + ", ".join(str(1.0 + 0.25 * i) for i in range(SMALL_POINTS))
    + "]\n"
)


def _start_sweep(tmp_path):
    spec = tmp_path / "s.toml"
    spec.write_text(SMALL_SWEEP)
    out = tmp_path / "out"
    env = dict(os.environ, PYTHONPATH=str(REPO))
    proc = subprocess.Popen(
        [
            sys.executable,
            "-m",
            "fara_drake.cli",
            "sweep",
            str(spec),
            "--out",
            str(out),
            "--jobs",
            "2",
        ],
        cwd=tmp_path,
        env=env,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        start_new_session=True,
    )
    deadline = time.time() + 60
    while not list((out / "points").glob("*.json")) and time.time() < deadline:
        time.sleep(0.05)
    return proc, spec, out


def _group(pgid: int) -> list[int]:
    """The live (not zombie) processes of a process group."""
    found = []
    for entry in Path("/proc").iterdir():
        if not entry.name.isdigit():
            continue
        try:
            fields = (entry / "stat").read_text().rsplit(")", 1)[1].split()
        except OSError:
            continue
        if int(fields[2]) == pgid and fields[0] != "Z":
            found.append(int(entry.name))
    return found


def _wait_gone(pgid: int, seconds: float) -> list[int]:
    deadline = time.time() + seconds
    while _group(pgid) and time.time() < deadline:
        time.sleep(0.1)
    return _group(pgid)


@pytest.mark.skipif(not Path("/proc/self/stat").exists(), reason="needs /proc")
def test_ctrl_c_exits_130_with_one_line_and_the_sweep_resumes(tmp_path):
    """Issue 13: Ctrl-C printed a KeyboardInterrupt traceback."""
    proc, spec, out = _start_sweep(tmp_path)
    os.killpg(proc.pid, signal.SIGINT)  # as a terminal's Ctrl-C: the whole group
    _, err = proc.communicate(timeout=30)
    assert proc.returncode == 130 and err == "fara-drake: interrupted\n", err
    assert _wait_gone(proc.pid, 10) == []
    finished = len(list((out / "points").glob("*.json")))
    assert 1 <= finished < SMALL_POINTS
    again = subprocess.run(
        [
            sys.executable,
            "-m",
            "fara_drake.cli",
            "sweep",
            str(spec),
            "--out",
            str(out),
            "--jobs",
            "2",
        ],
        cwd=tmp_path,
        capture_output=True,
        text=True,
        env=dict(os.environ, PYTHONPATH=str(REPO)),
        timeout=120,
    )
    assert again.returncode == 0, again.stderr
    assert (
        f"{SMALL_POINTS} points, {finished} already done, {SMALL_POINTS - finished} to run"
        in again.stdout
    )
    assert len(read_table(out / "results.csv")) == SMALL_POINTS


@pytest.mark.skipif(not Path("/proc/self/stat").exists(), reason="needs /proc")
def test_no_process_outlives_a_killed_main_process(tmp_path):
    """Issue 13: after the main process was killed, the fork server and its workers kept
    running."""
    proc, _, _ = _start_sweep(tmp_path)
    helpers = [pid for pid in _group(proc.pid) if pid != proc.pid]
    assert len(helpers) >= 2  # the fork server and a worker at least
    proc.kill()  # the main process only, as the OOM killer would
    proc.communicate(timeout=30)
    assert _wait_gone(proc.pid, 10) == []
