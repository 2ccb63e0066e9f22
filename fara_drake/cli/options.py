"""The options several commands share, each declared once: as parent parsers (argparse's
`parents=`), their value types, and the scenario options read into override paths.

- `JOBS` (--jobs), `CLUSTER` (--jobs, --scheduler): where the work runs;
- `BUDGET` (--yes, --timeout): the cost check and the wall-clock limits;
- `SCENARIO` (the perturbation and arm options of PERTURBATION_OPTIONS, and --set): a
  scenario's fields, read by `option_overrides` into apply_overrides' paths;
- `CASE` (--case), `CONTROLLER` (--controller, --param): the case, the controller and
  its parameters;
- `out_option(default)` (--out); `add_optuna_command` (tune, calibrate: --trials, --storage).
"""

from __future__ import annotations

import argparse
import os
from pathlib import Path

from ..config.documents import parse_toml
from ..config.scenario import PAPER_CASES
from ..controllers import available
from ..errors import InputError, UsageError
from ..runtime.deadline import MIN_SECONDS, check_timeout
from ..sim.preflight import MAX_CPU_SECONDS


class Parser(argparse.ArgumentParser):
    """A parser whose errors are UsageError: one line on stderr, exit 2 (cli/exits.py)."""

    def error(self, message):
        raise UsageError(message)


def positive_int(text):
    try:  # the user's text as a whole number; refused at once with its value
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a whole number") from None
    if value < 1:
        raise argparse.ArgumentTypeError(f"{value} must be >= 1")
    return value


def timeout_seconds(text):
    try:  # the user's text as a number; refused at once with its value
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a number of seconds") from None
    try:
        return check_timeout(value)
    except InputError as err:
        raise argparse.ArgumentTypeError(str(err).replace("--timeout = ", "")) from None


def jobs(text):
    value = positive_int(text)
    limit = max(16, 4 * (os.cpu_count() or 1))
    if value > limit:
        raise argparse.ArgumentTypeError(
            f"{value} is more than {limit} processes (4 per core of this machine)"
        )
    return value


def _parent(*parents) -> argparse.ArgumentParser:
    return argparse.ArgumentParser(add_help=False, parents=list(parents))


JOBS = _parent()
JOBS.add_argument("--jobs", type=jobs, help="local processes (default: all cores)")

CLUSTER = _parent(JOBS)
CLUSTER.add_argument(
    "--scheduler", metavar="ADDRESS", help="run on a Dask cluster, e.g. tcp://host:8786"
)

BUDGET = _parent()
BUDGET.add_argument(
    "--yes",
    action="store_true",
    help=f"start work estimated to take more than {MAX_CPU_SECONDS / 3600:.2g} CPU-hours "
    "without asking",
)
BUDGET.add_argument(
    "--timeout",
    type=timeout_seconds,
    metavar="SECONDS",
    help="wall-clock limit of each run, point or trial (default "
    f"{MIN_SECONDS:g} s plus 50 times its cost estimate)",
)


CASE = _parent()
CASE.add_argument("--case", required=True, help=f"{' | '.join(PAPER_CASES)} | PATH.toml")

CONTROLLER = _parent()
CONTROLLER.add_argument(
    "--controller", required=True, help=f"{' | '.join(available())} | module.path:factory"
)
CONTROLLER.add_argument(
    "--param",
    action="append",
    default=[],
    metavar="NAME=VALUE",
    help="override a controller parameter, e.g. --param a=4 (repeatable)",
)


def out_option(default: str, more: str = "") -> argparse.ArgumentParser:
    """--out, whose help names the command's default folder."""
    parent = _parent()
    parent.add_argument("--out", help=f"output folder (default {default}){more}")
    return parent


def add_optuna_command(sub, command: str, trials: str, text: str) -> argparse.ArgumentParser:
    """The parser of a command that runs an Optuna study (tune, calibrate): --out, --trials
    (`trials`: what is counted), --storage, and CLUSTER's and BUDGET's options."""
    return sub.add_parser(
        command,
        parents=[out_option(f"results/{command}/NAME"), _optuna_options(trials), CLUSTER, BUDGET],
        help=text,
    )


def _optuna_options(trials: str) -> argparse.ArgumentParser:
    parent = _parent()
    parent.add_argument("--trials", type=positive_int, help=f"{trials} (default: the spec's)")
    parent.add_argument(
        "--storage",
        metavar="URL",
        help="Optuna RDB storage, any SQLAlchemy URL (default sqlite:///DIR/study.db)",
    )
    return parent


