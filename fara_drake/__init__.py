"""fara-drake: the Samsung FARA AT2 arm in Drake and the controllers of
"A Novel Model-Free Nonsingular Fixed-Time Sliding Mode Control Method for
Robotic Arm Systems" (A1-A5), ready to run, compare and extend.

The public API, scenario data in and metrics out:

    from fara_drake import load_scenario, simulate, metrics
    scenario = load_scenario("sinusoidal")
    run = simulate(scenario, "A5")
    print(metrics.compute(run).rmse)

The subpackages, lowest layer first (README.md, Layout): `plant` and `runtime`;
`controllers` and `output`; `paper`; `config`; `sim`; `studies`, `optimize` and `hardware`;
`reproduce`; `cli`.
"""

from __future__ import annotations

from importlib import import_module

TYPE_CHECKING = False  # typing's own, without importing typing (it costs ~10 ms at start)

# Each name of the API and the module it lives in, imported on first use (PEP 562): `import
# fara_drake.cli` then runs no Drake import before the command line can hold Ctrl-C
# (cli/startup.py), and `import fara_drake.errors` stays light.
EXPORTS = {
    "PAPER_CASES": "config.scenario",
    "Scenario": "config.scenario",
    "apply_overrides": "config.scenario",
    "load_scenario": "config.scenario",
    "available": "controllers",
    "get_method": "controllers",
    "make_controller": "controllers",
    "ControllerFailure": "errors",
    "InputError": "errors",
    "SimulationDiverged": "errors",
    "metrics": "sim.metrics",  # a module
    "build_diagram": "sim.diagram",
    "Trajectory": "sim.simulation",
    "simulate": "sim.simulation",
}

if TYPE_CHECKING:  # what a type checker or an editor reads
    from .config.scenario import PAPER_CASES, Scenario, apply_overrides, load_scenario
    from .controllers import available, get_method, make_controller
    from .errors import ControllerFailure, InputError, SimulationDiverged
    from .sim import metrics
    from .sim.diagram import build_diagram
    from .sim.simulation import Trajectory, simulate


def __getattr__(name: str):
    if name not in EXPORTS:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    module = import_module(f"{__name__}.{EXPORTS[name]}")
    value = module if module.__name__.endswith(f".{name}") else getattr(module, name)
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(EXPORTS))


__version__ = "0.1.0"

__all__ = [
    "PAPER_CASES",
    "Scenario",
    "apply_overrides",
    "load_scenario",
    "available",
    "get_method",
    "make_controller",
    "ControllerFailure",
    "InputError",
    "SimulationDiverged",
    "metrics",
    "build_diagram",
    "Trajectory",
    "simulate",
]
