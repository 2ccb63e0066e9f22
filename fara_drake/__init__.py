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

from .config.scenario import PAPER_CASES, Scenario, apply_overrides, load_scenario
from .controllers import available, get_method, make_controller
from .errors import ControllerFailure, InputError, SimulationDiverged
from .sim import metrics
from .sim.diagram import build_diagram
from .sim.simulation import Trajectory, simulate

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
