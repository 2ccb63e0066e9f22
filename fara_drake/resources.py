"""The data that ships with the package: the arm models (`models/`) and the scenario
files (`scenarios/`), read through `importlib.resources`.

In the wheel they are the subpackages `fara_drake.models` and `fara_drake.scenarios`
(pyproject.toml maps the repository's top-level folders there); `models/package.xml`
names the ROS package `fara_drake`, so `package://fara_drake/fara_at2.urdf` resolves in
an installed package and in a source checkout alike.
"""

from __future__ import annotations

import importlib.resources
from pathlib import Path

from .errors import InputError

PACKAGE = "fara_drake"
FARA_AT2_URDF = f"package://{PACKAGE}/fara_at2.urdf"


def _data_dir(name: str) -> Path:
    """The folder of subpackage `fara_drake.<name>` (a real folder: both ship unzipped)."""
    try:
        return Path(str(importlib.resources.files(f"{PACKAGE}.{name}")))
    except ModuleNotFoundError:
        # `python -m` from a source checkout imports fara_drake/ from the working folder,
        # where the data sits beside the package rather than inside it.
        return Path(__file__).resolve().parent.parent / name


def models_dir() -> Path:
    return _data_dir("models")


def scenarios_dir() -> Path:
    return _data_dir("scenarios")


def package_map():
    """A Drake PackageMap that knows `package://fara_drake/...`."""
    from pydrake.multibody.parsing import PackageMap

    packages = PackageMap()
    packages.AddPackageXml(str(models_dir() / "package.xml"))
    return packages


def resolve_path(path_or_url: str) -> Path:
    """A file path for a plain path or a `package://` / `file://` URL; raises InputError
    naming the text if a package is unknown."""
    text = str(path_or_url)
    if "://" not in text:
        return Path(text)
    try:
        return Path(package_map().ResolveUrl(text))
    except RuntimeError as err:
        raise InputError(f"{text!r}: cannot be resolved ({str(err).splitlines()[0]})") from None
