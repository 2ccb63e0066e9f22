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

from fara_drake.config.scenario import PAPER_CASES
from fara_drake.output.results import atomic_write_text
from fara_drake.sim.metrics import compute
from fara_drake.sim.simulation import simulate

CASE = "sinusoidal"


def rate_settings(rate: float, method: str) -> list[str]:
    """--set options for a control rate: the period, an integration step of at most a
    quarter period (the arm polls LCM once per step, so its deadline is T minus one
    step) and, for A5 and A5R, the TDE delay j = T (Table 1: j = T = 1 ms) and P = 2 j."""
    period = 1.0 / rate
    out = [
        "--set",
        f"control_period={period!r}",
        "--set",
        f"simulator.max_step_size={min(2.5e-4, period / 4)!r}",
    ]
    if method in ("A5", "A5R") and period > 1e-3:
        out += [
            "--set",
            f'params."{method}".j={period!r}',
            "--set",
            f'params."{method}".P={2 * period!r}',
        ]
    return out


def _overrides(rate: float, method: str) -> dict:
    """rate_settings as apply_overrides paths, for the in-process runs."""
    pairs = rate_settings(rate, method)[1::2]
    return {k: float(v) for k, v in (p.split("=") for p in pairs)}


def session(method: str, rate: float, duration: float, port: int, folder: Path) -> dict:
    url = f"udpm://239.255.76.67:{port}?ttl=0"
    common = ["--case", CASE, "--lcm", url, "--duration", str(duration)] + rate_settings(
        rate, method
    )
    cli = [sys.executable, "-m", "fara_drake.cli"]
    arm = subprocess.Popen(
        cli + ["plant", *common, "--watchdog", "1", "--out", str(folder / "arm")],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.PIPE,
        text=True,
    )
    ctrl = subprocess.run(
        cli
        + [
            "serve",
            *common,
            "--controller",
            method,
            "--stale-periods",
            str(int(rate)),
            "--out",
            str(folder / "ctrl"),
        ],
        capture_output=True,
        text=True,
    )
    _, arm_err = arm.communicate()
    result = {
        "method": method,
        "rate_hz": rate,
        "serve_exit": ctrl.returncode,
        "plant_exit": arm.returncode,
        "errors": (ctrl.stderr + arm_err).strip(),
    }
    for side in ("arm", "ctrl"):
        path = folder / side / "metrics.json"
        result[side] = json.loads(path.read_text()) if path.exists() else None
    rows = folder / "arm" / "timeseries.csv"
    if rows.exists() and result["arm"] and result["arm"].get("rmse"):
        import numpy as np

        ages = np.genfromtxt(rows, delimiter=",", names=True)["command_age"]
        result["replay"] = replay_rmse(method, rate, duration, ages)
    return result


def replay_rmse(method: str, rate: float, duration: float, ages) -> list[float]:
    """The session's loop in one Simulator with its measured command ages."""
    from fara_drake.hardware.replay import replay

    return compute(replay(_scenario(rate, duration, method), method, ages)).rmse


def _scenario(rate: float, duration: float, method: str):
    from fara_drake.config.scenario import apply_overrides

    scenario = PAPER_CASES[CASE].replace(duration=duration)
    return apply_overrides(scenario, _overrides(rate, method))


def in_process_rmse(method: str, rate: float, duration: float) -> list[float]:
    from fara_drake.errors import SimulationDiverged

    scenario = _scenario(rate, duration, method)
    scenario = scenario.replace(sensors=replace(scenario.sensors, delay=1))
    try:
        return compute(simulate(scenario, method)).rmse
    except SimulationDiverged:  # the loop itself is unstable at this rate
        return None


def row(r: dict) -> str:
    arm, ctrl = r["arm"] or {}, r["ctrl"] or {}
    at, ct = arm.get("timing", {}), ctrl.get("timing", {})

    def d(t, key):
        x = t.get(key) or {}
        return "-" if not x.get("count") else f"{x['p50']:.3f} / {x['p99']:.2f} / {x['max']:.1f}"

    m = at.get("deadline_misses") or {}
    miss = "-" if not m.get("total") else f"{100 * m['fraction']:.2f} %"
    rmse = arm.get("rmse")

    def ratio(reference):
        if not rmse or not reference:
            return "-"
        return " ".join(f"{a / b:.2f}" for a, b in zip(rmse, reference))

    return (
        f"| {r['method']} | {r['rate_hz']:g} | {r['plant_exit']}/{r['serve_exit']} | "
        f"{d(ct, 'latency_ms')} | {d(at, 'latency_ms')} | {d(ct, 'compute_ms')} | "
        f"{d(at, 'jitter_ms')} | {miss} | {ratio(r['in_process'])} | "
        f"{ratio(r.get('replay'))} |"
    )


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
    head = [
        "",
        f"load average {load[0]:.1f} / {load[1]:.1f} / {load[2]:.1f} on {os.cpu_count()} cores",
        "",
        "| method | rate Hz | exit arm/serve | serve latency p50/p99/max ms | arm latency | "
        "compute per step | arm period jitter | arm deadline misses | RMSE / in-process "
        "(j1 j2 j3) | RMSE / replay |",
        "|---|---|---|---|---|---|---|---|---|---|",
    ]
    print("\n".join(head + [row(r) for r in results]))
    atomic_write_text(
        args.out, json.dumps({"load": load, "sessions": results}, indent=1, default=float) + "\n"
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())
