"""Held joints (`[arm] hold = ["NAME=ANGLE", ...]`, `--hold`): a URDF's revolute or
continuous joint made a fixed joint at that angle (rad, 0 if omitted) in a copy of the
text, its transmission removed, so the methods control the rest: an ideal brake, the
link's inertia carried by the joint before it (plant/loading.py parses the copy).

Refused in one line (ScenarioError) naming the entry: a malformed or non-finite angle, a
joint listed twice, a joint the file lacks or that is not revolute or continuous, and an
angle outside the joint's `<limit>` range (`check_held_angle`).
"""

from __future__ import annotations

import re

from ..errors import ScenarioError
from .limits import range_text

_JOINT_TAG = r"<joint\b(?=[^>]*\btype\s*=)[^>]*?\bname\s*=\s*[\"']{}[\"'][^>]*>.*?</joint\s*>"
_TRANSMISSION = (
    r"<transmission\b[^>]*>(?:(?!</transmission>).)*?<joint\b[^>]*?name\s*=\s*"
    r"[\"']{}[\"'].*?</transmission\s*>"
)


def hold_entries(entries) -> list[tuple[str, float]]:
    """[arm] hold as (joint, angle) pairs; a bad entry is a ScenarioError naming it."""
    out = []
    for i, entry in enumerate(entries):
        name, sep, angle = str(entry).partition("=")
        try:
            value = float(angle) if sep else 0.0
        except ValueError:
            value = float("nan")
        if not name.strip() or not value == value or abs(value) == float("inf"):
            raise ScenarioError(
                f"arm.hold[{i}] = {entry!r}: expected JOINT or JOINT=ANGLE (rad, finite)"
            )
        twice = [k for k, (other, _) in enumerate(out) if other == name.strip()]
        if twice:
            raise ScenarioError(
                f"arm.hold[{i}] = {entry!r}: joint {name.strip()!r} is listed twice (also "
                f"arm.hold[{twice[0]}] = {entries[twice[0]]!r}); hold each joint once"
            )
        out.append((name.strip(), value))
    return out


def hold_joints(text: str, arm) -> str:
    """The URDF text with each held joint fixed at its angle and its transmission gone."""
    for i, (name, angle) in enumerate(hold_entries(arm.hold)):
        match = re.search(_JOINT_TAG.format(re.escape(name)), text, re.DOTALL)
        if match is None:
            raise ScenarioError(f"arm.hold: {arm.urdf!r} has no joint {name!r}")
        check_held_angle(match.group(0), f"arm.hold[{i}] = {arm.hold[i]!r}", name, angle)
        text = (
            text[: match.start()] + _fixed(match.group(0), name, angle, arm) + text[match.end() :]
        )
        text = re.sub(_TRANSMISSION.format(re.escape(name)), "", text, flags=re.DOTALL)
    return text


def _fixed(block: str, name: str, angle: float, arm) -> str:
    import numpy as np
    from pydrake.common.eigen_geometry import AngleAxis
    from pydrake.math import RollPitchYaw, RotationMatrix

    kind = _attribute(block, "joint", "type")
    if kind not in ("revolute", "continuous"):
        raise ScenarioError(
            f"arm.hold: joint {name!r} is {kind}; only revolute and continuous joints can be held"
        )
    xyz = _numbers(_attribute(block, "origin", "xyz"), 3)
    rpy = _numbers(_attribute(block, "origin", "rpy"), 3)
    axis = np.array(_numbers(_attribute(block, "axis", "xyz") or "1 0 0", 3))
    turn = RotationMatrix(AngleAxis(angle, axis / np.linalg.norm(axis)))
    held = RollPitchYaw(RotationMatrix(RollPitchYaw(rpy)).multiply(turn)).vector()
    parent, child = _attribute(block, "parent", "link"), _attribute(block, "child", "link")
    return (
        f'<joint name="{name}" type="fixed"><parent link="{parent}"/><child link="{child}"/>'
        f'<origin xyz="{_text(xyz)}" rpy="{_text(held)}"/>'
        f"</joint>"
    )


def check_held_angle(block: str, entry: str, name: str, angle: float) -> None:
    """A joint is held only inside its URDF `<limit lower upper>`, read as Drake reads it
    (a missing attribute is no bound; a continuous joint's given limits are kept): the
    range in which `run` also keeps q0 (plant/limits.py `check_start`)."""
    lower = float(_attribute(block, "limit", "lower") or "-inf")
    upper = float(_attribute(block, "limit", "upper") or "inf")
    if not lower <= angle <= upper:
        raise ScenarioError(
            f"{entry}: {angle:g} rad is outside the range {range_text(lower, upper)} of "
            f"joint {name!r} (its URDF <limit>); a joint is held inside its range"
        )


def _text(values) -> str:
    return " ".join(repr(float(x)) for x in values)


def _attribute(block: str, tag: str, name: str) -> str:
    match = re.search(rf"<{tag}\b[^>]*?\b{name}\s*=\s*[\"']([^\"']*)[\"']", block)
    return match.group(1) if match else ""


def _numbers(text: str, n: int) -> list[float]:
    values = [float(x) for x in text.split()] if text.strip() else [0.0] * n
    return values if len(values) == n else [0.0] * n
