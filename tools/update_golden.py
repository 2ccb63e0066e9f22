"""Regenerates tests/golden/paper_metrics.json from fresh simulations of the ten paper runs.

Run it only after a change that is meant to change results (a new integrator, a new
model, a new Drake version), and say why in the commit; `tests/sim/test_golden.py` fails on any
other change:

    .venv/bin/python tools/update_golden.py

It records the Drake version and machine it ran on. Then run tools/golden_noise.py (the
floors the test allows); after moving to a new Drake version, also set the pin in
.ci/constraints.txt to it.
"""

from __future__ import annotations

import json
import platform
from importlib.metadata import version
from pathlib import Path

from fara_drake.config.scenario import PAPER_CASES
from fara_drake.controllers import PAPER_METHODS
from fara_drake.output.results import atomic_write_text, json_safe
from fara_drake.sim import metrics
from fara_drake.sim.simulation import simulate

GOLDEN = Path(__file__).resolve().parent.parent / "tests" / "golden" / "paper_metrics.json"


def main():
    table = {
        "_environment": {
            "drake": version("drake"),
            "machine": platform.machine(),
            "note": "recorded by tools/update_golden.py; tests/sim/test_golden.py allows each "
            "metric three times its noise floor (noise_floor.json), at least 1e-6",
        }
    }
    for case in PAPER_CASES:
        for method in PAPER_METHODS:
            m = metrics.compute(simulate(PAPER_CASES[case], method))
            table[f"{case}-{method}"] = json_safe(m.as_dict())
            print(f"{case}-{method}: RMSE {m.rmse}", flush=True)
    atomic_write_text(GOLDEN, json.dumps(table, indent=1) + "\n")
    print(f"wrote {GOLDEN}")


if __name__ == "__main__":
    main()
