"""The typed spec loader (fara_drake/config/spec.py) and the schemas built on it: every
refusal is one line naming the field's path, the value and the rule; defaults and accepted
inputs are the ones the hand-written parsers had; docs/specs.md is what the fields say."""

from __future__ import annotations

import ast
import dataclasses
import importlib.util
import subprocess
import sys
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import pytest

from fara_drake.config.documents import read_table_file
from fara_drake.config.presets import PresetError, PresetFile, load_preset
from fara_drake.config.spec import entry, load, names, positive, whole_at_least
from fara_drake.errors import InputError, SweepError
from fara_drake.optimize.calibrate.model import ModelFile
from fara_drake.optimize.calibrate.spec import CalibrateFile, Group
from fara_drake.optimize.tune.spec import TuneFile
from fara_drake.studies.sweep_spec import Axis, SweepFile, load_spec, points, spec_from_dict

ROOT = Path(__file__).resolve().parents[2]


class SpecError(InputError):
    pass


@dataclass(frozen=True)
class Leg:
    """A nested table."""

    length: float = entry(doc="m", **positive())
    joints: tuple[str, ...] = entry(("hip",), doc="names", **names())

    def __post_init__(self):
        if self.length > 10 and len(self.joints) < 2:
            raise InputError(f"length = {self.length}: a leg this long needs two joints")


@dataclass(frozen=True, kw_only=True)
class Robot:
    """A made-up schema with every kind of field."""

    name: str = entry(doc="its name", hint='e.g. name = "r2"')
    legs: int = entry(2, doc="how many", **whole_at_least(1))
    fast: bool = entry(False, doc="or slow")
    leg: tuple[Leg, ...] = entry((), doc="[[leg]] tables", single=True)
    spare: Leg | None = entry(None, doc="one [spare] table")
    parts: dict[str, Leg] = entry({}, doc="[parts.NAME] tables")
    extra: dict[str, Any] = entry({}, doc="anything")


def refused(data) -> str:
    with pytest.raises(SpecError) as err:
        load(Robot, data, "robot.toml", SpecError)
    text = str(err.value)
    assert "\n" not in text and text.startswith("robot.toml"), text
    return text


def test_a_table_becomes_its_dataclass_with_the_defaults_of_its_fields():
    r = load(Robot, {"name": "r2", "leg": [{"length": 1}, {"length": 2.5}]}, "x", SpecError)
    assert r == Robot(name="r2", leg=(Leg(1.0), Leg(2.5)))
    assert r.legs == 2 and r.fast is False and r.spare is None and r.parts == {}
    assert isinstance(r.leg[0].length, float) and r.leg[0].joints == ("hip",)
    # One table where an array is allowed (`single`): an array of one.
    assert load(Robot, {"name": "r", "leg": {"length": 1}}, "x", SpecError).leg == (Leg(1.0),)
    parts = load(Robot, {"name": "r", "parts": {"arm": {"length": 3}}}, "x", SpecError).parts
    assert parts == {"arm": Leg(3.0)}
    # Mutable defaults are not shared between instances.
    assert Robot(name="a").extra is not Robot(name="b").extra


