"""Step-halving study behind the default integrator and friction width (docs/integration.md).

For each of the ten paper runs (two cases x A1-A5) it simulates
- a ladder of fixed RK3 steps, each half the previous one;
- a ladder of Coulomb regularization widths down to the exact sign;
- the same run from initial states moved by 1e-12 rad, whose spread is the run's own
  noise floor: the sign terms of A1-A5 switch every sample, so sub-nanoradian metrics
  (A4/A5 RMSE) and the chattering index are averages over a chaotic fine structure and
  move by about 1 % under any perturbation, however small;
and reports how much every metric moves. The sign terms also make each run a sequence of
discrete decisions (which way to switch at each sample) that the smallest integration error
can flip, so two accurate integrators (RK3 and RK5 at the finest steps) disagree by a few
per cent on some metrics; that difference is part of the noise floor. A step passes when
halving it moves no metric by more than max(1 %, noise floor). Run with the package
installed (about 20 min on 2 cores; raw numbers go to the .json beside the report, by
default docs/integration-study.md and .json of this repository):

    .venv/bin/python tools/integration_study.py [--jobs 2] [--out docs/integration-study.md]
    .venv/bin/python tools/integration_study.py --report-only   # re-render from the .json
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path
from typing import NamedTuple

import numpy as np

from fara_drake.config.scenario import PAPER_CASES, apply_overrides
from fara_drake.controllers import PAPER_METHODS
from fara_drake.output.results import atomic_write_text
from fara_drake.runtime.pool import process_pool
from fara_drake.sim import metrics
from fara_drake.sim.simulation import simulate

KEYS = ("rmse", "iae", "convergence_time", "chattering")
STEPS = (1e-3, 5e-4, 2.5e-4, 1.25e-4)
WIDTHS = (1e-4, 1e-5, 1e-6, 1e-7, 0.0)
PERTURBATIONS = (1e-12, 2e-12, 3e-12)
TOLERANCE = 0.01
REPORT = Path(__file__).resolve().parent.parent / "docs" / "integration-study.md"


class Fixed(NamedTuple):
    """A fixed-step integrator setting (hashable: the study keys its runs by it)."""

    scheme: str
    max_step: float

    def overrides(self) -> dict:
        return {
            "simulator.integration_scheme": self.scheme,
            "simulator.max_step_size": self.max_step,
            "simulator.use_error_control": False,
        }


def fixed(h, scheme="runge_kutta3"):
    return Fixed(scheme, h)


def one(job):
    case, method, integrator, width, dq = job
    base = PAPER_CASES[case]
    scenario = apply_overrides(
        base,
        {
            **integrator.overrides(),
            "q0": list(np.add(base.q0, dq)),
            "friction.coulomb_width": width,
        },
    )
    start = time.perf_counter()
    m = metrics.compute(simulate(scenario, method))
    return job, time.perf_counter() - start, {k: np.array(getattr(m, k)) for k in KEYS}


def plan(width, floor_step):
    for case in PAPER_CASES:
        for method in PAPER_METHODS:
            for h in STEPS:
                yield case, method, fixed(h), width, 0.0
            yield case, method, fixed(STEPS[-1] * 2, "runge_kutta5"), width, 0.0
            for w in WIDTHS:
                if w != width:
                    yield case, method, fixed(floor_step), w, 0.0
            for dq in PERTURBATIONS:
                yield case, method, fixed(floor_step), width, dq


def change(a, b):
    """Per metric, the largest change over the joints: relative, or absolute in s for
    the convergence time (reported to the 1 ms sample)."""
    out = {}
    for k in KEYS:
        if k == "convergence_time":
            out[k] = float(np.nanmax(np.abs(a[k] - b[k])))
        else:
            out[k] = float(np.nanmax(np.abs(a[k] - b[k]) / np.abs(b[k])))
    return out


def main():
    parser = argparse.ArgumentParser()
    parser.add_argument("--jobs", type=int, default=2)
    parser.add_argument("--width", type=float, default=1e-7)
    parser.add_argument("--floor-step", type=float, default=2.5e-4)
    parser.add_argument("--out", default=str(REPORT))
    parser.add_argument("--report-only", action="store_true")
    args = parser.parse_args()
    raw = str(Path(args.out).with_suffix(".json"))
    if args.report_only:
        results = load(raw)
    else:
        todo = list(plan(args.width, args.floor_step))
        results = {}
        with process_pool(args.jobs) as pool:
            for i, (job, wall, m) in enumerate(pool.map(one, todo), 1):
                results[job] = (wall, m)
                case, method, spec, w, dq = job
                print(
                    f"[{i}/{len(todo)}] {case} {method} {spec.scheme} h={spec.max_step:g} "
                    f"width={w:g} dq={dq:g}: {wall:.2f} s",
                    flush=True,
                )
        atomic_write_text(raw, dump(results))
    text = Report(results, args.width, args.floor_step).markdown()
    atomic_write_text(args.out, text)
    print(f"wrote {args.out} and {raw}")


def dump(results) -> str:
    rows = [
        {
            "case": c,
            "method": m,
            "scheme": spec.scheme,
            "h": spec.max_step,
            "width": w,
            "dq": dq,
            "wall": wall,
            **{k: v.tolist() for k, v in metrics_.items()},
        }
        for (c, m, spec, w, dq), (wall, metrics_) in results.items()
    ]
    return json.dumps(rows, indent=1) + "\n"


def load(path):
    results = {}
    with open(path) as f:
        for row in json.load(f):
            job = (
                row["case"],
                row["method"],
                fixed(row["h"], row["scheme"]),
                row["width"],
                row["dq"],
            )
            results[job] = (row["wall"], {k: np.array(row[k], dtype=float) for k in KEYS})
    return results


class Report:
    def __init__(self, results, width, floor_step):
        self.r, self.width, self.floor_step = results, width, floor_step

    def get(self, case, method, spec, width=None, dq=0.0):
        return self.r[(case, method, spec, self.width if width is None else width, dq)]

    def floor(self, case, method):
        """Spread over 1e-12 rad initial perturbations and between RK3 and RK5 at the
        finest steps: what no integrator setting can resolve."""
        runs = [self.get(case, method, fixed(self.floor_step))[1]]
        runs += [self.get(case, method, fixed(self.floor_step), dq=dq)[1] for dq in PERTURBATIONS]
        finest = self.get(case, method, fixed(STEPS[-1]))[1]
        rk5 = self.get(case, method, fixed(STEPS[-1] * 2, "runge_kutta5"))[1]
        spread = [change(a, runs[0]) for a in runs[1:]] + [change(finest, rk5)]
        return {k: max(d[k] for d in spread) for k in KEYS}

    def markdown(self) -> str:
        out = [
            "# Step-halving study (generated by `tools/integration_study.py`)",
            "",
            f"Friction width {self.width:g} rad/s unless stated. Cells: largest change over "
            "the three joints, relative for RMSE, IAE and chattering, absolute in s for the "
            "convergence time. Wall: seconds per 15 s run, two runs in parallel.",
            "",
        ]
        out += self.step_table() + [""] + self.width_table() + [""]
        return "\n".join(out)

    def step_table(self):
        rows = [
            "## Fixed-step RK3: halving the step",
            "",
            "Pass: halving moves no metric by more than max(1 %, noise floor). Noise floor: "
            "spread over initial states moved by 1e-12 rad and between RK3 at "
            f"{STEPS[-1]:g} s and RK5 at {STEPS[-1] * 2:g} s. Last columns: against that RK5 run.",
            "",
            "| case | method | h s | wall s | RMSE | IAE | conv s | chatter "
            "| noise floor RMSE / chatter | pass | vs RK5: RMSE | IAE |",
            "|---|---|---|---|---|---|---|---|---|---|---|---|",
        ]
        passing = {h: True for h in STEPS[:-1]}
        for case in PAPER_CASES:
            for method in PAPER_METHODS:
                floor = self.floor(case, method)
                ref = self.get(case, method, fixed(STEPS[-1] * 2, "runge_kutta5"))[1]
                for i, h in enumerate(STEPS):
                    wall, m = self.get(case, method, fixed(h))
                    vs_ref = change(m, ref)
                    if i + 1 == len(STEPS):
                        cells, ok = " | | | ", ""
                    else:
                        d = change(m, self.get(case, method, fixed(STEPS[i + 1]))[1])
                        good = all(
                            d[k]
                            <= max(TOLERANCE, floor[k]) + (1e-3 if k == "convergence_time" else 0)
                            for k in KEYS
                        )
                        passing[h] &= good
                        cells, ok = _cells(d), "yes" if good else "**no**"
                    rows.append(
                        f"| {case} | {method} | {h:g} | {wall:.2f} | {cells} | "
                        f"{floor['rmse']:.1e} / {floor['chattering']:.1e} | {ok} | "
                        f"{vs_ref['rmse']:.1e} | {vs_ref['iae']:.1e} |"
                    )
        rows += [
            "",
            "Steps that pass on all ten runs: "
            + (", ".join(f"{h:g} s" for h, ok in passing.items() if ok) or "none")
            + ".",
        ]
        return rows

    def width_table(self):
        rows = [
            "## Coulomb sign regularization width",
            "",
            f"RK3, fixed step {self.floor_step:g} s. Change of each metric from width "
            f"{self.width:g} rad/s (the default) to the width shown; 0 is the exact sign.",
            "",
            "| case | method | width rad/s | RMSE | IAE | conv s | chatter |",
            "|---|---|---|---|---|---|---|",
        ]
        for case in PAPER_CASES:
            for method in PAPER_METHODS:
                base = self.get(case, method, fixed(self.floor_step))[1]
                for w in WIDTHS:
                    if w == self.width:
                        continue
                    m = self.get(case, method, fixed(self.floor_step), width=w)[1]
                    rows.append(f"| {case} | {method} | {w:g} | {_cells(change(m, base))} |")
        return rows


def _cells(d):
    return " | ".join(f"{d[k]:.1e}" for k in KEYS)


if __name__ == "__main__":
    main()
