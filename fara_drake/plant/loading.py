"""Loading a published arm description into a MultibodyPlant, as published.

- Formats: whatever Drake's `Parser.AddModels` takes by file extension (URDF `.urdf`,
  SDFormat `.sdf`, MJCF `.xml`).
- Packages (`package://NAME/...`), all through one Drake `PackageMap`: the packages shipped
  with fara-drake, the `package.xml` files beside and below the arm's file, every folder on
  `ROS_PACKAGE_PATH`, and the scenario's `[arm] packages` (`NAME=DIR`, or a folder searched
  for `package.xml` files; the command line's `--package-path` adds to it). The arm's own
  file may be such a URL too (`resolve_arm_path`).
- Meshes that cannot be resolved (an unknown package, a missing file): the dynamics need
  no mesh, so a URDF is parsed from a copy of its text with every `<visual>` and
  `<collision>` element that names such a mesh removed; `missing_mesh_warning` is the one
  line that says so, naming the package. (SDFormat and MJCF files are parsed as they are.)
- Joint friction: Drake's MultibodyPlant ignores a URDF's `<dynamics friction>` and warns
  once per joint at every parse (24 lines for one `run` on the Unitree Z1). A URDF with
  non-zero friction is parsed from a copy of its text without the attribute, which changes
  nothing in the dynamics, and `joint_friction_warning` says so in one line per process,
  naming the joints (the scenario's `[friction] coulomb` is the friction fara-drake
  simulates).
- The base: a model that already joins a link to the world (`<joint type="fixed">` from
  a `world` link, as Drake's own Pendulum.urdf does) is used as it is; otherwise the link
  `arm.base_link`, by default the model's one root link, is welded to the world.
- Held joints (`[arm] hold = ["NAME=ANGLE", ...]`, a URDF's revolute or continuous joints):
  each is made a fixed joint at that angle (rad, 0 if omitted) in a copy of the text, its
  transmission removed, so the methods control the rest: an ideal brake, the link's
  inertia carried by the joint before it (plant/holding.py).
- Joints fara-drake cannot drive are refused in one line naming the joint and why
  (`check_joints`): floating, planar, ball and universal joints, prismatic joints (the
  methods, metrics and guards are in rad) and URDF `<mimic>` joints. Continuous joints are
  revolute joints without position limits (Drake keeps a `<limit>` they give).
"""

from __future__ import annotations

import os
import re
from pathlib import Path

from pydrake.multibody.parsing import PackageMap, Parser

from ..errors import ScenarioError
from ..resources import models_dir, package_map
from .holding import hold_joints

_WARNED: set = set()  # (file, packages) already reported in this process
_ELEMENT = re.compile(r"<(visual|collision)\b[^>]*?(?<!/)>.*?</\1\s*>", re.DOTALL)
_MESH = re.compile(r"(<mesh\b[^>]*?\bfilename\s*=\s*)([\"'])(.*?)\2", re.DOTALL)
_FRICTION = re.compile(r"(<dynamics\b[^>]*?)\s+friction\s*=\s*([\"'])(.*?)\2", re.DOTALL)
_JOINT_NAME = re.compile(r"<joint\b[^>]*?\bname\s*=\s*[\"']([^\"']*)[\"']")
_MIMIC = re.compile(
    r"<joint\b[^>]*?\bname\s*=\s*[\"']([^\"']*)[\"'][^>]*>(?:(?!</joint>).)*?"
    r"<mimic\b[^>]*?\bjoint\s*=\s*[\"']([^\"']*)[\"']",
    re.DOTALL,
)
REVOLUTE = "revolute"


def arm_package_map(arm) -> PackageMap:
    """The PackageMap for `arm` (see the module docstring for what it holds)."""
    return _package_map(arm.packages, beside=resolve_arm_path(arm.urdf, arm.packages).parent)


def resolve_arm_path(urdf: str, packages=()) -> Path:
    """The arm's file: a path as it is; a `package://` or `file://` URL through the same
    PackageMap as its meshes (the shipped packages, ROS_PACKAGE_PATH, `[arm] packages` and
    --package-path; not the arm's own folder, which only the resolved file names). An
    unknown package is a ScenarioError naming the URL."""
    text = str(urdf)
    if "://" not in text:
        return Path(text)
    try:
        return Path(_package_map(packages).ResolveUrl(text))
    except RuntimeError as err:
        first = str(err).strip().splitlines()[0] if str(err).strip() else "unknown package"
        raise ScenarioError(
            f"arm.urdf = {text!r}: cannot be resolved ({first}); give its package with "
            f"--package-path NAME=DIR, [arm] packages or ROS_PACKAGE_PATH"
        ) from None


