"""One scenario as one Drake Diagram, simulated: the diagram, the simulator set-up and
divergence guard, the checks made before a run starts, and the metrics of a run."""

from . import metrics
from .diagram import ScenarioDiagram, build_diagram
from .preflight import check_inputs, run_cost
from .simulation import Trajectory, resolve_params, simulate, simulate_stages

__all__ = [
    "metrics",
    "ScenarioDiagram",
    "build_diagram",
    "Trajectory",
    "resolve_params",
    "simulate",
    "simulate_stages",
    "check_inputs",
    "run_cost",
]
