"""The two-process timing note of docs/hardware.md: `fara-drake plant` and `fara-drake serve`
over UDP multicast on this machine, for each method at each control rate, with the
in-process run of the same scenario with one period of sensor delay beside it. Prints a
Markdown table and writes results/hardware/timing.json. About 10-15 s per session:

    .venv/bin/python tools/hardware_timing.py --methods A4,A5,A5R --rates 1000
    .venv/bin/python tools/hardware_timing.py --methods A5R --rates 1000,500,250,100
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
from dataclasses import replace
from pathlib import Path

import numpy as np

from fara_drake.metrics import compute
from fara_drake.results import atomic_write_text
from fara_drake.scenario import PAPER_CASES
from fara_drake.simulation import simulate

CASE = "sinusoidal"


def rate_settings(rate: float) -> list[str]:
    """--set options for a control rate: the period, and an integration step of a quarter
    period (the arm polls LCM once per step, so its deadline is T minus one step)."""
    period = 1.0 / rate
    return ["--set", f"control_period={period!r}",
            "--set", f"simulator.max_step_size={min(2.5e-4, period / 4)!r}"]


def session(method: str, rate: float, duration: float, port: int, folder: Path) -> dict:
    url = f"udpm://239.255.76.67:{port}?ttl=0"
    common = ["--case", CASE, "--lcm", url, "--duration", str(duration)] + rate_settings(rate)
    cli = [sys.executable, "-m", "fara_drake.cli"]
    arm = subprocess.Popen(cli + ["plant", *common, "--watchdog", "1", "--out",
                                  str(folder / "arm")], stdout=subprocess.DEVNULL,
                           stderr=subprocess.PIPE, text=True)
    ctrl = subprocess.run(cli + ["serve", *common, "--controller", method, "--stale-periods",
                                 str(int(rate)), "--out", str(folder / "ctrl")],
                          capture_output=True, text=True)
    _, arm_err = arm.communicate()
    result = {"method": method, "rate_hz": rate, "serve_exit": ctrl.returncode,
              "plant_exit": arm.returncode, "errors": (ctrl.stderr + arm_err).strip()}
    for side in ("arm", "ctrl"):
        path = folder / side / "metrics.json"
        result[side] = json.loads(path.read_text()) if path.exists() else None
    return result


def in_process_rmse(method: str, rate: float, duration: float) -> list[float]:
    scenario = PAPER_CASES[CASE].replace(duration=duration, control_period=1.0 / rate)
    scenario = scenario.replace(sensors=replace(scenario.sensors, delay=1),
                                simulator=_config(scenario.simulator, rate))
    return compute(simulate(scenario, method)).rmse


def _config(config, rate):
    from pydrake.systems.analysis import SimulatorConfig
    fields = {k: getattr(config, k) for k in ("integration_scheme", "accuracy",
                                              "use_error_control")}
    return SimulatorConfig(max_step_size=min(2.5e-4, 0.25 / rate), **fields)


def row(r: dict) -> str:
    arm, ctrl = r["arm"] or {}, r["ctrl"] or {}
    at, ct = arm.get("timing", {}), ctrl.get("timing", {})

    def d(t, key):
        x = t.get(key) or {}
        return "-" if not x.get("count") else f"{x['p50']:.3f} / {x['p99']:.2f} / {x['max']:.1f}"
    m = at.get("deadline_misses") or {}
    miss = "-" if not m.get("total") else f"{100 * m['fraction']:.2f} %"
    rmse = arm.get("rmse")
    ratio = "-" if not rmse else " ".join(f"{a / b:.2f}" for a, b in zip(rmse, r["in_process"]))
    return (f"| {r['method']} | {r['rate_hz']:g} | {r['plant_exit']}/{r['serve_exit']} | "
            f"{d(ct, 'latency_ms')} | {d(at, 'latency_ms')} | {d(ct, 'compute_ms')} | "
            f"{d(at, 'jitter_ms')} | {miss} | {ratio} |")


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--methods", default="A4,A5,A5R")
    parser.add_argument("--rates", default="1000")
    parser.add_argument("--duration", type=float, default=3.0)
    parser.add_argument("--out", default="results/hardware/timing.json")
    args = parser.parse_args()
    results, port = [], 21000 + os.getpid() % 20000
    for rate in [float(x) for x in args.rates.split(",")]:
        for method in args.methods.split(","):
            port += 1
            with tempfile.TemporaryDirectory() as tmp:
                r = session(method, rate, args.duration, port, Path(tmp))
            r["in_process"] = in_process_rmse(method, rate, args.duration)
            results.append(r)
            print(row(r), flush=True)
    load = os.getloadavg()
    head = ["", f"load average {load[0]:.1f} / {load[1]:.1f} / {load[2]:.1f} on "
            f"{os.cpu_count()} cores", "",
            "| method | rate Hz | exit arm/serve | serve latency p50/p99/max ms | arm latency | "
            "compute per step | arm period jitter | arm deadline misses | RMSE / in-process "
            "(j1 j2 j3) |", "|---|---|---|---|---|---|---|---|---|"]
    print("\n".join(head + [row(r) for r in results]))
    atomic_write_text(args.out, json.dumps({"load": load, "sessions": results}, indent=1,
                                           default=float) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
