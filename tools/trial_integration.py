"""How far the trials' cheaper integration (RK5, one fixed step per control period:
`fara_drake.optimize.tune.trial.fast`, used by tune and calibrate trials) moves each metric of the
ten paper runs against the faithful integration (RK3 at 0.25 ms). docs/integration.md,
"The trials' setting", quotes the table. About a minute on one core:

    .venv/bin/python tools/trial_integration.py
"""

from __future__ import annotations

import numpy as np

from fara_drake.config.scenario import PAPER_CASES
from fara_drake.controllers import PAPER_METHODS
from fara_drake.optimize.tune.trial import fast
from fara_drake.sim import metrics
from fara_drake.sim.simulation import simulate

KEYS = ("iae", "rmse", "chattering")


def change(case: str, method: str) -> dict[str, float]:
    """Largest relative change over the joints of each metric, fast against faithful."""
    scenario = PAPER_CASES[case]
    faithful = metrics.compute(simulate(scenario, method)).as_dict()
    trial = metrics.compute(simulate(fast(scenario), method)).as_dict()
    return {
        k: float(np.max(np.abs(np.asarray(trial[k]) / np.asarray(faithful[k]) - 1))) for k in KEYS
    }


def main():
    print("| case | method | IAE | RMSE | chattering |\n|---|---|---|---|---|")
    worst = dict.fromkeys(KEYS, 0.0)
    for case in PAPER_CASES:
        for method in PAPER_METHODS:
            c = change(case, method)
            worst = {k: max(worst[k], c[k]) for k in KEYS}
            print(
                f"| {case} | {method} | " + " | ".join(f"{100 * c[k]:.3g} %" for k in KEYS) + " |",
                flush=True,
            )
    print("| worst | | " + " | ".join(f"{100 * worst[k]:.3g} %" for k in KEYS) + " |")


if __name__ == "__main__":
    main()
