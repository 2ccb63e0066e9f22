"""Speed benchmark: one 15 s run of Case 2 (sinusoidal) under each method, against the
cost of the physics alone and against Drake's native computed-torque controller
(InverseDynamicsController, C++, sampled by zero-order holds: a cost reference only; the
CTC baseline is a sampled system like A1-A5, fara_drake/controllers/ctc.py).

    .venv/bin/python benchmarks/run.py [--repeats 5] [--parallel]

Reports the median wall time over repeats (all methods interleaved in one process, so the
ratios share the machine's state), the real-time factor, the ratio to the plant-only floor
(same plant, forces, integrator and loggers, torque from a constant source) and to
Drake's IDC,
as a Markdown table and benchmarks/results/latest.json. With --parallel it also times the
ten paper runs of `reproduce` on 1 process and on all cores."""

from __future__ import annotations

import argparse
import json
import os
import platform
import statistics
import sys
import time
from importlib import metadata
from pathlib import Path

import numpy as np
from pydrake.systems.controllers import InverseDynamicsController
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import ConstantVectorSource, MatrixGain, ZeroOrderHold

from fara_drake.config.scenario import PAPER_CASES
from fara_drake.controllers import PAPER_METHODS
from fara_drake.controllers.ctc import CTCParams
from fara_drake.output.results import atomic_write_text
from fara_drake.plant.nominal import NominalModel
from fara_drake.sim.simulation import simulate

CASE = "sinusoidal"
NATIVE = "Drake IDC"
METHODS = ("plant only", NATIVE, "CTC") + PAPER_METHODS


def holding_torque(scenario):
    """The torque that holds the arm at q0 against gravity: a constant source."""
    _, _, g = NominalModel(scenario.arm, 1.0).terms(
        np.asarray(scenario.q0), np.zeros(scenario.num_joints)
    )
    source = ConstantVectorSource(g)
    source.set_name("plant only")
    return source


def native_ctc(scenario):
    """Drake's InverseDynamicsController on the nominal model (CTC's gains), its reference
    and torque held every control period: the C++ controller a Python law is priced
    against. (Its torque at t_k sees the reference of t_(k-1); cost is all it is for.)"""
    n, period = scenario.num_joints, scenario.control_period
    nominal = NominalModel(scenario.arm, scenario.model_uncertainty)
    builder = DiagramBuilder()
    gains = CTCParams()
    idc = builder.AddSystem(
        InverseDynamicsController(
            nominal.plant,
            gains.per_joint("kp", n),
            gains.per_joint("ki", n),
            gains.per_joint("kd", n),
            True,
            nominal.context,
        )
    )
    eye, zero = np.eye(n), np.zeros((n, n))
    desired = builder.AddSystem(MatrixGain(np.block([[eye, zero, zero], [zero, eye, zero]])))
    acceleration = builder.AddSystem(MatrixGain(np.hstack([zero, zero, eye])))
    sampled = builder.AddSystem(ZeroOrderHold(period, 3 * n))
    hold = builder.AddSystem(ZeroOrderHold(period, n))
    builder.Connect(sampled.get_output_port(), desired.get_input_port())
    builder.Connect(sampled.get_output_port(), acceleration.get_input_port())
    builder.Connect(desired.get_output_port(), idc.get_input_port_desired_state())
    builder.Connect(acceleration.get_output_port(), idc.get_input_port_desired_acceleration())
    builder.Connect(idc.get_output_port_control(), hold.get_input_port())
    builder.ExportInput(idc.get_input_port_estimated_state(), "state")
    builder.ExportInput(sampled.get_input_port(), "reference")
    builder.ExportOutput(hold.get_output_port(), "torque")
    diagram = builder.Build()
    diagram.set_name(NATIVE)
    return diagram


def time_one(method, scenario) -> float:
    controller = {"plant only": holding_torque, NATIVE: native_ctc}.get(method)
    controller = controller(scenario) if controller else method
    start = time.perf_counter()
    simulate(scenario, controller)
    return time.perf_counter() - start


def machine() -> dict:
    cpu = platform.processor()
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    versions = {n: metadata.version(n) for n in ("fara-drake", "drake", "numpy")}
    return {"cpu": cpu, "cores": os.cpu_count(), "python": platform.python_version(), **versions}


