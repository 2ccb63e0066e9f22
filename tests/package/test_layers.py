"""The package's layers. Each subpackage imports only from the layers below it (the
order is README.md's Layout section), so there are no import cycles between subpackages;
and importing the library leaves matplotlib's global state (backend, rcParams) as the
caller set it."""

from __future__ import annotations

import ast
import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

PACKAGE = Path(__file__).resolve().parents[2] / "fara_drake"
# Lowest first. A module may import its own layer's siblings and any lower layer.
LAYERS = [
    {"errors", "resources"},
    {"plant", "runtime"},
    {"controllers", "output"},
    {"paper"},
    {"config"},
    {"sim"},
    {"studies", "optimize", "hardware"},
    {"reproduce"},
    {"cli"},
]
RANK = {name: rank for rank, names in enumerate(LAYERS) for name in names}


def module_name(path: Path) -> str:
    parts = path.relative_to(PACKAGE.parent).with_suffix("").parts
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def imported_modules(source: str, module: str, is_package: bool) -> set[str]:
    """Absolute names of every fara_drake module `source` (of `module`) imports, relative
    ones resolved; `from X import Y` also counts X.Y, since Y may be a submodule."""
    package = module if is_package else module.rpartition(".")[0]
    found = set()
    for node in ast.walk(ast.parse(source)):
        if isinstance(node, ast.Import):
            found |= {alias.name for alias in node.names}
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = package.split(".")
                base = base[: len(base) - (node.level - 1)]
                origin = ".".join(base + ([node.module] if node.module else []))
            else:
                origin = node.module
            found.add(origin)
            found |= {f"{origin}.{alias.name}" for alias in node.names}
    return {name for name in found if name.startswith("fara_drake.")}


def layer_of(module: str) -> str:
    """The subpackage (or top-level module) a module belongs to: fara_drake.sim.metrics ->
    sim; fara_drake.errors -> errors."""
    return module.split(".")[1]


def modules():
    """(path, module name) of every module of the package but its top-level __init__ (the
    public API, which re-exports from every layer)."""
    for path in sorted(PACKAGE.rglob("*.py")):
        if path != PACKAGE / "__init__.py":
            yield path, module_name(path)


def upward_imports(path: Path, name: str) -> list[str]:
    """The fara_drake modules `name` imports that sit in a higher layer than its own."""
    own = RANK[layer_of(name)]
    found = imported_modules(path.read_text(), name, path.name == "__init__.py")
    return sorted(n for n in found if n != "fara_drake" and RANK[layer_of(n)] > own)


def test_the_import_checker_resolves_relative_imports():
    found = imported_modules(
        "from ..reproduce.runs import x\nfrom .. import reproduce\n"
        "import fara_drake.reproduce.report\nimport numpy\n",
        "fara_drake.studies.sweep",
        False,
    )
    assert found == {
        "fara_drake.reproduce",
        "fara_drake.reproduce.report",
        "fara_drake.reproduce.runs",
        "fara_drake.reproduce.runs.x",
    }
    found = imported_modules(
        "from ..sim import metrics\nfrom .base import y\n", "fara_drake.controllers.a1_smc", False
    )
    assert found == {
        "fara_drake.sim",
        "fara_drake.sim.metrics",
        "fara_drake.controllers.base",
        "fara_drake.controllers.base.y",
    }
    found = imported_modules("from .main import main\n", "fara_drake.cli", True)
    assert found == {"fara_drake.cli.main", "fara_drake.cli.main.main"}


def test_the_layer_check_catches_an_upward_import(tmp_path):
    """A plant module importing the simulation layer is reported."""
    fake = tmp_path / "model.py"
    fake.write_text("from ..sim.simulation import simulate\nfrom ..errors import InputError\n")
    assert upward_imports(fake, "fara_drake.plant.model") == [
        "fara_drake.sim.simulation",
        "fara_drake.sim.simulation.simulate",
    ]


def test_every_subpackage_has_a_layer():
    found = {layer_of(name) for _, name in modules()}
    assert found <= set(RANK), f"subpackages with no layer: {found - set(RANK)}"
    assert {"plant", "controllers", "sim", "config", "cli", "reproduce"} <= found


def test_no_module_imports_a_higher_layer():
    offenders = {}
    for path, name in modules():
        found = upward_imports(path, name)
        if found:
            offenders[str(path.relative_to(PACKAGE.parent))] = found
    assert not offenders, f"imports of a higher layer: {offenders}"


CHECK_GLOBAL_STATE = """
import json, sys
import matplotlib
before = (matplotlib.get_backend(), dict(matplotlib.rcParams))
import fara_drake.studies.sweep, fara_drake.studies.shipped
import fara_drake.output.plotting, fara_drake.reproduce.figures
imported = (matplotlib.get_backend(), dict(matplotlib.rcParams))
from fara_drake.output.plotting import save, subplots
fig, ax = subplots(figsize=(2, 2))
ax.plot([0, 1], [1, 0])
ax.legend(["a line"])
save(fig, sys.argv[1])
drawn = (matplotlib.get_backend(), dict(matplotlib.rcParams))
def changed(a, b):
    keys = [k for k in a[1] if a[1][k] != b[1][k]]
    return {"backend": [a[0], b[0]], "rc": {k: [repr(a[1][k]), repr(b[1][k])] for k in keys}}
print(json.dumps({"imported": changed(before, imported), "drawn": changed(before, drawn),
                  "pyplot": "matplotlib.pyplot" in sys.modules}))
"""


@pytest.mark.parametrize("backend", ["svg", "template"])
def test_importing_and_plotting_leave_matplotlib_alone(tmp_path, backend):
    """In a fresh interpreter with a non-Agg backend chosen, importing the sweep, study,
    plotting and figure modules and then drawing and saving a figure changes neither the
    backend nor any rcParam, and never loads pyplot."""
    png = tmp_path / "figure.png"
    env = {**os.environ, "MPLBACKEND": backend}
    done = subprocess.run(
        [sys.executable, "-c", CHECK_GLOBAL_STATE, str(png)],
        env=env,
        cwd=PACKAGE.parent,
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert done.returncode == 0, done.stderr[-3000:]
    report = json.loads(done.stdout.strip().splitlines()[-1])
    for stage in ("imported", "drawn"):
        assert report[stage]["backend"] == [backend, backend], stage
        assert report[stage]["rc"] == {}, stage
    assert not report["pyplot"]
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