PERTURBATION_OPTIONS = (  # flag, scenario field, type, help
    (
        "--preset",
        "preset",
        "preset",
        "realistic: actuators and sensors of models/README.md "
        "(other flags then override its values)",
    ),
    ("--noise-q", "perturbations.noise_q", float, "std of Gaussian noise on measured q (rad)"),
    ("--noise-v", "perturbations.noise_v", float, "std of noise on measured qdot (rad/s)"),
    ("--seed", "perturbations.seed", int, "seed of the measurement noise"),
    (
        "--torque-limit",
        "perturbations.torque_limit",
        "list",
        "actuator limits, N m (1 or n values)",
    ),
    ("--payload", "perturbations.payload", float, "unknown payload at the tip (kg)"),
    ("--tde-delay", "perturbations.tde_delay", float, "A5's TDE delay j (s)"),
    ("--disturbance-scale", "disturbance.scale", float, "scale factor on d(t)"),
    ("--uncertainty", "model_uncertainty", float, "model factor of A1-A4 and CTC (paper: 0.9)"),
    (
        "--urdf",
        "arm.urdf",
        str,
        "another arm's URDF, SDFormat or MJCF file (fully actuated; see fara-drake arm)",
    ),
    (
        "--base-link",
        "arm.base_link",
        "link",
        "the link welded to the world (default: the model's own weld, or its one root link)",
    ),
    ("--package-path", "arm.packages", "packages", "NAME=DIR of package:// URLs (repeatable)"),
    ("--hold", "arm.hold", "holds", "JOINT=ANGLE: a URDF joint held fixed (rad; repeatable)"),
    ("--joints", "arm.joints", "names", "the URDF's actuated joints, in order (comma list)"),
    ("--slew-rate", "actuators.slew_rate", "list", "actuator torque slew-rate limits, N m/s"),
    ("--actuator-lag", "actuators.lag", "list", "actuator first-order lag time constants (s)"),
    ("--encoder-counts", "sensors.encoder_counts", "list", "encoder counts per joint revolution"),
    ("--velocity", "sensors.velocity", str.lower, "measured velocity: true | difference"),
    ("--velocity-filter", "sensors.velocity_filter", float, "velocity filter time constant (s)"),
    ("--sensor-delay", "sensors.delay", int, "sensor delay in whole control periods"),
)
TEXT_KINDS = ("list", "names", "preset", "link", "packages", "holds")  # read as text first
REPEATED_KINDS = ("packages", "holds")


def _scenario_parent() -> argparse.ArgumentParser:
    parent = _parent()
    for flag, field, kind, text in PERTURBATION_OPTIONS:
        parent.add_argument(
            flag,
            dest=field,
            type=str if kind in TEXT_KINDS else kind,
            help=text,
            default=None,
            action="append" if kind in REPEATED_KINDS else "store",
        )
    parent.add_argument(
        "--set",
        action="append",
        default=[],
        metavar="PATH=VALUE",
        help="override any scenario field, e.g. --set simulator.max_step_size=1e-4 "
        "or --set 'q0[1]=0.2' (a TOML value; repeatable)",
    )
    return parent


SCENARIO = _scenario_parent()


def option_overrides(args) -> dict:
    """The command line's scenario options as override paths (see apply_overrides)."""
    overrides = {}
    for flag, field, kind, _ in PERTURBATION_OPTIONS:
        value = getattr(args, field, None)
        if value is None:
            continue
        if kind == "preset":  # first: the flags after it override the preset
            from ..config.presets import preset_overrides

            overrides = {**preset_overrides(value), **overrides}
            continue
        overrides[field] = _option_value(flag, kind, value)
    for text in getattr(args, "set", []):
        path, value = parse_setting(text)
        overrides[path] = value
    return overrides


def _option_value(flag: str, kind, value):
    """One option's text as its scenario value: lists split, paths made absolute."""
    if kind == "holds":
        return list(value)
    if kind == "packages":
        return [package_arg(v) for v in value]
    if kind in ("list", "names"):
        return _split(flag, value)
    if kind is str and "://" not in value and flag != "--base-link":
        return str(Path(value).resolve())
    return value


def package_arg(text: str) -> str:
    """A --package-path NAME=DIR, its folder made absolute."""
    name, sep, folder = text.partition("=")
    if not sep or not name.strip() or not folder.strip():
        raise UsageError(f"--package-path {text!r}: expected NAME=DIR")
    return f"{name.strip()}={Path(folder.strip()).resolve()}"


def parse_setting(text: str):
    """`PATH=VALUE` of --set; the value is read as TOML (a number, true, [1, 2], "text"),
    and a bare word as a string."""
    path, sep, raw = text.partition("=")
    if not sep or not path.strip() or not raw.strip():
        raise UsageError(
            f"--set {text!r}: expected PATH=VALUE, for example simulator.max_step_size=1e-4"
        )
    try:
        value = parse_toml(f"value = {raw.strip()}", "--set", UsageError)["value"]
    except UsageError:  # not TOML: a bare word
        value = raw.strip()
    return path.strip(), value


def _split(flag, text):
    items = [t.strip() for t in text.split(",") if t.strip()]
    if not items:
        raise UsageError(f"{flag} {text!r}: expected a comma list")
    try:  # the user's text as numbers; refused at once with its value
        return items if flag == "--joints" else [float(t) for t in items]
    except ValueError:
        raise UsageError(f"{flag} {text!r}: expected numbers") from None