def bench_methods(repeats: int) -> dict:
    scenario = PAPER_CASES[CASE]
    for method in METHODS:  # warm-up: imports, first Drake allocations
        time_one(method, scenario.replace(duration=0.2))
    samples = {m: [] for m in METHODS}
    for _ in range(repeats):
        for method in METHODS:
            samples[method].append(time_one(method, scenario))
    median = {m: statistics.median(v) for m, v in samples.items()}
    return {
        m: {
            "median_s": median[m],
            "samples_s": samples[m],
            "real_time_factor": scenario.duration / median[m],
            "vs_plant_only": median[m] / median["plant only"],
            "vs_native": median[m] / median[NATIVE],
        }
        for m in METHODS
    }


def bench_step_compute(steps: int) -> dict:
    """Each method's compute time per step in `fara-drake serve`'s loop (the same code
    path, statuses made in-process), in ms, against the control period."""
    from fara_drake.hardware.step_cost import step_compute_times
    from fara_drake.hardware.timing import distribution

    scenario = PAPER_CASES[CASE]
    out = {}
    for method in ("CTC",) + PAPER_METHODS + ("A5R",):
        d = distribution(step_compute_times(scenario, method, steps)[1:])  # after the first
        d["budget_ms"] = scenario.control_period * 1e3
        d["p99_of_budget"] = d["p99"] / d["budget_ms"]
        out[method] = d
    return out


def bench_parallel() -> dict:
    import tempfile

    from fara_drake.reproduce.runs import paper_specs, run_all

    specs = [s for s in paper_specs() if s.label in PAPER_METHODS]
    walls = {}
    for jobs in (1, os.cpu_count() or 1):
        with tempfile.TemporaryDirectory() as tmp:
            start = time.perf_counter()
            run_all(specs, Path(tmp), jobs)
            walls[jobs] = time.perf_counter() - start
    serial, parallel = walls[1], walls[max(walls)]
    return {
        "runs": len(specs),
        "wall_s": {str(k): v for k, v in walls.items()},
        "speed_up": serial / parallel,
    }


def markdown(result) -> str:
    lines = [
        f"Case 2 ({CASE}), 15 s, median of {result['repeats']} runs; "
        f"{result['machine']['cpu']}, {result['machine']['cores']} cores, "
        f"drake {result['machine']['drake']}.",
        "",
        f"| method | wall s | real-time factor | x plant only | x {NATIVE} |",
        "|---|---|---|---|---|",
    ]
    for m, r in result["methods"].items():
        lines.append(
            f"| {m} | {r['median_s']:.3f} | {r['real_time_factor']:.1f} | "
            f"{r['vs_plant_only']:.2f} | {r['vs_native']:.2f} |"
        )
    if "step_compute" in result:
        lines += [
            "",
            "Controller compute time per step in `fara-drake serve`'s loop "
            f"({next(iter(result['step_compute'].values()))['count']} steps each):",
            "",
            "| method | p50 ms | p99 ms | max ms | p99 / 1 ms budget |",
            "|---|---|---|---|---|",
        ]
        for m, d in result["step_compute"].items():
            lines.append(
                f"| {m} | {d['p50']:.3f} | {d['p99']:.3f} | {d['max']:.3f} | "
                f"{d['p99_of_budget']:.2f} |"
            )
    if "parallel" in result:
        p = result["parallel"]
        walls = ", ".join(f"{k} process(es) {v:.1f} s" for k, v in p["wall_s"].items())
        lines += ["", f"The {p['runs']} paper runs: {walls}; speed-up {p['speed_up']:.2f}x."]
    return "\n".join(lines)


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--parallel", action="store_true")
    parser.add_argument(
        "--steps",
        type=int,
        default=2000,
        help="controller steps timed per method in serve's loop (0: none)",
    )
    parser.add_argument("--out", default=str(Path(__file__).parent / "results" / "latest.json"))
    args = parser.parse_args()
    result = {
        "machine": machine(),
        "repeats": args.repeats,
        "case": CASE,
        "methods": bench_methods(args.repeats),
    }
    if args.steps > 0:
        result["step_compute"] = bench_step_compute(args.steps)
    if args.parallel:
        result["parallel"] = bench_parallel()
    text = markdown(result)
    result["markdown"] = text
    atomic_write_text(args.out, json.dumps(result, indent=2) + "\n")
    print(text)
    print(f"\nwrote {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
