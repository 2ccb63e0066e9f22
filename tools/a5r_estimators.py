"""A5R's estimator designs on Case 2: clean-sensor RMSE against noisy-sensor chattering
(issue 21, item 3), with A4 and A5 marked, and the three criteria for a new default.

Every design point is run three times, 15 s each: clean sensors, encoder-class noise
(noise_q = 6e-6 rad, noise_v = 1e-3 rad/s, seed 1) and `--preset realistic`. Writes
docs/a5r-estimators/{pareto.png, results.json, SUMMARY.md}; every number is from the
runs it makes. About 50 runs, 15-25 min on one core:

    .venv/bin/python tools/a5r_estimators.py --jobs 1 [--out docs/a5r-estimators]
    .venv/bin/python tools/a5r_estimators.py --resume    # only the points not yet run
"""

from __future__ import annotations

import argparse
import json
import time
from concurrent.futures import ProcessPoolExecutor
from importlib.metadata import version
from pathlib import Path

from fara_drake.config.presets import preset_overrides
from fara_drake.config.scenario import PAPER_CASES, apply_overrides
from fara_drake.controllers import get_method
from fara_drake.controllers.a5r_robust import A5RParams
from fara_drake.output import plotting
from fara_drake.output.results import atomic_write_text
from fara_drake.sim import metrics
from fara_drake.sim.simulation import simulate

CASE = PAPER_CASES["sinusoidal"]
NOISY = {"perturbations.noise_q": 6e-6, "perturbations.noise_v": 1e-3, "perturbations.seed": 1}
SENSORS = {"clean": {}, "noisy": NOISY, "realistic": preset_overrides("realistic")}
OFF = {"tde_filter": 0.0}
DESIGNS = {  # design -> [(label, A5R overrides)], each list in the order of its parameter
    "lowpass (fixed filter)": [
        (
            f"tau = {1e3 * t:.3g} ms",
            {"tde_estimator": "lowpass", "tde_filter": t, "velocity_filter": t},
        )
        for t in (1 / 480, 1 / 240, 1 / 120)
    ],
    "adaptive (noise-following filter)": [
        (f"tde_noise = {v:g}", {"tde_estimator": "adaptive", "tde_noise": v})
        for v in (0.04, 0.01, 0.0025)
    ],
    "levant (differentiator observer)": [
        (f"L = {L:g}", {"tde_estimator": "levant", "levant_L": L, **OFF}) for L in (30, 100, 300)
    ],
    "kalman (noise-following gain)": [
        (f"jerk = {j:g}", {"tde_estimator": "kalman", "kalman_jerk": j, **OFF})
        for j in (0.3, 0.5, 1, 3, 10)
    ],
}
ESTIMATOR_FIELDS = (
    "tde_estimator",
    "tde_filter",
    "tde_filter_order",
    "velocity_filter",
    "tde_noise",
    "noise_window",
    "levant_L",
    "kalman_jerk",
)
DESIGN_COLORS = ("#17becf", "#ff7f0e", "#2ca02c", "#e377c2")
TODAY = ("lowpass (fixed filter)", "tau = 4.17 ms")  # A5R's design before issue 21


def run(job):
    """(key, sensors, {rmse, chattering}) of one design point, or its failure."""
    key, method, overrides, sensors, duration = job
    params = get_method(method).params().with_overrides(overrides)
    scenario = apply_overrides(CASE, {**SENSORS[sensors], "duration": duration})
    try:
        m = metrics.compute(simulate(scenario, method, params))
    except Exception as err:  # a diverged run is a result too
        return key, sensors, {"error": f"{type(err).__name__}: {err}"}
    return key, sensors, {"rmse": m.rmse, "chattering": m.chattering}


def jobs(duration):
    points = {("A4", "A4"): {}, ("A5", "A5"): {}}
    for design, values in DESIGNS.items():
        for label, overrides in values:
            points[(design, label)] = overrides
    for (design, label), overrides in points.items():
        method = design if design in ("A4", "A5") else "A5R"
        for sensors in SENSORS:
            if (design, sensors) == ("A5", "realistic"):
                continue  # it fails there (docs/realworld.md): nothing to compare with
            yield (design, label), method, overrides, sensors, duration


