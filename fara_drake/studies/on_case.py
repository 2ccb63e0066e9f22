"""The shipped studies on any scenario: `fara-drake study NAME --case FILE`.

A study's spec (scenarios/studies/NAME.toml) is read as shipped and its base replaced by
the case: a paper case or a scenario file (any arm). Every check a sweep makes at load
then runs on that base (each method's closed loop is built and its first sample run, each
axis's values applied), so a parameter that does not fit the arm (A5's Hbar of 3 values
on 6 joints, a preset's 3 torque limits) is refused naming the field, before any run.

Values per joint are sized to the arm:
- The initial-conditions studies (both, on any arm) draw an initial error on every joint
  of the case: one `initial_error[i]` axis per joint, each with the study's range cut to
  the errors that start the joint at least INSIDE inside its position range (q0 = q_d(0) -
  e), so no draw starts a run where it would stop at once. A joint with no such error is
  refused, naming it.
- The other studies' values are one number for every joint (noise levels, one torque
  limit for all, a payload, encoder counts), which fit any arm as they are.
"""

from __future__ import annotations

from ..config.scenario import PAPER_CASES, case_source, load_scenario, read_table_file
from ..errors import InputError, SweepError
from ..output.results import safe_name
from ..plant.limits import JointLimits
from ..resources import scenarios_dir

STUDIES_DIR = scenarios_dir() / "studies"
INITIAL_CONDITIONS = ("initial-conditions", "initial-conditions-6dof")
INSIDE = 0.05  # rad: a drawn q0 stays this far inside each joint's range


def case_label(case: str) -> str:
    """The case as one folder name: a paper case's name, or the scenario's own name."""
    return case if case in PAPER_CASES else safe_name(load_scenario(case).name)


def study_spec(name: str, case: str):
    """The sweep of shipped study `name` with `case` as its base (module docstring)."""
    from .sweep import spec_from_dict

    path = STUDIES_DIR / f"{name}.toml"
    data = read_table_file(path, SweepError)
    data["base"] = case_source(case)
    source = f"study {name!r} on {case}"
    if name in INITIAL_CONDITIONS:
        data["axis"] = initial_error_axes(data.get("axis", []), data["base"], source)
    return spec_from_dict(data, path.parent, source=source)


def initial_error_axes(axes: list, base: str, source: str) -> list[dict]:
    """One initial_error[i] axis per joint of `base`, each on the study's range (its
    first initial_error axis's) cut to errors that start joint i inside its range."""
    ranges = [a["range"] for a in axes if str(a.get("name", "")).startswith("initial_error[")]
    if not ranges:
        raise SweepError(f"{source}: the study has no initial_error axis to size")
    low, high = ranges[0]
    scenario = load_scenario(base)
    limits = _limits(scenario)
    q_d0 = scenario.reference.evaluate(0.0)[0]
    out = []
    for i in range(scenario.num_joints):
        lo = max(low, q_d0[i] - limits.upper[i] + INSIDE)
        hi = min(high, q_d0[i] - limits.lower[i] - INSIDE)
        if not lo < hi:
            raise SweepError(
                f"{source}: initial_error[{i}]: no error in [{low:g}, {high:g}] "
                f"starts joint {i + 1} inside its range {limits.range_text(i)} "
                f"(q_d(0) = {q_d0[i]:.3g} rad)"
            )
        out.append({"name": f"initial_error[{i}]", "range": [float(lo), float(hi)]})
    return out


def _limits(scenario) -> JointLimits:
    from ..plant.model import make_plant

    try:
        return JointLimits.of_plant(make_plant(scenario.arm))
    except InputError as err:
        raise SweepError(f"case: {err}") from None


def study_specs(name: str, case: str | None = None) -> list:
    """The sweeps study `name` runs (realworld: its four parts on each case), on `case`
    if given: what the command line checks and prices before starting it."""
    from .sweep import load_spec

    if name != "realworld":
        return [study_spec(name, case) if case else load_spec(STUDIES_DIR / f"{name}.toml")]
    from .realworld import CASES, PARTS, part_spec

    cases = [case_source(case)] if case else list(CASES)
    specs = []
    for part in PARTS:
        for c in cases:
            try:
                specs.append(part_spec(part, c))
            except InputError as err:  # the preset's values, say, do not fit the arm
                raise SweepError(f"study 'realworld' on {c}, part {part!r}: {err}") from None
    return specs


def study_cost(specs) -> tuple[int, object]:
    """(points, preflight.Cost) of a study's sweeps: their points and CPU time added up,
    the memory of the biggest single run."""
    from ..sim.preflight import Cost
    from .sweep import count_points, estimated_cost

    costs = [estimated_cost(spec) for spec in specs]
    cost = Cost(
        sum(c.steps for c in costs), sum(c.seconds for c in costs), max(c.bytes for c in costs)
    )
    return sum(count_points(spec) for spec in specs), cost
