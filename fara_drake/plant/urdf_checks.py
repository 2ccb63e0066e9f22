"""A URDF's physical sanity, checked before Drake reads it.

Drake accepts some physically impossible arms with only a warning (a negative mass, an
inertia that breaks the triangle inequality), runs a massless moving link, and stops on
others with an assertion of its own (a joint whose lower limit exceeds its upper). Each is
bad input: `check_urdf` raises ScenarioError naming the file, the element and the rule.

The rules, for every link that a non-fixed joint moves (a link welded to the base carries
nothing the dynamics see):
- its mass is a finite number > 0 (a massless moving link makes the mass matrix depend on
  the rotor inertias alone, and is not an arm);
- its rotational inertia is finite and symmetric positive semi-definite with principal
  moments that satisfy the triangle inequality (each at most the sum of the other two, as
  for any real body); a relative 1e-9 of slack allows the rounding of a thin rod;
and for every joint with a <limit>, lower <= upper.

A file that is not well-formed XML is left to Drake's parser, whose message says where.
"""

from __future__ import annotations

import math
import os
import xml.etree.ElementTree as ET
from functools import lru_cache
from pathlib import Path
from xml.parsers import expat

import numpy as np

from ..errors import ScenarioError

TRIANGLE_SLACK = 1e-9
_INERTIA = ("ixx", "ixy", "ixz", "iyy", "iyz", "izz")


def check_urdf(path: str | Path, field: str = "arm.urdf") -> None:
    """Raises ScenarioError (module docstring) for a physically invalid URDF."""
    path = Path(path)
    if path.suffix.lower() != ".urdf":
        return
    try:
        stat = os.stat(path)
    except OSError:
        return  # the caller says it is missing
    problem = _problem(str(path), stat.st_mtime_ns, stat.st_size)
    if problem:
        raise ScenarioError(f"{field} = {str(path)!r}: {problem}")


@lru_cache(maxsize=64)
def _problem(path: str, mtime_ns: int, size: int) -> str | None:
    try:
        root = _parse(Path(path).read_bytes())
    except (expat.ExpatError, OSError, ValueError):
        return None
    moving = set()
    for joint in root.iter("joint"):
        name = joint.get("name", "?")
        child = joint.find("child")
        if joint.get("type", "fixed") != "fixed" and child is not None:
            moving.add(child.get("link"))
        problem = _limit_problem(joint, name)
        if problem:
            return problem
    for link in root.iter("link"):
        if link.get("name") in moving:
            problem = _link_problem(link, link.get("name"))
            if problem:
                return problem
    return None


def _parse(data: bytes) -> ET.Element:
    """The XML tree, without namespace processing: URDFs use prefixes such as `drake:`
    that they never declare, which Drake accepts."""
    parser, builder = expat.ParserCreate(), ET.TreeBuilder()
    parser.StartElementHandler = builder.start
    parser.EndElementHandler = builder.end
    parser.Parse(data, True)
    return builder.close()


def _number(element, key: str):
    try:
        value = float(element.get(key, "0"))
    except (TypeError, ValueError):
        return None
    return value if math.isfinite(value) else None


def _limit_problem(joint, name: str) -> str | None:
    limit = joint.find("limit")
    if limit is None or limit.get("lower") is None or limit.get("upper") is None:
        return None
    lower, upper = _number(limit, "lower"), _number(limit, "upper")
    if lower is None or upper is None:
        return (
            f"joint {name!r}: limit lower = {limit.get('lower')!r}, upper = "
            f"{limit.get('upper')!r} must be finite numbers"
        )
    if lower > upper:
        return f"joint {name!r}: limit lower = {lower:g} exceeds upper = {upper:g}"
    return None


def _link_problem(link, name: str) -> str | None:
    inertial = link.find("inertial")
    mass = inertial.find("mass") if inertial is not None else None
    value = _number(mass, "value") if mass is not None else 0.0
    if value is None or value <= 0:
        shown = mass.get("value") if mass is not None else "none given"
        return (
            f"link {name!r} is moved by a joint, so its mass must be a finite number "
            f"> 0 (kg), not {shown}"
        )
    inertia = inertial.find("inertia")
    values = [_number(inertia, k) if inertia is not None else 0.0 for k in _INERTIA]
    if any(v is None for v in values):
        return f"link {name!r}: its inertia must be six finite numbers ({', '.join(_INERTIA)})"
    return _inertia_problem(values, name)


def _inertia_problem(values, name: str) -> str | None:
    ixx, ixy, ixz, iyy, iyz, izz = values
    matrix = np.array([[ixx, ixy, ixz], [ixy, iyy, iyz], [ixz, iyz, izz]])
    moments = np.linalg.eigvalsh(matrix)
    scale = max(float(np.abs(moments).max()), 1e-300)
    shown = ", ".join(f"{m:.4g}" for m in moments)
    if moments[0] < -TRIANGLE_SLACK * scale:
        return f"link {name!r}: its inertia has a negative principal moment ({shown} kg m^2)"
    for k in range(3):
        others = moments.sum() - moments[k]
        if moments[k] > others + TRIANGLE_SLACK * scale:
            return (
                f"link {name!r}: its principal moments of inertia ({shown} kg m^2) break "
                f"the triangle inequality (each must be at most the sum of the other two)"
            )
    return None