def criteria(point, a4, a5):
    """The issue's three tests for a new default, each per joint."""

    def ok(a, b):
        return "error" not in a and "error" not in b

    clean, noisy, real = (point.get(s, {"error": "missing"}) for s in SENSORS)
    bound = 10 * max(a5["clean"]["rmse"])
    today = point["_today"]
    return {
        "clean_rmse_within_10x_A5": ok(clean, clean) and max(clean["rmse"]) <= bound,
        "noisy_at_or_below_A4": ok(noisy, a4["noisy"])
        and all(x <= y for k in ("rmse", "chattering") for x, y in zip(noisy[k], a4["noisy"][k])),
        "realistic_no_worse_than_A5R_today": ok(real, today)
        and all(
            x <= y * (1 + 1e-9) for k in ("rmse", "chattering") for x, y in zip(real[k], today[k])
        ),
    }


def pareto(points):
    """Indices of the points no other point beats on both coordinates."""
    return [
        i
        for i, (x, y) in enumerate(points)
        if not any(a <= x and b <= y and (a, b) != (x, y) for a, b in points)
    ]


def figure(results, checks, path):
    fig, axes = plotting.subplots(1, 3, figsize=(15, 5))
    a4, a5 = results["A4"]["A4"], results["A5"]["A5"]
    for j, ax in enumerate(axes):
        xy, ringed = [], False
        for design, color in zip(DESIGNS, DESIGN_COLORS):
            pts = [
                (p["clean"]["rmse"][j], p["noisy"]["chattering"][j], label)
                for label, p in results[design].items()
                if "error" not in p["clean"] and "error" not in p["noisy"]
            ]
            xy += [(x, y) for x, y, _ in pts]
            ax.plot([p[0] for p in pts], [p[1] for p in pts], "o-", color=color, label=design)
            for x, y, label in pts:
                ax.annotate(
                    label.split("= ")[-1],
                    (x, y),
                    fontsize=6,
                    color=color,
                    xytext=(3, 3),
                    textcoords="offset points",
                )
                if all(checks[(design, label)].values()):
                    ax.plot(
                        x,
                        y,
                        "o",
                        ms=13,
                        mfc="none",
                        mec="k",
                        mew=1.5,
                        label=None if ringed else "meets all three criteria",
                    )
                    ringed = True
        front = sorted(xy[i] for i in pareto(xy))
        ax.step(
            [p[0] for p in front], [p[1] for p in front], "k:", where="post", label="Pareto front"
        )
        for name, ref, marker in (("A4", a4, "s"), ("A5", a5, "*")):
            ax.plot(
                ref["clean"]["rmse"][j],
                ref["noisy"]["chattering"][j],
                marker,
                ms=12,
                color=plotting.COLORS[name],
                label=name,
            )
        ax.axvline(10 * max(a5["clean"]["rmse"]), color="grey", lw=0.8, ls="--")
        ax.axhline(a4["noisy"]["chattering"][j], color=plotting.COLORS["A4"], lw=0.8, ls="--")
        ax.set(
            xscale="log",
            yscale="log",
            title=f"joint {j + 1}",
            xlabel="clean-sensor RMSE (rad)",
            ylabel="noisy-sensor chattering (N m)",
        )
    axes[0].legend(loc="upper right")
    fig.suptitle(
        "A5R estimators on Case 2: accuracy (clean) against robustness (noisy); "
        "dashed: 10 x A5's RMSE, A4's chattering"
    )
    plotting.save(fig, path)