def _package_map(entries, beside: Path | None = None) -> PackageMap:
    """The shipped packages, those beside and below `beside`, ROS_PACKAGE_PATH's, then the
    `[arm] packages` entries (which replace a package of the same name)."""
    packages = package_map()
    if beside is not None and beside.resolve() != models_dir().resolve():
        packages.PopulateFromFolder(str(beside))
    if os.environ.get("ROS_PACKAGE_PATH"):
        packages.PopulateFromRosPackagePath()
    for name, folder in package_entries(entries):
        if name:
            if packages.Contains(name):
                packages.Remove(name)
            packages.Add(name, folder)
        else:
            packages.PopulateFromFolder(folder)
    return packages


def package_entries(entries) -> list[tuple[str, str]]:
    """[arm] packages as (name, folder) pairs ("" for a folder to search); a folder that
    does not exist is a ScenarioError naming the entry."""
    out = []
    for i, entry in enumerate(entries):
        name, sep, folder = str(entry).rpartition("=") if "=" in str(entry) else ("", "", entry)
        if sep and not name.strip():
            raise ScenarioError(f"arm.packages[{i}] = {entry!r}: expected NAME=DIR or DIR")
        if not Path(folder).is_dir():
            raise ScenarioError(f"arm.packages[{i}] = {entry!r}: {folder!r} is no folder")
        out.append((name.strip(), str(Path(folder).resolve())))
    return out


def add_models(parser: Parser, arm) -> list:
    """The arm's model instances, parsed into `parser`'s plant with `arm_package_map`;
    a URDF's unresolvable meshes are left out (`missing_mesh_warning`)."""
    own = arm_package_map(arm)
    for name in own.GetPackageNames():  # ours win (a --package-path drake=DIR, say)
        if parser.package_map().Contains(name):
            parser.package_map().Remove(name)
    parser.package_map().AddMap(own)
    path = Path(arm.path)
    if arm.hold and path.suffix.lower() != ".urdf":
        raise ScenarioError(
            f"arm.hold = {list(arm.hold)}: holding joints works on URDF files "
            f"only; {arm.urdf!r} is not one"
        )
    try:
        if path.suffix.lower() != ".urdf":
            return parser.AddModels(str(path))
        text = path.read_text(encoding="utf-8")
        check_mimic(text, arm)
        held = hold_joints(text, arm) if arm.hold else text
        held, frictional = strip_joint_friction(held)
        stripped, missing = strip_missing_meshes(held, path.parent, parser.package_map())
        if not missing and not arm.hold and not frictional:
            return parser.AddModels(str(path))
        if missing:
            _warn_once((str(path), tuple(sorted(missing))), missing_mesh_warning(path, missing))
        if frictional:
            _warn_once((str(path), "friction"), joint_friction_warning(path, frictional))
        return parser.AddModelsFromString(stripped, "urdf")
    except (RuntimeError, ValueError, OSError, UnicodeDecodeError) as err:  # Drake's parser
        text = str(err).strip().splitlines()[0] if str(err).strip() else type(err).__name__
        raise ScenarioError(f"arm.urdf = {arm.urdf!r}: Drake cannot load it ({text})") from None


def strip_missing_meshes(text: str, folder: Path, packages: PackageMap):
    """(text without the <visual>/<collision> elements whose mesh cannot be resolved, with
    every other relative mesh path made absolute; {package or folder: [missing files]})."""
    missing: dict[str, list[str]] = {}

    def absolute(match):
        return match.group(1) + match.group(2) + _absolute(match.group(3), folder) + match.group(2)

    def keep(match):
        files = [m.group(3) for m in _MESH.finditer(match.group(0))]
        gone = [f for f in files if not _resolvable(f, folder, packages)]
        for f in gone:
            missing.setdefault(_package_of(f), []).append(f)
        return "" if gone else _MESH.sub(absolute, match.group(0))

    return _ELEMENT.sub(keep, text), missing


def _resolvable(filename: str, folder: Path, packages: PackageMap) -> bool:
    if filename.startswith("package://"):
        name, _, rest = filename[len("package://") :].partition("/")
        return packages.Contains(name) and (Path(packages.GetPath(name)) / rest).is_file()
    if filename.startswith("file://"):
        return Path(filename[len("file://") :]).is_file()
    return (folder / filename).is_file()


def _absolute(filename: str, folder: Path) -> str:
    if "://" in filename or Path(filename).is_absolute():
        return filename
    return str((folder / filename).resolve())


def _package_of(filename: str) -> str:
    if filename.startswith("package://"):
        return filename[len("package://") :].partition("/")[0]
    return ""


