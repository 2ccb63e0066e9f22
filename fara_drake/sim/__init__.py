"""One scenario as one Drake Diagram, simulated: the diagram, the simulator set-up and
divergence guard, the checks made before a run starts, and the metrics of a run."""
