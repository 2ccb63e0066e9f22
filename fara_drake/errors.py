"""Errors a user can act on."""


class SimulationDiverged(RuntimeError):
    """A closed-loop run left the admissible region: says when and which joint."""

    def __init__(self, time: float, joint: int, reason: str):
        self.time = time
        self.joint = joint
        super().__init__(f"simulation diverged at t = {time:.4f} s on joint {joint}: {reason}")