def missing_mesh_warning(path, missing: dict) -> str:
    """The one line that says which meshes were left out, and how to give them."""
    count = sum(len(files) for files in missing.values())
    names = sorted(p for p in missing if p)
    where = (
        f"package {', '.join(repr(n) for n in names)} is not on this machine or lacks the files"
        if names
        else "mesh files beside it are missing"
    )
    return (
        f"warning: {path}: {where}; loaded the dynamics without {count} visual/collision "
        f"mesh element(s) (give the package with --package-path NAME=DIR, [arm] packages "
        f"or ROS_PACKAGE_PATH)"
    )


def strip_joint_friction(text: str) -> tuple[str, list[str]]:
    """(the URDF text without `friction` attributes of `<dynamics>`, the joints that gave a
    non-zero one): Drake ignores the attribute, so the dynamics are the same."""
    joints = []

    def drop(match):
        try:
            nonzero = float(match.group(3)) != 0.0
        except ValueError:
            nonzero = True  # Drake's parser judges it; the attribute goes either way
        if nonzero:
            names = _JOINT_NAME.findall(text, 0, match.start())
            joints.append(names[-1] if names else "?")
        return match.group(1)

    return _FRICTION.sub(drop, text), joints


def joint_friction_warning(path, joints: list[str]) -> str:
    """The one line that says the URDF's joint friction is not simulated."""
    return (
        f"warning: {path}: Drake's MultibodyPlant does not simulate URDF joint friction; "
        f"the <dynamics friction> of {len(joints)} joint(s) ({', '.join(joints)}) is left "
        f"out (the scenario's [friction] coulomb is the friction simulated)"
    )


def _warn_once(key, message: str) -> None:
    import logging

    if key not in _WARNED:
        _WARNED.add(key)
        logging.getLogger("fara_drake").warning(message)


def check_mimic(text: str, arm) -> None:
    """A URDF <mimic> joint is refused: its motion is another joint's, not a controller's."""
    match = _MIMIC.search(text)
    if match:
        raise ScenarioError(
            f"arm.urdf = {arm.urdf!r}: joint {match.group(1)!r} mimics joint "
            f"{match.group(2)!r}; fara-drake drives independent joints only "
            f"(remove the <mimic> or the joint)"
        )


def weld_base(plant, arm, instances) -> None:
    """Fixes the arm to the world: nothing to do if a link is already joined to it (a
    weld is accepted, a free joint refused), else `arm.base_link` (default: the model's
    one root link) is welded. Call before Finalize."""
    world = plant.world_body().index()
    joints = [plant.get_joint(j) for i in instances for j in plant.GetJointIndices(i)]
    to_world = [j for j in joints if j.parent_body().index() == world]
    if to_world and not arm.base_link:
        return
    if to_world and arm.base_link:
        if any(j.child_body().name() == arm.base_link for j in to_world):
            return
        raise ScenarioError(
            f"arm.base_link = {arm.base_link!r}: the model already fixes link "
            f"{to_world[0].child_body().name()!r} to the world; leave "
            f"arm.base_link empty"
        )
    name = arm.base_link or root_link(plant, arm, instances, joints)
    where = [i for i in instances if plant.HasBodyNamed(name, i)]
    if not where:
        raise ScenarioError(
            f"arm.base_link = {name!r}: the model has no such link (links: "
            f"{', '.join(_links(plant, instances))})"
        )
    plant.WeldFrames(plant.world_frame(), plant.GetFrameByName(name, where[0]))


def root_link(plant, arm, instances, joints) -> str:
    """The model's one link that is no joint's child (the base); several are refused."""
    children = {j.child_body().index() for j in joints}
    roots = [
        plant.get_body(b).name()
        for i in instances
        for b in plant.GetBodyIndices(i)
        if b not in children
    ]
    if len(roots) != 1:
        raise ScenarioError(
            f"arm.base_link: {arm.urdf!r} has {len(roots)} root links "
            f"({', '.join(roots)}); name the base with arm.base_link or "
            f"--base-link"
        )
    return roots[0]


def _links(plant, instances) -> list[str]:
    return [plant.get_body(b).name() for i in instances for b in plant.GetBodyIndices(i)]


def check_joints(plant, arm) -> None:
    """Every moving joint is revolute (continuous included); after Finalize."""
    for index in plant.GetJointIndices():
        joint = plant.get_joint(index)
        kind = joint.type_name()
        if joint.num_velocities() == 0 or kind == REVOLUTE:
            continue
        why = (
            "its q is in m, and the methods' gains, metrics and guards are in rad"
            if kind == "prismatic"
            else f"it has {joint.num_velocities()} degrees of freedom; fara-drake drives "
            f"revolute joints with one actuator each"
        )
        if "floating" in kind:
            why += " (a free-flying base: fix it with arm.base_link)"
        raise ScenarioError(
            f"arm.urdf = {arm.urdf!r}: joint {joint.name()!r} is a {kind} joint; {why}"
        )