def summary(results, checks, wall, duration):
    lines = [
        "# A5R estimators on Case 2 (`tools/a5r_estimators.py`)",
        "",
        f"Clean sensors; noise_q = 6e-6 rad, noise_v = 1e-3 rad/s, seed 1; `--preset "
        f"realistic`. {duration:g} s runs, {wall:.0f} s wall on one core. Joint 1 / 2 / 3. "
        f"Criteria: clean RMSE <= 10 x A5's worst joint on every joint; noisy RMSE "
        f"and chattering <= A4's on every joint; realistic RMSE and chattering <= "
        f"A5R's fixed filter (tau = 4.17 ms, the design before issue 21).",
        "",
        "| design | setting | clean RMSE | noisy RMSE | noisy chattering | realistic RMSE "
        "| realistic chattering | clean <= 10x A5 | noisy <= A4 | realistic <= A5R today |",
        "|---|---|---|---|---|---|---|---|---|---|",
    ]
    for design, points in results.items():
        for label, p in points.items():
            got = {s: p.get(s, {"error": "not run"}) for s in SENSORS}
            cells = [
                " / ".join(f"{x:.3g}" for x in got[s][k])
                if "error" not in got[s]
                else got[s]["error"][:40]
                for s, k in (
                    ("clean", "rmse"),
                    ("noisy", "rmse"),
                    ("noisy", "chattering"),
                    ("realistic", "rmse"),
                    ("realistic", "chattering"),
                )
            ]
            flags = ["yes" if v else "no" for v in checks.get((design, label), {}).values()]
            lines.append(f"| {design} | {label} | " + " | ".join(cells + flags) + " |")
    return "\n".join(lines) + "\n"


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--jobs", type=int, default=1)
    parser.add_argument("--out", default="docs/a5r-estimators")
    parser.add_argument(
        "--duration",
        type=float,
        default=CASE.duration,
        help="a shorter horizon for a smoke run (the RMSE starts at 1.5 s)",
    )
    parser.add_argument(
        "--replot", action="store_true", help="redraw from OUT/results.json without running"
    )
    parser.add_argument(
        "--resume", action="store_true", help="run only the points OUT/results.json does not hold"
    )
    args = parser.parse_args()
    out = Path(args.out)
    if args.replot:
        record = json.loads((out / "results.json").read_text())
        return report(record["results"], record["wall_s"], out, record["duration_s"])
    start, results, wall = time.time(), {}, 0.0
    if args.resume and (out / "results.json").exists():
        record = json.loads((out / "results.json").read_text())
        results, wall = record["results"], record["wall_s"]
    todo = [
        j for j in jobs(args.duration) if j[3] not in results.get(j[0][0], {}).get(j[0][1], {})
    ]
    with ProcessPoolExecutor(max_workers=args.jobs) as pool:
        for (design, label), sensors, value in pool.map(run, todo):
            results.setdefault(design, {}).setdefault(label, {})[sensors] = value
            print(design, label, sensors, value, flush=True)
    report(results, wall + time.time() - start, out, args.duration)


def report(results, wall, out, duration):
    """results.json, pareto.png and SUMMARY.md under `out`."""
    order = [("A4", "A4"), ("A5", "A5")] + [
        (d, label) for d, values in DESIGNS.items() for label, _ in values
    ]
    results = {
        d: {
            label: results[d][label]
            for dd, label in order
            if dd == d and label in results.get(d, {})
        }
        for d in dict.fromkeys(d for d, _ in order)
    }
    a4, a5 = results["A4"]["A4"], results["A5"]["A5"]
    today = results[TODAY[0]][TODAY[1]]["realistic"]
    checks = {}
    for design, points in results.items():
        for label, p in points.items():
            checks[(design, label)] = criteria({**p, "_today": today}, a4, a5)
    record = {
        "drake": version("drake"),
        "wall_s": wall,
        "case": "sinusoidal",
        "duration_s": duration,
        "sensors": {k: dict(v) for k, v in SENSORS.items()},
        "designs": {d: dict(v) for d, v in DESIGNS.items()},
        "a5r_default": {k: v for k, v in A5RParams().as_dict().items() if k in ESTIMATOR_FIELDS},
        "results": results,
        "criteria": {f"{d} | {label}": c for (d, label), c in checks.items()},
    }
    atomic_write_text(out / "results.json", json.dumps(record, indent=1, default=float))
    figure(results, checks, out / "pareto.png")
    atomic_write_text(out / "SUMMARY.md", summary(results, checks, wall, duration))


if __name__ == "__main__":
    main()
