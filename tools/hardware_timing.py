"""The two-process timing note of docs/hardware.md: `fara-drake plant` and `fara-drake serve`
over UDP multicast on this machine, for each method at each control rate, with the
in-process run of the same scenario with one period of sensor delay beside it. Prints a
Markdown table, then for each method the highest rate tried at which the arm's deadline
misses stayed below 1 % (both sides exiting 0), and writes results/hardware/timing.json.
About 10-15 s per session; several rates and methods in one call:

    .venv/bin/python tools/hardware_timing.py --methods A4,A5,A5R --rates 1000
    .venv/bin/python tools/hardware_timing.py --methods A5R --rates 500,1000,2000
    .venv/bin/python tools/hardware_timing.py --methods A5R --rates 1000 --messages panda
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


def session(
    method: str, rate: float, duration: float, port: int, folder: Path, messages: str = "iiwa"
) -> dict:
    url = f"udpm://239.255.76.67:{port}?ttl=0"
    common = ["--case", CASE, "--lcm", url, "--duration", str(duration), "--messages", messages]
    common += rate_settings(rate, method)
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

    miss = "-" if misses(r) is None else f"{100 * misses(r):.2f} %"
    lost = f"{ct.get('lost_statuses', '-')} / {ct.get('repeated_statuses', '-')}"
    rmse = arm.get("rmse")

    def ratio(reference):
        if not rmse or not reference:
            return "-"
        return " ".join(f"{a / b:.2f}" for a, b in zip(rmse, reference))

    return (
        f"| {r['method']} | {r['rate_hz']:g} | {r['plant_exit']}/{r['serve_exit']} | "
        f"{d(ct, 'latency_ms')} | {d(at, 'latency_ms')} | {d(ct, 'compute_ms')} | "
        f"{d(at, 'jitter_ms')} | {miss} | {lost} | {ratio(r['in_process'])} | "
        f"{ratio(r.get('replay'))} |"
    )


def misses(r: dict) -> float | None:
    """The arm's fraction of latches that held an older command, None without a record."""
    m = ((r["arm"] or {}).get("timing") or {}).get("deadline_misses") or {}
    return m["fraction"] if m.get("total") else None


def highest_rates(results: list, below: float = 0.01) -> dict:
    """{method: the highest rate (Hz) of a session with both exits 0 and the arm's misses
    below `below`, or None when no session of the method had them}."""
    best = {}
    for r in results:
        best.setdefault(r["method"], None)
        m = misses(r)
        if r["plant_exit"] == r["serve_exit"] == 0 and m is not None and m < below:
            best[r["method"]] = max(r["rate_hz"], best[r["method"]] or 0.0)
    return best


def rates(text: str) -> list[float]:
    """--rates: control rates in Hz, comma separated (500,1000,2000)."""
    try:
        values = [float(x) for x in text.split(",")]
    except ValueError:
        values = []
    if not values or not all(0 < v < float("inf") for v in values):
        raise argparse.ArgumentTypeError(
            f"{text!r}: expected positive rates in Hz separated by commas, e.g. 500,1000,2000"
        )
    return values


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--methods", default="A4,A5,A5R")
    parser.add_argument("--rates", type=rates, default=[1000.0])
    parser.add_argument("--duration", type=float, default=3.0)
    parser.add_argument("--messages", choices=("iiwa", "panda"), default="iiwa")
    parser.add_argument("--out", default="results/hardware/timing.json")
    args = parser.parse_args()
    results, port = [], 21000 + os.getpid() % 20000
    for rate in args.rates:
        for method in args.methods.split(","):
            port += 1
            with tempfile.TemporaryDirectory() as tmp:
                r = session(method, rate, args.duration, port, Path(tmp), args.messages)
            r["in_process"] = in_process_rmse(method, rate, args.duration)
            results.append(r)
            print(row(r), flush=True)
    load = os.getloadavg()
    head = [
        "",
        f"load average {load[0]:.1f} / {load[1]:.1f} / {load[2]:.1f} on {os.cpu_count()} cores",
        "",
        "| method | rate Hz | exit arm/serve | serve latency p50/p99/max ms | arm latency | "
        "compute per step | arm period jitter | arm deadline misses | statuses lost / "
        "repeated | RMSE / in-process (j1 j2 j3) | RMSE / replay |",
        "|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    best = highest_rates(results)
    tail = [""] + [
        f"{method}: misses below 1 % at {'no rate tried' if hz is None else f'up to {hz:g} Hz'}"
        for method, hz in best.items()
    ]
    print("\n".join(head + [row(r) for r in results] + tail))
    atomic_write_text(
        args.out,
        json.dumps(
            {"load": load, "highest_rate_below_1_percent": best, "sessions": results},
            indent=1,
            default=float,
        )
        + "\n",
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())