@pytest.mark.parametrize(
    "data, message",
    [
        ({"name": "r", "wheels": 4}, "robot.toml: unknown field 'wheels' (known: extra, fast,"),
        ({"legs": 2}, 'robot.toml: name: missing; e.g. name = "r2"'),
        ({"name": 5}, "robot.toml: name = 5: expected a string"),
        ({"name": "r", "legs": 0}, "robot.toml: legs = 0: expected a whole number >= 1"),
        ({"name": "r", "legs": 2.0}, "robot.toml: legs = 2.0: expected a whole number >= 1"),
        ({"name": "r", "legs": True}, "robot.toml: legs = True: expected a whole number >= 1"),
        ({"name": "r", "fast": 1}, "robot.toml: fast = 1: expected true or false"),
        ({"name": "r", "leg": 3}, "robot.toml: leg = 3: expected a list of tables"),
        ({"name": "r", "leg": [{"length": 1}, 7]}, "robot.toml: leg[1] = 7: expected a table"),
        (
            {"name": "r", "leg": [{"length": 1}, {"length": -1}]},
            "robot.toml: leg[1].length = -1: expected a positive number",
        ),
        (
            {"name": "r", "leg": [{"length": float("nan")}]},
            "robot.toml: leg[0].length = nan: expected a positive number",
        ),
        (
            {"name": "r", "leg": {"length": 1, "knee": 1}},
            "robot.toml: leg: unknown field 'knee' (known of [leg]: joints, length)",
        ),
        ({"name": "r", "spare": {}}, "robot.toml: spare.length: missing"),
        (
            {"name": "r", "spare": {"length": 1, "joints": ["a", "a"]}},
            "robot.toml: spare.joints = ['a', 'a']: a name is listed twice",
        ),
        (
            {"name": "r", "spare": {"length": 1, "joints": []}},
            "robot.toml: spare.joints = []: expected a non-empty list of names",
        ),
        (
            {"name": "r", "parts": {"arm": {"length": "x"}}},
            "robot.toml: parts.arm.length = 'x': expected a positive number",
        ),
        ({"name": "r", "parts": {"arm": 1}}, "robot.toml: parts.arm = 1: expected a table"),
        ({"name": "r", "extra": 1}, "robot.toml: extra = 1: expected a table"),
        # A relation between fields (__post_init__), at its table's path.
        (
            {"name": "r", "leg": [{"length": 12}]},
            "robot.toml: leg[0]: length = 12.0: a leg this long needs two joints",
        ),
        ("not a table", "robot.toml = 'not a table': expected a table"),
    ],
)
def test_every_refusal_names_the_path_the_value_and_the_rule(data, message):
    assert message in refused(data)


def test_a_huge_value_is_shown_cut():
    text = refused({"name": "r", "legs": list(range(10**5))})
    assert len(text) < 400 and text.endswith("...: expected a whole number >= 1")


# ---------------------------------------------------------------- the schemas as shipped


def test_every_field_of_every_schema_is_documented():
    schemas = (SweepFile, Axis, TuneFile, CalibrateFile, Group, PresetFile, ModelFile)
    for cls in schemas:
        assert cls.__doc__ and dataclasses.is_dataclass(cls)
        for f in dataclasses.fields(cls):
            assert len(f.metadata.get("doc", "")) > 3, f"{cls.__name__}.{f.name}"


def test_the_defaults_are_the_hand_written_parsers():
    """The defaults the parsers applied before the typed loader (git show af340b1)."""
    sweep = load(SweepFile, {}, "s", SweepError)
    assert (sweep.base, sweep.methods, sweep.samples, sweep.seed) == (
        "sinusoidal",
        ("A1", "A2", "A3", "A4", "A5"),
        0,
        0,
    )
    assert sweep.axis == () and sweep.duration is None and sweep.name is None
    tune = load(TuneFile, {}, "t", SweepError)
    assert (tune.trials, tune.objectives, tune.train, tune.validate) == (
        50,
        ("iae",),
        ("exponential",),
        (),
    )
    assert (tune.seed, tune.population, tune.fast_trials, tune.torque_constraint) == (
        0,
        20,
        True,
        False,
    )
    assert tune.torque_limit == () and tune.space == {} and tune.preset is None
    assert load(TuneFile, {"torque_limit": 90}, "t", SweepError).torque_limit == (90.0,)
    cal = load(CalibrateFile, {"fit": {"cases": ["sinusoidal"]}}, "c", SweepError)
    assert (cal.trials, cal.sampler, cal.near_best, cal.rmse_weight) == (100, "tpe", 0.01, 0.1)
    assert (cal.slice_points, cal.slice_refine, cal.slice_passes) == (6, 3, 2)
    assert cal.fit == (Group(cases=("sinusoidal",)),) and cal.validate == ()
    assert cal.fit[0].methods == ("A1", "A2", "A3", "A4", "A5") and cal.fit[0].metrics == ("iae",)


def test_every_shipped_spec_loads_into_its_schema():
    """Every sweep, study, tuning and calibration spec and model the package ships."""
    scenarios = ROOT / "scenarios"
    kinds = {
        "studies": SweepFile,
        "tune": TuneFile,
        "calibrate": CalibrateFile,
    }
    count = 0
    for folder, cls in kinds.items():
        for path in sorted((scenarios / folder).glob("*.toml")):
            data = read_table_file(path, SweepError)
            if path.name == "calibrated.toml":
                load(ModelFile, data, str(path), SweepError)
            else:
                load(cls, data, str(path), SweepError)
            count += 1
    assert count >= 12
    assert set(load_preset("realistic")) == {"perturbations", "actuators", "sensors"}


