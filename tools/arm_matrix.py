"""Every method on published arms nobody wrote for fara-drake: for each arm, `fara-drake arm
MODEL --write-scenario`, then `fara-drake run --case` for each method, through the real
command line. A run tracks if every joint's RMSE is below 1e-3 rad, every joint stays
inside its position limits and the delivered torque within the effort limits; a refusal
(exit 2) is recorded with its one line. Writes a Markdown table (docs/arm-matrix.md).

    .venv/bin/python tools/arm_matrix.py [--duration 5] [--out docs/arm-matrix.md]
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
METHODS = ("A1", "A2", "A3", "A4", "A5", "A5R", "CTC")
TRACKING_RMSE = 1e-3


def arms() -> dict[str, str]:
    sys.path.insert(0, str(ROOT / "tests"))
    from published_arms import published_arms

    return {label: path for label, path in published_arms().items() if path}


def fara(*args, cwd) -> subprocess.CompletedProcess:
    exe = Path(sys.executable).parent / "fara-drake"
    return subprocess.run([str(exe), *args], cwd=cwd, capture_output=True, text=True)


def judge(out: Path, arm_toml: Path) -> dict:
    """RMSE, position and torque checks of one run's files."""
    from fara_drake.config.scenario import load_scenario
    from fara_drake.output.results import read_timeseries
    from fara_drake.plant.arm_inspect import build_plant, joint_infos

    metrics = json.loads((out / "metrics.json").read_text())
    data = read_timeseries(out / "timeseries.csv")
    joints = joint_infos(build_plant(load_scenario(str(arm_toml)).arm))
    n = len(joints)
    q = np.stack([data[f"q{i + 1}"] for i in range(n)], axis=1)
    key = "tau_applied" if "tau_applied1" in data else "tau"
    tau = np.stack([data[f"{key}{i + 1}"] for i in range(n)], axis=1)
    low = np.array([j.lower for j in joints])
    high = np.array([j.upper for j in joints])
    effort = np.array([j.effort for j in joints])
    outside = np.maximum(np.max(low - q, axis=0), np.max(q - high, axis=0)).clip(min=0)
    over = (np.max(np.abs(tau), axis=0) - effort).clip(min=0)
    rmse = np.asarray(metrics["rmse"], dtype=float)
    commanded = [i + 1 for i, x in enumerate(metrics.get("effort_limit_exceeded", [])) if x]
    return {
        "rmse": rmse.tolist(),
        "outside": outside.tolist(),
        "over": over.tolist(),
        "commanded_over": commanded,
        "peak": metrics["max_abs_torque"],
        "tracks": bool(np.all(rmse < TRACKING_RMSE) and not outside.any() and not over.any()),
    }


def one_arm(label: str, path: str, duration: float, work: Path) -> dict:
    folder = work / label.replace(" ", "_")
    folder.mkdir()
    made = fara("arm", path, "--write-scenario", "arm.toml", cwd=folder)
    result = {
        "arm": label,
        "arm_exit": made.returncode,
        "arm_output": made.stdout,
        "arm_error": _last(made.stderr),
        "runs": {},
    }
    if made.returncode != 0:
        return result
    for method in METHODS:
        start = time.perf_counter()
        run = fara(
            "run",
            "--case",
            "arm.toml",
            "--controller",
            method,
            "--duration",
            str(duration),
            "--out",
            f"run-{method}",
            cwd=folder,
        )
        entry = {
            "exit": run.returncode,
            "wall": time.perf_counter() - start,
            "message": _last(run.stderr),
        }
        if run.returncode == 0:
            entry.update(judge(folder / f"run-{method}", folder / "arm.toml"))
        result["runs"][method] = entry
    return result


def portable(text: str) -> str:
    """The text with this machine's folders as the checkout sees them: the installed
    pydrake's site-packages as <site-packages>, the published arms as ../shared/arms."""
    import pydrake
    from published_arms import shared_arms_dir

    shared = shared_arms_dir()
    if shared is not None:
        text = text.replace(str(shared), "../shared/arms")
    return text.replace(str(Path(pydrake.__file__).resolve().parent.parent), "<site-packages>")


def _last(text: str) -> str:
    lines = [x for x in text.strip().splitlines() if not x.startswith("WARNING:drake")]
    return lines[-1] if lines else ""


def markdown(results: list[dict], duration: float) -> str:
    rows = [
        f"# Every method on published arms ({duration:g} s runs)",
        "",
        "Written by `tools/arm_matrix.py`. Tracks: RMSE < 1e-3 rad on every joint, every "
        "joint inside its position limits, delivered torque within the effort limits.",
        "",
    ]
    for r in results:
        rows += [f"## {r['arm']}", ""]
        design = [
            x
            for x in r["arm_output"].splitlines()
            if any(k in x for k in ("Hbar", "why:", "A1 (", "band"))
        ]
        rows += ["```", *design, "```", ""] if design else []
        if r["arm_exit"] != 0:
            rows += [f"`fara-drake arm` exit {r['arm_exit']}: {r['arm_error']}", ""]
            continue
        rows += [
            "| method | exit | tracks | worst RMSE (rad) | RMSE per joint | beyond limits "
            "(rad) | delivered over effort (N m) | commanded over effort on joints | "
            "wall (s) |",
            "|---|---|---|---|---|---|---|---|---|",
        ]
        for method, e in r["runs"].items():
            if e["exit"] != 0:
                rows.append(f"| {method} | {e['exit']} | refused | | | | | | {e['message']} |")
                continue
            rows.append(
                f"| {method} | 0 | {'yes' if e['tracks'] else 'no'} | "
                f"{max(e['rmse']):.2e} | {', '.join(f'{x:.1e}' for x in e['rmse'])} | "
                f"{max(e['outside']):.2g} | {max(e['over']):.2g} | "
                f"{', '.join(map(str, e['commanded_over'])) or 'none'} | "
                f"{e['wall']:.1f} |"
            )
        rows.append("")
    return "\n".join(rows) + "\n"


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--duration", type=float, default=5.0)
    parser.add_argument("--out", default=str(ROOT / "docs" / "arm-matrix.md"))
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as work:
        results = [
            one_arm(label, path, args.duration, Path(work)) for label, path in arms().items()
        ]
    Path(args.out).write_text(portable(markdown(results, args.duration)))
    Path(args.out).with_suffix(".json").write_text(portable(json.dumps(results, indent=1)))
    print(f"wrote {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
