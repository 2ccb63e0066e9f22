"""The shipped studies, sweeps and tuning on any arm (issue 19, item 7): `study NAME --case
FILE` runs a shipped study on a user's scenario, per-joint values sized to its arm or
refused naming the field; `sweep SPEC --case FILE` replaces a spec's base; a tuning spec
takes scenario files as its train and validate cases."""

from __future__ import annotations

import csv
import re
from pathlib import Path

import numpy as np
import pytest

from fara_drake.cli.main import main
from fara_drake.config.scenario import load_scenario
from fara_drake.errors import SweepError
from fara_drake.optimize.tune.run import spec_from_dict as tune_spec
from fara_drake.plant.limits import JointLimits
from fara_drake.plant.model import make_plant
from fara_drake.studies.on_case import INSIDE, study_spec, study_specs
from fara_drake.studies.sweep import load_spec

ROOT = Path(__file__).resolve().parents[2]
SIX_JOINT = ROOT / "scenarios" / "fara_at2_6dof.toml"
BARE_URDF = """<?xml version="1.0"?>
<robot name="bare2">
  <link name="base_link"><inertial><mass value="5"/>
    <inertia ixx="0.05" ixy="0" ixz="0" iyy="0.05" iyz="0" izz="0.05"/></inertial></link>
{joints}</robot>
"""
JOINT = """  <joint name="j{i}" type="revolute"><parent link="{parent}"/><child link="l{i}"/>
    <origin xyz="0 0 0.2"/><axis xyz="0 1 0"/>
    <limit lower="{lower}" upper="{upper}" effort="300" velocity="8"/></joint>
  <link name="l{i}"><inertial><origin xyz="0 0 0.1"/><mass value="2"/>
    <inertia ixx="0.02" ixy="0" ixz="0" iyy="0.02" iyz="0" izz="0.004"/></inertial></link>
  <transmission name="t{i}"><type>transmission_interface/SimpleTransmission</type>
    <joint name="j{i}"><hardwareInterface>EffortJointInterface</hardwareInterface></joint>
    <actuator name="m{i}"/></transmission>
"""
# Joint 2's range [-0.5, 1.0] is narrower than the study's +-1.5 rad errors.
RANGES = ((-2.5, 2.5), (-0.5, 1.0), (-2.0, 2.0))


def write_arm(folder: Path, ranges=RANGES, reference_offset=None) -> Path:
    joints = "".join(
        JOINT.format(i=i + 1, parent="base_link" if i == 0 else f"l{i}", lower=lo, upper=hi)
        for i, (lo, hi) in enumerate(ranges)
    )
    (folder / "arm.urdf").write_text(BARE_URDF.format(joints=joints))
    extra = f"\n[reference]\noffset = {reference_offset}\n" if reference_offset else ""
    case = folder / "arm.toml"
    case.write_text(
        f'base = "sinusoidal"\nname = "two-bar"\nduration = 2.0\n'
        f'q0 = [-0.2, -0.15, -0.3]\n\n[arm]\nurdf = "arm.urdf"\n{extra}'
    )
    return case


def test_initial_conditions_are_sized_to_the_arms_ranges(tmp_path):
    """Sinusoidal q_d(0) = (0, 0.1, -0.1); e in q_d(0) - [lower, upper] shrunk by INSIDE."""
    spec = study_spec("initial-conditions", str(write_arm(tmp_path)))
    assert spec.base.name == "two-bar" and spec.base.arm.urdf.endswith("arm.urdf")
    ranges = {a.name: a.range for a in spec.axes}
    assert list(ranges) == ["initial_error[0]", "initial_error[1]", "initial_error[2]"]
    assert ranges["initial_error[0]"] == (-1.5, 1.5)
    assert ranges["initial_error[1]"] == pytest.approx((0.1 - 1.0 + INSIDE, 0.1 + 0.5 - INSIDE))
    assert ranges["initial_error[2]"] == (-1.5, 1.5)
    assert spec.samples == 200 and spec.methods == ("A1", "A2", "A3", "A4", "A5")


def test_the_six_joint_study_on_a_three_joint_arm_draws_three_errors(tmp_path):
    spec = study_spec("initial-conditions-6dof", str(write_arm(tmp_path)))
    assert [a.name for a in spec.axes] == [f"initial_error[{i}]" for i in range(3)]
    assert spec.axes[0].range == (-1.0, 1.0)  # that study's own range


def test_the_three_joint_study_on_the_six_joint_arm_draws_six_errors():
    spec = study_spec("initial-conditions", str(SIX_JOINT))
    limits = JointLimits.of_plant(make_plant(load_scenario(SIX_JOINT).arm))
    q_d0 = load_scenario(SIX_JOINT).reference.evaluate(0.0)[0]
    assert len(spec.axes) == 6
    for i, axis in enumerate(spec.axes):
        low = max(-1.5, q_d0[i] - limits.upper[i] + INSIDE)
        high = min(1.5, q_d0[i] - limits.lower[i] - INSIDE)
        assert axis.range == pytest.approx((low, high)), i


