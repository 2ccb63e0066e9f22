"""A command's input read and checked before any work starts: a scenario and controller
from command-line text (run, serve), options the controller would ignore, the output
folder as written, and Drake's warnings held while the input is checked."""

from __future__ import annotations

import contextlib
import logging
import os
from pathlib import Path

from ..config.scenario import apply_overrides, load_scenario
from ..controllers import get_method
from ..controllers.params import parse_override
from ..errors import UsageError
from ..sim.simulation import resolve_params
from .options import option_overrides


def resolve_run(case: str, controller: str, duration, param_texts, args=None):
    """(scenario, params) from command-line text, through one apply_overrides; raises
    InputError naming the field."""
    scenario = load_scenario(case)
    get_method(controller)
    overrides = option_overrides(args) if args is not None else {}
    if duration is not None:
        overrides["duration"] = duration
    for text in param_texts:
        name, value = parse_override(text)
        if get_method(controller).params is None:
            raise UsageError(f"--param {text!r}: controller {controller!r} takes no parameters")
        overrides[f'params."{controller}".{name}'] = value
    if "arm.packages" in overrides:  # --package-path adds to the scenario's [arm] packages
        overrides["arm.packages"] = list(scenario.arm.packages) + overrides["arm.packages"]
    if getattr(args, "preset", None):
        from ..config.presets import check_preset_size

        check_preset_size(args.preset, overrides, scenario.num_joints)
    scenario = apply_overrides(scenario, overrides)
    return scenario, resolve_params(scenario, controller)


def check_options_apply(args, scenario, params) -> None:
    """An option the chosen controller would ignore is an error, never a silent no-op."""
    method = get_method(args.controller)
    if getattr(args, "model_uncertainty", None) is not None and not method.model_based:
        raise UsageError(
            f"--uncertainty {args.model_uncertainty:g}: controller "
            f"{args.controller} is model-free and has no model to scale"
        )
    delay = getattr(args, "perturbations.tde_delay", None)
    if delay is not None and "j" not in (params.as_dict() if params is not None else {}):
        raise UsageError(
            f"--tde-delay {delay:g}: controller {args.controller} has no TDE "
            f"delay (A5 has, as its parameter j)"
        )
    if delay == 0:  # the scenario's 0 means "the method's own j": never what was typed
        raise UsageError(
            "--tde-delay 0: the TDE delay j must be > 0 (leave --tde-delay out for the "
            "method's own j)"
        )


def out_arg(text: str) -> Path:
    """An --out as written, with `..` read as check_output_dir reads it (`new/../x` is
    `x`), so making the folder leaves no stray `new/`."""
    return Path(os.path.normpath(text))


def controller_label(name: str) -> str:
    """A controller's name for a folder: `path/to/file.py:factory` as `file.py:factory`
    (results.safe_name then makes any name one folder name)."""
    module, sep, attribute = name.rpartition(":")
    if sep and module.endswith(".py"):
        return f"{Path(module).name}:{attribute}"
    return name


@contextlib.contextmanager
def drake_warnings_held():
    """Drake's warnings while the input is checked (a URDF parser's, say) are held back:
    refused input gets its one error line only, and accepted input shows them when the
    run builds its diagram again."""
    logger = logging.getLogger("drake")
    handler, propagate = logging.NullHandler(), logger.propagate
    logger.addHandler(handler)
    logger.propagate = False
    try:
        yield
    finally:
        logger.removeHandler(handler)
        logger.propagate = propagate