def test_a_preset_file_with_an_unknown_table_is_refused_by_name(tmp_path):
    with pytest.raises(PresetError, match=r"p.toml: unknown field 'motors' \(known: actuators"):
        load(PresetFile, {"motors": {}}, "p.toml", PresetError)
    with pytest.raises(PresetError, match=r"p.toml: sensors = 3: expected a table"):
        load(PresetFile, {"sensors": 3}, "p.toml", PresetError)


def test_a_sweep_spec_applies_its_preset_to_the_base_scenario():
    plain = spec_from_dict({"methods": ["A5"], "duration": 2.0})
    spec = spec_from_dict({"methods": ["A5"], "duration": 2.0, "preset": "realistic"})
    assert not plain.base.perturbations.torque_limit and not plain.base.sensors.encoder_counts
    assert spec.base.perturbations.torque_limit and spec.base.sensors.encoder_counts
    assert spec.base.duration == 2.0
    with pytest.raises(SweepError, match=r"^s: preset = 'fast': must be one of realistic$"):
        spec_from_dict({"methods": ["A5"], "preset": "fast"}, source="s")


def test_a_yaml_spec_is_the_same_spec_as_its_toml(tmp_path):
    """One reader for both formats (config/documents.py), one schema behind it."""
    toml = tmp_path / "s.toml"
    toml.write_text(
        'methods = ["A5"]\nduration = 2.0\n[[axis]]\nname = "disturbance.scale"\n'
        "values = [1.0, 2.0]\n"
    )
    yaml = tmp_path / "s.yaml"
    yaml.write_text(
        "methods: [A5]\nduration: 2.0\npreset: null\naxis:\n  - name: disturbance.scale\n"
        "    values: [1.0, 2.0]\n"
    )
    a, b = load_spec(toml), load_spec(yaml)
    assert a.axes == b.axes and a.methods == b.methods and a.base == b.base
    assert [p.values for p in points(a)] == [p.values for p in points(b)]
    yaml.write_text("methods: [A5]\nduration: 2.0\nname: null\naxis:\n  - name: 5\n")
    with pytest.raises(SweepError, match=r"s.yaml: axis\[0\].name = 5: expected a field path"):
        load_spec(yaml)


def test_every_toml_or_yaml_read_goes_through_the_one_reader():
    """No module of the package but config/documents.py parses TOML or YAML itself."""
    readers = set()
    for path in (ROOT / "fara_drake").rglob("*.py"):
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.Import):
                found = {a.name.split(".")[0] for a in node.names}
            elif isinstance(node, ast.ImportFrom) and node.module:
                found = {node.module.split(".")[0]} | {
                    f"{node.module}.{a.name}" for a in node.names if "yaml" in a.name
                }
            else:
                continue
            if found & {"tomllib", "tomli", "yaml"} or any("yaml" in name for name in found):
                readers.add(str(path.relative_to(ROOT)))
    assert readers == {"fara_drake/config/documents.py"}, readers


# --------------------------------------------------------------------- docs/specs.md


def _spec_docs():
    path = ROOT / "tools" / "spec_docs.py"
    spec = importlib.util.spec_from_file_location("spec_docs", path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_docs_specs_md_is_what_the_fields_say():
    """docs/specs.md is generated from the schemas; a field added, removed, renamed or
    re-documented without re-running tools/spec_docs.py fails here."""
    text = (ROOT / "docs" / "specs.md").read_text()
    assert text == _spec_docs().specs_markdown(), "run: python tools/spec_docs.py"
    for cls in (SweepFile, TuneFile, CalibrateFile, Group, PresetFile, ModelFile):
        for f in dataclasses.fields(cls):
            assert f"| `{f.name}` |" in text and f.metadata["doc"] in text


def test_the_docs_tool_reports_a_stale_file(tmp_path):
    """The tool itself, as a process: --check passes on the file as committed."""
    done = subprocess.run(
        [sys.executable, str(ROOT / "tools" / "spec_docs.py"), "--check"],
        capture_output=True,
        text=True,
        cwd=ROOT,
    )
    assert done.returncode == 0 and "up to date" in done.stdout, done.stdout + done.stderr