def test_a_joint_no_error_can_start_inside_is_refused_naming_it(tmp_path):
    case = write_arm(tmp_path, reference_offset=[0.0, 5.0, -0.1])
    with pytest.raises(
        SweepError,
        match=re.escape(
            "initial_error[1]: no error in [-1.5, 1.5] starts joint 2 inside its range "
            "[-0.50, 1.00]"
        ),
    ):
        study_spec("initial-conditions", str(case))


def test_a_parameter_that_does_not_fit_the_arm_is_refused_naming_it(tmp_path):
    """The six-joint scenario without its [params.A5]: Table 1's Hbar has 3 values."""
    text = SIX_JOINT.read_text()
    case = tmp_path / "six.toml"
    case.write_text(text[: text.index("[params.A5]")])
    with pytest.raises(
        SweepError,
        match=r"A5 on the base scenario: A5: parameter Hbar = "
        r"\(0\.4, 0\.8, 0\.2\) has 3 values; the arm has 6",
    ):
        study_spec("noise", str(case))
    with pytest.raises(
        SweepError,
        match=r"part 'preset': .*perturbations\.torque_limit has "
        r"3 values; give 1 or 6",
    ):
        study_specs("realworld", str(SIX_JOINT))  # the realistic preset is the FARA's


def test_realworld_runs_its_four_parts_on_the_case(tmp_path):
    specs = study_specs("realworld", str(write_arm(tmp_path)))
    assert len(specs) == 4 and {s.base.name for s in specs} == {"two-bar"}
    assert len(study_specs("realworld")) == 8  # both paper cases, as shipped


def test_study_on_a_users_arm_from_the_command_line(tmp_path):
    """One sample per method, on the three-joint arm above: every run is made on that arm,
    its initial errors lie in the sized ranges, and a run that leaves a range is stopped
    and recorded as such."""
    case = write_arm(tmp_path)
    out = tmp_path / "study"
    assert (
        main(
            [
                "study",
                "initial-conditions",
                "--case",
                str(case),
                "--samples",
                "1",
                "--jobs",
                "1",
                "--out",
                str(out),
            ]
        )
        == 0
    )
    rows = list(csv.DictReader((out / "results.csv").open()))
    assert [r["method"] for r in rows] == ["A1", "A2", "A3", "A4", "A5"]
    e1 = float(rows[0]["initial_error[1]"])
    assert 0.1 - 1.0 + INSIDE <= e1 <= 0.1 + 0.5 - INSIDE
    # Measured: A4 and A5 track; A1-A3 overshoot joint 2's narrow range and are stopped
    # there, which the sweep records as diverged with the joint and the time.
    for r in rows:
        assert r["status"] == "ok" or (
            r["status"] == "diverged"
            and re.match(r"joint 2 left its range \[-0\.50, 1\.00\] at t = ", r["error"])
        ), r
    assert {r["method"] for r in rows if r["status"] == "ok"} >= {"A4", "A5"}
    summary = (out / "SUMMARY.md").read_text()
    assert f"on `{case}`" in summary and "Initial errors on 3 of them" in summary


def test_sweep_case_replaces_the_specs_base(tmp_path):
    case = write_arm(tmp_path)
    spec = load_spec(ROOT / "scenarios" / "studies" / "payload.toml", base=str(case))
    assert spec.base.name == "two-bar" and spec.base.duration == 5.0  # the spec's duration
    assert load_spec(ROOT / "scenarios" / "studies" / "payload.toml").base.name == "sinusoidal"


def test_a_tuning_spec_takes_a_users_scenario(tmp_path):
    case = write_arm(tmp_path)
    spec = tune_spec(
        {
            "name": "mine",
            "methods": ["A1", "CTC"],
            "trials": 2,
            "train": [case.name],
            "duration": 2.0,
        },
        tmp_path,
    )
    assert spec.train[0].name == "two-bar" and spec.train[0].num_joints == 3
    assert np.isclose(spec.train[0].duration, 2.0)


def test_study_realworld_is_priced_from_its_four_parts(capsys):
    """`study realworld` used to look for a scenarios/studies/realworld.toml (there is none:
    exit 2, "no such file"). Its parts now load; --samples is then refused for the right
    reason, since none of them has random axes."""
    assert main(["study", "realworld", "--samples", "2"]) == 2
    err = capsys.readouterr().err
    assert "--samples 2: study 'realworld' has no random axes" in err, err
