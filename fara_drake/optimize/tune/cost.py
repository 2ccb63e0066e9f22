"""What a tuning costs before it starts (the command line checks it against --yes)."""

from __future__ import annotations

from ...sim.preflight import Cost, run_cost
from .trial import fast


def estimated_cost(spec, trials: int) -> Cost:
    """Every trial runs every train scenario (at the trial integration setting), plus a few
    faithful re-runs per method: a bound on the work a tuning starts."""
    runs = [run_cost(fast(s) if spec.fast_trials else s) for s in spec.train]
    faithful = [run_cost(s) for s in spec.train + spec.validate]
    per_method = trials * sum(c.seconds for c in runs) + 5 * sum(c.seconds for c in faithful)
    steps = trials * sum(c.steps for c in runs) + 5 * sum(c.steps for c in faithful)
    return Cost(
        steps=len(spec.methods) * steps,
        seconds=len(spec.methods) * per_method,
        bytes=max(c.bytes for c in faithful),
    )
