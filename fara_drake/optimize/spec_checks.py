"""What tune's and calibrate's specs share beyond their typed fields (config.spec): reading
the file, and the scenarios a spec names. Each check raises `error` with the field
(`where`), its value and the rule it breaks."""

from __future__ import annotations

from pathlib import Path

from ..config.scenario import PAPER_CASES, apply_overrides, case_source, load_scenario
from ..errors import InputError
from ..sim import metrics as metrics_lib

CASES_RULE = f"expected a list of paper cases ({', '.join(PAPER_CASES)}) or scenario TOMLs"


def read_spec(path, what: str, error) -> dict:
    """The TOML spec at `path` as data; `what` names it in the errors ("tuning spec")."""
    from ..config.documents import read_table_file

    path = Path(path)
    if not path.is_file():
        raise error(f"{what} {str(path)!r}: no such file")
    return read_table_file(path, error)


def scenario_digest(scenario) -> str:
    """A scenario's content in 16 hex digits (sha256 of its fields as JSON)."""
    import hashlib
    import json

    from ..config.scenario import to_dict

    text = json.dumps(to_dict(scenario), sort_keys=True, default=str)
    return hashlib.sha256(text.encode()).hexdigest()[:16]


def code_fingerprint(methods) -> dict:
    """`{"code": {method: digest}}` for the user's controllers among `methods`
    (controllers.code_digest), so a study resumed after a controller file was edited is
    refused; empty when all are built-in (a built-in study's fingerprint is unchanged)."""
    from ..controllers import code_digest

    code = {m: d for m in methods if (d := code_digest(m))}
    return {"code": code} if code else {}


def scenarios(value, folder: Path, duration, where, sources: dict, error, required=False):
    """Paper cases or scenario TOMLs (relative to `folder`), with `duration` applied;
    `sources` gets scenario name -> case name or absolute path."""
    if required and not value:
        raise error(f"{where} = {list(value)!r}: expected a non-empty {CASES_RULE[11:]}")
    out = []
    for name in value:
        source = case_source(name, folder)
        try:
            scenario = load_scenario(source)
            if duration is not None:
                scenario = apply_overrides(scenario, {"duration": duration})
        except InputError as err:
            raise error(f"{where}: {err}") from None
        if scenario.duration <= metrics_lib.RMSE_START:
            raise error(
                f"{where}: {name}: duration = {scenario.duration:g} must exceed "
                f"{metrics_lib.RMSE_START:g} s (the RMSE window's start)"
            )
        if scenario.name in sources and sources[scenario.name] != source:
            raise error(f"{where}: two scenarios are named {scenario.name!r}")
        sources[scenario.name] = source
        out.append(scenario)
    return tuple(out)
