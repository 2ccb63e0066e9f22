"""`fara-drake tune`'s files: DIR/best/<method>.toml (a scenario with the chosen gains),
DIR/SUMMARY.md, its numbers in DIR/summary.json, and DIR/figures/*.png, all computed from
the tuning just run."""

from __future__ import annotations

import hashlib
import json
import re
from pathlib import Path

from ...config.scenario import PAPER_CASES, apply_overrides, to_toml
from ...output.results import atomic_write_text, json_safe, safe_name
from ...runtime.progress import hide_password
from .constraint_report import trial_records
from .figures import history_figure, pareto_figure, save_figure
from .run import TuneResult, TuneSpec
from .summary import summary


def write_outputs(result: TuneResult, out) -> Path:
    out = Path(out)
    spec = result.spec
    for m, r in result.methods.items():
        if r.chosen_trial is not None:
            atomic_write_text(best_file(out, m), best_toml(spec, r))
    figures = []
    if spec.multi:
        for m, r in result.methods.items():
            figure = out / "figures" / f"pareto_{method_file_name(m)}.png"
            figures.append(save_figure(pareto_figure(spec, r), figure, out))
    figures.append(save_figure(history_figure(result), out / "figures" / "history.png", out))
    atomic_write_text(
        out / "summary.json", json.dumps(json_safe(_record(result)), indent=1) + "\n"
    )
    # The storage as the user would type it from here (the default one is absolute).
    shown = hide_password(result.storage).replace(str(out.resolve()), str(out))
    return atomic_write_text(out / "SUMMARY.md", summary(result, figures, shown))


def _record(result: TuneResult) -> dict:
    """SUMMARY.md's numbers as data."""
    spec = result.spec
    return {
        "name": spec.name,
        "objectives": list(spec.objectives),
        "train": [s.name for s in spec.train],
        "validate": [s.name for s in spec.validate],
        "duration": spec.duration,
        "wall": result.wall,
        "trials_run": result.ran,
        "preset": spec.preset,
        "torque_constraint": spec.torque_constraint,
        "methods": {
            m: {
                "counts": r.counts,
                "table1_trial": r.table1_trial,
                "chosen_trial": r.chosen_trial,
                "improved": r.improved,
                "table1": r.table1,
                "chosen": r.chosen,
                "candidates": r.candidates,
                "train_objective": r.train_objective,
                "validate_objective": r.validate_objective,
                "train": r.train,
                "validate": r.validate,
                "train_constraint": r.train_constraint,
                "validate_constraint": r.validate_constraint,
                "trials": trial_records(r),
            }
            for m, r in result.methods.items()
        },
    }


# --- best/<method>.toml -----------------------------------------------------------------


def best_toml(spec: TuneSpec, r) -> str:
    """A scenario file `fara-drake run --case FILE --controller METHOD` accepts: the first
    train scenario (as `base = "<case>"` for a paper case) with the chosen gains."""
    scenario = spec.train[0]
    source = spec.sources[scenario.name]
    objective = ", ".join(
        f"{k} = {v:.6g}" for k, v in zip(spec.objectives, r.train_objective.get("tuned", []))
    )
    what = (
        f"trial {r.chosen_trial} of study {r.study_name!r}"
        if r.improved
        else "Table 1's gains: no trial beat them"
    )
    head = [
        f"# fara-drake tune, spec {spec.name!r}, method {r.method}: {what}.",
        f"# Faithful objectives on {scenario.name} (sum over joints): {objective}.",
    ]
    params = {k: _toml_number(v) for k, v in r.chosen.items()}
    if source in PAPER_CASES and not spec.preset:  # a preset's tables: the whole scenario
        lines = head + [
            f"base = {json.dumps(source)}",
            f"name = {json.dumps(f'{scenario.name}-{r.method}-tuned')}",
        ]
        if spec.duration is not None:
            lines.append(f"duration = {float(spec.duration)!r}")
        lines += ["", f"[params.{toml_key(r.method)}]"] + [
            f"{toml_key(k)} = {v}" for k, v in params.items()
        ]
        return "\n".join(lines) + "\n"
    tuned = apply_overrides(scenario, {f'params."{r.method}".{k}': v for k, v in r.chosen.items()})
    return "\n".join(head) + "\n" + to_toml(tuned)


def best_file(out, method: str) -> Path:
    """DIR/best/<method>.toml, the method's name made one file name inside best/: a
    plugin's `/abs/ctl.py:make` is `ctl.py_make-<hash of the whole name>.toml`."""
    return Path(out) / "best" / f"{method_file_name(method)}.toml"


def method_file_name(method: str) -> str:
    """A method's name as one file name (results.safe_name); a plugin named by a path
    keeps its file and factory, and a hash of the whole name tells two such apart."""
    module, sep, factory = method.rpartition(":")
    if not (sep and module.endswith(".py")):
        return safe_name(method)
    digest = hashlib.sha1(method.encode()).hexdigest()[:8]
    return safe_name(f"{Path(module).name}:{factory}"[:60] + f"-{digest}")


def toml_key(key: str) -> str:
    """A TOML key: bare if TOML allows it bare, else a quoted string (JSON's escapes are
    TOML's)."""
    return key if re.fullmatch(r"[A-Za-z0-9_-]+", key) else json.dumps(key)


def _toml_number(value) -> str:
    if isinstance(value, (list, tuple)):
        return "[" + ", ".join(repr(float(v)) for v in value) + "]"
    return repr(float(value))
