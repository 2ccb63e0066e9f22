"""The golden metrics' noise floors: each paper run again as it is and with q0 moved by
+-1e-12 rad (as much as any floating-point reordering moves it: another CPU's math-library
kernel, another Drake version), the runs that stick also by +-1e-13, 1e-14 and 1e-15, and
the largest change of each metric against tests/golden/paper_metrics.json (relative;
absolute in s for the convergence time).
Writes tests/golden/noise_floor.json, which tests/sim/test_golden.py reads (its tolerance is
three times the floor, at least 1e-6), and prints the table of docs/testing.md. A few
minutes on two cores:

    .venv/bin/python tools/golden_noise.py
"""

from __future__ import annotations

import json
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import numpy as np

from fara_drake.config.scenario import PAPER_CASES
from fara_drake.controllers import PAPER_METHODS
from fara_drake.output.results import atomic_write_text
from fara_drake.sim import metrics
from fara_drake.sim.simulation import simulate

GOLDEN_DIR = Path(__file__).resolve().parent.parent / "tests" / "golden"
KEYS = ("rmse", "iae", "chattering", "max_abs_torque", "convergence_time")
SHIFTS = (0.0, 1e-12, -1e-12)  # rad; 0: this machine's own run against the stored one
MORE_SHIFTS = (1e-13, -1e-13, 1e-14, -1e-14, 1e-15, -1e-15)  # for the runs that stick
CHAOTIC = 1e-6  # a run whose floor exceeds this anywhere gets MORE_SHIFTS too


def movement(job: tuple[str, float]) -> dict[str, float]:
    """How far each metric of `run` moves (against the golden file) with q0 shifted."""
    run, shift = job
    case, method = run.split("-")
    golden = json.loads((GOLDEN_DIR / "paper_metrics.json").read_text())[run]
    scenario = PAPER_CASES[case]
    scenario = scenario.replace(q0=tuple(np.asarray(scenario.q0) + shift))
    measured = metrics.compute(simulate(scenario, method)).as_dict()
    moved = {}
    for key in KEYS:
        a, b = np.asarray(measured[key], float), np.asarray(golden[key], float)
        change = np.abs(a - b) if key == "convergence_time" else np.abs(a - b) / np.abs(b)
        moved[key] = float(np.nanmax(change))
    return moved


def worst(jobs, pool) -> dict[str, dict[str, float]]:
    """The largest movement of each metric per run over its jobs."""
    out: dict[str, dict[str, float]] = {}
    for (run, _), moved in zip(jobs, pool.map(movement, jobs), strict=True):
        floor = out.setdefault(run, dict.fromkeys(KEYS, 0.0))
        for key in KEYS:
            floor[key] = max(floor[key], moved[key])
    return out


def main():
    runs = [f"{case}-{method}" for case in PAPER_CASES for method in PAPER_METHODS]
    with ProcessPoolExecutor(2) as pool:
        floors = worst([(run, shift) for run in runs for shift in SHIFTS], pool)
        chaotic = [run for run in runs if max(floors[run].values()) > CHAOTIC]
        more = worst([(run, shift) for run in chaotic for shift in MORE_SHIFTS], pool)
    for run, floor in more.items():
        floors[run] = {key: max(floors[run][key], floor[key]) for key in KEYS}
    print("| run | RMSE | IAE | chattering | peak torque | convergence time (s) |")
    print("|---|---|---|---|---|---|")
    for run, w in floors.items():
        print(f"| {run} | " + " | ".join(f"{w[k]:.1e}" for k in KEYS) + " |")
    note = (
        f"largest change of each metric against paper_metrics.json when q0 moves by "
        f"{', '.join(f'{s:g}' for s in SHIFTS)} rad, and for the runs moving by more than "
        f"{CHAOTIC:g} also by {', '.join(f'{s:g}' for s in MORE_SHIFTS)} (relative; "
        f"absolute s for convergence_time); written by tools/golden_noise.py"
    )
    atomic_write_text(
        GOLDEN_DIR / "noise_floor.json", json.dumps({"_note": note, **floors}, indent=1) + "\n"
    )


if __name__ == "__main__":
    main()
