"""The `fara-drake` command line. Composes the library, writes files, shows progress."""

from __future__ import annotations

import argparse
import contextlib
import logging
import os
import sys
import time
from pathlib import Path

import numpy as np

from ..config.documents import parse_toml
from ..config.scenario import PAPER_CASES, apply_overrides, load_scenario
from ..controllers import METHODS, available, get_method
from ..controllers.params import parse_override
from ..errors import ControllerFailure, InputError, RunTimedOut, SimulationDiverged, UsageError
from ..output.ownership import check_owned
from ..output.results import RUN_FILES, check_output_dir, output_path, write_run
from ..runtime.deadline import MIN_SECONDS, check_timeout, deadline, default_timeout
from ..runtime.progress import MessageProgress
from ..sim import metrics as metrics_lib
from ..sim.isolation import ProcessDied, call_isolated, died_error
from ..sim.preflight import MAX_CPU_SECONDS, check_buildable, check_cost, describe, run_cost
from ..sim.simulation import resolve_params, simulate
from .run import (
    add_visual_options,
    limit_cells,
    limit_header,
    limit_warning,
    serve,
    start_meshcat,
    visual_files,
)


class _Parser(argparse.ArgumentParser):
    def error(self, message):
        raise UsageError(message)


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(prog="fara-drake", description=__doc__)
    sub = parser.add_subparsers(dest="command", required=True, parser_class=_Parser)
    run = sub.add_parser("run", help="simulate one case under one controller")
    run.add_argument("--case", required=True, help=f"{' | '.join(PAPER_CASES)} | PATH.toml")
    run.add_argument(
        "--controller", required=True, help=f"{' | '.join(available())} | module.path:factory"
    )
    run.add_argument("--duration", type=float, help="seconds (default: the case's, 15)")
    run.add_argument("--out", help="output folder (default results/runs/CASE-CONTROLLER)")
    run.add_argument(
        "--param",
        action="append",
        default=[],
        metavar="NAME=VALUE",
        help="override a controller parameter, e.g. --param a=4 (repeatable)",
    )
    run.add_argument(
        "--set",
        action="append",
        default=[],
        metavar="PATH=VALUE",
        help="override any scenario field, e.g. --set simulator.max_step_size=1e-4 "
        "or --set 'q0[1]=0.2' (a TOML value; repeatable)",
    )
    add_perturbation_options(run)
    add_visual_options(run)
    add_yes_option(run)
    rep = sub.add_parser("reproduce", help="every table and figure of the paper, into DIR")
    rep.add_argument(
        "--out",
        help="output folder (default results/paper/, with --model "
        "results/paper-MODEL/); only what reproduce made there is "
        "ever replaced",
    )
    rep.add_argument(
        "--model",
        default="representative",
        help="representative (the default: models/README.md) | calibrated (the "
        "values identified from the paper's tables, docs/calibrate/) | "
        "PATH to a calibrated.toml of fara-drake calibrate",
    )
    rep.add_argument(
        "--quick",
        action="store_true",
        help="3 s horizon instead of 15 s, for smoke tests (the report says so)",
    )
    rep.add_argument("--jobs", type=_jobs, help="parallel processes (default: all cores)")
    rep.add_argument("--no-recordings", action="store_true", help="skip the Meshcat HTML files")
    rep.add_argument(
        "--update-readme",
        metavar="README",
        help="also refresh the README's headline table and figures",
    )
    sweep = sub.add_parser("sweep", help="many runs from a sweep spec (TOML)")
    sweep.add_argument("spec", help="the sweep spec, see fara_drake/studies/sweep.py")
    sweep.add_argument("--out", help="output folder (default results/sweeps/NAME)")
    sweep.add_argument("--jobs", type=_jobs, help="local processes (default: all cores)")
    sweep.add_argument(
        "--scheduler", metavar="ADDRESS", help="run on a Dask cluster, e.g. tcp://host:8786"
    )
    sweep.add_argument(
        "--case", help="the base scenario (a paper case or PATH.toml), in place of the spec's base"
    )
    add_yes_option(sweep)
    study = sub.add_parser("study", help="a robustness study shipped in scenarios/studies/")
    study.add_argument(
        "name",
        help="initial-conditions | initial-conditions-6dof | noise | "
        "saturation | payload | realworld",
    )
    add_yes_option(study)
    study.add_argument("--out", help="output folder (default results/studies/NAME)")
    study.add_argument("--jobs", type=_jobs)
    study.add_argument("--scheduler", metavar="ADDRESS")
    study.add_argument(
        "--samples", type=_positive_int, help="override the number of random samples"
    )
    study.add_argument(
        "--case",
        help="run the study on this scenario (a paper case or "
        "PATH.toml, any arm) instead of its own base",
    )
    tune = sub.add_parser("tune", help="tune every method's gains with an equal budget (Optuna)")
    tune.add_argument("spec", help="the tuning spec, see docs/specs.md")
    add_study_options(tune, "tune", "trials per method")
    add_yes_option(tune)
    cal = sub.add_parser(
        "calibrate",
        help="identify the model's unknowns from the paper's "
        "tables (Optuna); gains are never changed",
    )
    cal.add_argument("spec", help="the calibration spec, see docs/specs.md")
    add_study_options(cal, "calibrate", "counted trials")
    add_yes_option(cal)
    from .arm import add_arm_parser

    add_arm_parser(sub)
    from .hardware import add_hardware_commands

    add_hardware_commands(sub)
    return parser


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


def add_study_options(parser, command: str, trials: str) -> None:
    """The options of the commands that run an Optuna study (tune, calibrate)."""
    parser.add_argument("--out", help=f"output folder (default results/{command}/NAME)")
    parser.add_argument("--trials", type=_positive_int, help=f"{trials} (default: the spec's)")
    parser.add_argument("--jobs", type=_jobs, help="local processes (default: all cores)")
    parser.add_argument(
        "--scheduler", metavar="ADDRESS", help="run trials on a Dask cluster, e.g. tcp://host:8786"
    )
    parser.add_argument(
        "--storage",
        metavar="URL",
        help="Optuna RDB storage, any SQLAlchemy URL (default sqlite:///DIR/study.db)",
    )


def add_yes_option(parser) -> None:
    parser.add_argument(
        "--yes",
        action="store_true",
        help="start work estimated to take more than "
        f"{MAX_CPU_SECONDS / 3600:.2g} CPU-hours without asking",
    )
    parser.add_argument(
        "--timeout",
        type=_timeout,
        metavar="SECONDS",
        help="wall-clock limit of each run, point or trial (default "
        f"{MIN_SECONDS:g} s plus 50 times its cost estimate)",
    )


def add_perturbation_options(parser) -> None:
    for flag, field, kind, text in PERTURBATION_OPTIONS:
        parser.add_argument(
            flag,
            dest=field,
            type=str if kind in ("list", "names", "preset", "link", "packages", "holds") else kind,
            help=text,
            default=None,
            action="append" if kind in ("packages", "holds") else "store",
        )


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
        if kind == "holds":
            value = list(value)
        elif kind == "packages":
            from .arm import _package_arg

            value = [_package_arg(v) for v in value]
        elif kind in ("list", "names"):
            value = _split(flag, value)
        elif kind is str and "://" not in value and flag != "--base-link":
            value = str(Path(value).resolve())
        overrides[field] = value
    for text in getattr(args, "set", []):
        path, value = parse_setting(text)
        overrides[path] = value
    return overrides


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
    try:
        return items if flag == "--joints" else [float(t) for t in items]
    except ValueError:
        raise UsageError(f"{flag} {text!r}: expected numbers") from None


def _positive_int(text):
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a whole number") from None
    if value < 1:
        raise argparse.ArgumentTypeError(f"{value} must be >= 1")
    return value


def _timeout(text):
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a number of seconds") from None
    try:
        return check_timeout(value)
    except InputError as err:
        raise argparse.ArgumentTypeError(str(err).replace("--timeout = ", "")) from None


def _jobs(text):
    value = _positive_int(text)
    limit = max(16, 4 * (os.cpu_count() or 1))
    if value > limit:
        raise argparse.ArgumentTypeError(
            f"{value} is more than {limit} processes (4 per core of this machine)"
        )
    return value


def main(argv=None) -> int:
    """Exit status: 0 done, 1 diverged, 2 bad input, 3 a controller's bug, 4 a bug of
    fara-drake's own, 130 interrupted."""
    if os.getcwd() not in sys.path and "" not in sys.path:
        # As `python -m` does: `--controller mymodule:factory` finds modules here.
        sys.path.insert(0, os.getcwd())
    try:
        args = build_parser().parse_args(argv)
        return COMMANDS[args.command](args)
    except InputError as err:
        print(f"fara-drake: error: {err}", file=sys.stderr)
        return 2
    except SimulationDiverged as err:
        print(f"fara-drake: {err}", file=sys.stderr)
        return 1
    except ControllerFailure as err:
        print(f"fara-drake: {err}", file=sys.stderr)
        return 3
    except RunTimedOut as err:
        print(f"fara-drake: {err}", file=sys.stderr)
        return 1
    except KeyboardInterrupt:
        print("fara-drake: interrupted", file=sys.stderr)
        return 130
    except BrokenPipeError:  # the reader of our output left (`| head`): stop quietly
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 141
    except Exception as err:  # never a traceback; FARA_DRAKE_DEBUG=1 shows it
        if os.environ.get("FARA_DRAKE_DEBUG"):
            raise
        text = str(err).strip().splitlines()[0] if str(err).strip() else ""
        print(
            f"fara-drake: internal error, a bug in fara-drake ({type(err).__name__}: {text}); "
            f"FARA_DRAKE_DEBUG=1 shows where",
            file=sys.stderr,
        )
        return 4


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


def cmd_run(args) -> int:
    from .arm import bound_applies

    with (
        drake_warnings_held(),
        deadline(args.timeout or MIN_SECONDS, "checking the input", announce=True),
    ):
        scenario, params, out = check_run(args)
    meshcat = start_meshcat(args)
    start = time.perf_counter()
    limit = args.timeout or default_timeout(run_cost(scenario))
    with deadline(limit, f"run {scenario.name} with {args.controller}", announce=True):
        trajectory = run_closed_loop(scenario, args.controller, params, meshcat)
    wall = time.perf_counter() - start
    metrics = metrics_lib.compute(trajectory)
    extra = {"wall_time": wall, "params": params.as_dict() if params is not None else {}}
    bounds = settling_bounds(args.controller, params, scenario.num_joints)
    limits = effort_check(scenario, metrics)
    why_not = (
        bound_applies(scenario, args.controller, params, metrics, limits)
        if bounds is not None
        else ""
    )
    if why_not:
        bounds, extra["settling_time_bound_withheld"] = None, why_not
    if bounds is not None:
        extra["settling_time_bound"] = bounds
    extra.update(limits)
    extra["joint_limits"] = joint_limits(trajectory)
    files = visual_files(args, trajectory, limits["effort_limit"], meshcat)
    write_run(out, trajectory, metrics, extra, files)
    print(format_table(metrics, bounds, limits, extra["joint_limits"]))
    if why_not:
        print(f"T_max (eq 44) not shown: its assumptions do not hold here ({why_not})")
    written = ", ".join(f"{out}/{name}" for name in ("metrics.json", "timeseries.csv", *files))
    print(f"wall time {wall:.2f} s; wrote {written}")
    return serve(meshcat) if meshcat is not None else 0


def check_run(args):
    """(scenario, params, output folder) of `run`, every input checked before it starts."""
    scenario, params = resolve_run(args.case, args.controller, args.duration, args.param, args)
    if scenario.duration <= metrics_lib.RMSE_START:
        raise UsageError(
            f"duration = {scenario.duration:g}: the RMSE window starts at "
            f"{metrics_lib.RMSE_START:g} s, so a run must be longer"
        )
    out = (
        out_arg(args.out)
        if args.out
        else output_path("results/runs", f"{scenario.name}-{controller_label(args.controller)}")
    )
    check_output_dir(out, "--out", own_files=RUN_FILES)
    check_options_apply(args, scenario, params)
    check_cost(run_cost(scenario), describe(scenario), args.yes)
    return scenario, params, out


def run_closed_loop(scenario, controller: str, params, meshcat=None):
    """`run`'s closed loop in a process of its own (sim.isolation), so a controller that
    kills it is reported; with a live Meshcat view (its server lives in this process), here."""
    if meshcat is not None:
        return checked_simulation(scenario, controller, params, meshcat)
    try:
        return call_isolated(
            checked_simulation, scenario, controller, params, controller=controller
        )
    except ProcessDied as died:
        raise died_error(died, controller, controller not in METHODS) from None


def checked_simulation(scenario, controller: str, params, meshcat=None):
    """The first sample's check (preflight.check_buildable), A5's and A5R's TDE condition
    (arm.tde_gate, on a scenario known to build), then the run, announced once it starts
    (in a child, stdout is the caller's)."""
    from .arm import tde_gate

    with drake_warnings_held():
        check_buildable(scenario, controller, params)
        tde_lines = tde_gate(scenario, controller, params)  # needs a buildable scenario
    for line in tde_lines:
        print(line, flush=True)
    print(
        f"simulating {scenario.name} with {controller} for {scenario.duration:g} s ...", flush=True
    )
    return simulate(scenario, controller, params, meshcat=meshcat)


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


def effort_check(scenario, m) -> dict:
    """The arm's effort limits and, per joint, whether the commanded torque went beyond
    them (Drake clamps the actuation to the limits, so the arm got less than commanded)."""
    from ..plant.model import effort_limits, make_plant

    limits = effort_limits(make_plant(scenario.arm))
    exceeded = [bool(peak > limit) for peak, limit in zip(m.max_abs_torque, limits)]
    return {"effort_limit": [float(x) for x in limits], "effort_limit_exceeded": exceeded}


def joint_limits(trajectory) -> dict:
    """metrics.json's `joint_limits`: the arm's limits and the run's excursions beyond them."""
    from ..plant.limits import JointLimits, limits_record
    from ..plant.model import make_plant

    scenario = trajectory.scenario
    return limits_record(
        trajectory, JointLimits.of_plant(make_plant(scenario.arm)), scenario.limits
    )


def settling_bounds(controller: str, params, n: int):
    """A5's guaranteed convergence time per joint (eqs 25, 43) and T_max (eq 44)."""
    if controller != "A5":
        return None
    from ..paper.fixed_time import a5_settling_bounds

    b = a5_settling_bounds(params, n)
    return {
        "sliding": list(map(float, b.sliding)),
        "reaching": list(map(float, b.reaching)),
        "total": list(map(float, b.total)),
        "t_max": float(b.t_max),
    }


def format_table(m, bounds=None, limits=None, ranges=None) -> str:
    head = (
        f"{'joint':>5} {'RMSE rad':>11} {'IAE rad s':>11} {'conv s':>8} "
        f"{'chatter Nm':>11} {'peak Nm':>9} {'at s':>7}"
    )
    if limits:
        head += f" {'limit Nm':>9}"
    if ranges:
        head += limit_header()
    if bounds:
        head += f" {'bound s':>8}"
    rows = [head]
    for i in range(len(m.rmse)):
        row = (
            f"{i + 1:>5} {m.rmse[i]:>11.4e} {m.iae[i]:>11.4e} "
            f"{_num(m.convergence_time[i]):>8} {m.chattering[i]:>11.4e} "
            f"{_torque(m.max_abs_torque[i]):>9} {m.max_torque_time[i]:>7.3f}"
        )
        if limits:
            over = limits["effort_limit_exceeded"][i]
            row += f" {limits['effort_limit'][i]:>8.0f}{'!' if over else ' '}"
        if ranges:
            row += limit_cells(ranges, i)
        if bounds:
            row += f" {bounds['total'][i]:>8.3f}"
        rows.append(row)
    if bounds:
        times = np.array(m.convergence_time, dtype=float)
        worst = _num(np.nan if np.isnan(times).any() else times.max())
        rows.append(
            f"T_max (eq 44) = {bounds['t_max']:.3f} s; measured convergence "
            f"(|e| < 1e-3 rad), slowest joint: {worst}" + ("" if worst == "never" else " s")
        )
    if limits and any(limits["effort_limit_exceeded"]):
        joints = [str(i + 1) for i, x in enumerate(limits["effort_limit_exceeded"]) if x]
        rows.append(
            f"warning: the commanded torque exceeds the arm's effort limit on joint(s) "
            f"{', '.join(joints)} (marked !); Drake clamps the actuation to the limit, so "
            f"the arm received less torque than the controller commanded"
        )
    if ranges:
        rows += limit_warning(ranges)
    return "\n".join(rows)


def _torque(x) -> str:
    return f"{x:.2f}" if abs(x) < 1e6 else f"{x:.3e}"  # the column's width either way


def _num(x) -> str:
    return "never" if x is None or not np.isfinite(x) else f"{x:.3f}"


def cmd_reproduce(args) -> int:
    from ..reproduce import check_reproduce_dir, load_reproduce_model, reproduce

    model = load_reproduce_model(args.model)
    out = reproduce_out(args)
    check_reproduce_dir(out)
    if args.update_readme:
        if model is not None:
            raise UsageError(
                f"--update-readme with --model {args.model}: the README's table "
                f"is the representative model's; run without --model"
            )
        check_writable_file(args.update_readme, "--update-readme")
    logging.getLogger("drake").setLevel(logging.WARNING)  # Meshcat's "listening on port" line
    from ..reproduce.readme import headline_table, update_readme

    done = reproduce(
        out,
        quick=args.quick,
        jobs=args.jobs,
        progress=MessageProgress(),
        recordings=not args.no_recordings,
        model=model,
    )
    print()
    print(headline_table(done["results"]))
    if args.update_readme:
        update_readme(args.update_readme, done)
        print(f"updated {args.update_readme}")
    print(f"\nfinished in {done['wall']:.1f} s; report: {done['report']}")
    return 0


def reproduce_out(args) -> str:
    """reproduce's folder: --out, else results/paper (the representative model) or
    results/paper-MODEL."""
    if args.out:
        return str(out_arg(args.out))
    if args.model == "representative":
        return "results/paper"
    return str(output_path("results", f"paper-{Path(args.model).stem}"))


def check_writable_file(path, field: str) -> None:
    """An existing text file that can be rewritten (a README to refresh)."""
    file = Path(path)
    if not file.is_file():
        raise UsageError(f"{field} {path!r}: no such file")
    try:
        file.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as err:
        raise UsageError(
            f"{field} {path!r}: cannot be read as text "
            f"({getattr(err, 'strerror', None) or type(err).__name__})"
        ) from None
    check_output_dir(file.parent, field)


def cmd_sweep(args) -> int:
    from ..studies.plots import write_plots
    from ..studies.sweep import count_points, estimated_cost, load_spec, run_sweep

    with drake_warnings_held():
        spec = load_spec(args.spec, base=args.case, yes=args.yes)
        out = out_arg(args.out) if args.out else output_path("results/sweeps", spec.name)
        check_output_dir(out, "--out")
        check_owned(out, "sweep")
        check_cost(
            estimated_cost(spec),
            f"sweep {spec.name!r}: {count_points(spec)} points (base: {describe(spec.base)})",
            args.yes,
        )
    start = time.perf_counter()
    rows = run_sweep(
        spec,
        out,
        args.jobs or os.cpu_count(),
        args.scheduler,
        progress=MessageProgress(),
        timeout=args.timeout,
    )
    plots = write_plots(spec, rows, out)
    failed = sum(r["status"] != "ok" for r in rows)
    print(
        f"{len(rows)} points ({failed} failed or diverged) "
        f"in {time.perf_counter() - start:.1f} s; "
        f"wrote {out}/results.csv and {len(plots)} plots"
    )
    return 0


def cmd_study(args) -> int:
    from ..studies.on_case import case_label, study_specs
    from ..studies.shipped import STUDIES, run_study

    if args.name not in STUDIES:
        raise UsageError(f"study = {args.name!r}: must be one of {', '.join(STUDIES)}")
    with drake_warnings_held():
        specs = [_study_samples(spec, args) for spec in study_specs(args.name, args.case)]
    name = f"{args.name}-{case_label(args.case)}" if args.case else args.name
    out = out_arg(args.out) if args.out else output_path("results/studies", name)
    check_output_dir(out, "--out")
    check_owned(out, "study")
    check_cost(
        _total_cost(specs),
        f"study {args.name!r}: {sum(map(_points, specs))} points "
        f"(base: {describe(specs[0].base)})",
        args.yes,
    )
    start = time.perf_counter()
    summary = run_study(
        args.name,
        out=out,
        jobs=args.jobs or os.cpu_count(),
        scheduler=args.scheduler,
        samples=args.samples,
        progress=MessageProgress(),
        case=args.case,
        timeout=args.timeout,
    )
    print(f"finished in {time.perf_counter() - start:.1f} s; summary: {summary}")
    return 0


def _study_samples(spec, args):
    """`spec` with --samples applied (refused for a study without random axes)."""
    import dataclasses

    from ..studies.sweep import check_size

    if not args.samples:
        return spec
    if not any(a.random for a in spec.axes):
        raise UsageError(
            f"--samples {args.samples}: study {args.name!r} has no random "
            f"axes, so it takes no samples"
        )
    spec = dataclasses.replace(spec, samples=args.samples)
    check_size(spec, f"study {args.name!r}")
    return spec


def _points(spec) -> int:
    from ..studies.sweep import count_points

    return count_points(spec)


def _total_cost(specs):
    from ..sim.preflight import Cost
    from ..studies.sweep import estimated_cost

    costs = [estimated_cost(spec) for spec in specs]
    return Cost(
        sum(c.steps for c in costs), sum(c.seconds for c in costs), max(c.bytes for c in costs)
    )


def cmd_tune(args) -> int:
    from ..optimize.tune.report import tune_command
    from ..optimize.tune.run import load_spec

    spec = load_spec(args.spec)
    out = out_arg(args.out) if args.out else output_path("results/tune", spec.name)
    check_output_dir(out, "--out")
    check_owned(out, "tune")
    check_cost(
        tune_cost(spec, args.trials or spec.trials),
        f"tune {spec.name!r}: {len(spec.methods)} methods x "
        f"{args.trials or spec.trials} trials on {len(spec.train)} train scenario(s)",
        args.yes,
    )
    start = time.perf_counter()
    summary = tune_command(
        args.spec,
        out,
        args.trials,
        args.jobs or os.cpu_count(),
        args.scheduler,
        args.storage,
        timeout=args.timeout,
    )
    print(f"finished in {time.perf_counter() - start:.1f} s; summary: {summary}")
    return 0


def tune_cost(spec, trials: int):
    """Every trial runs every train scenario (at the trial integration setting), plus a few
    faithful re-runs per method: a bound on the work a tuning starts."""
    from ..optimize.tune.trial import fast
    from ..sim.preflight import Cost

    runs = [run_cost(fast(s) if spec.fast_trials else s) for s in spec.train]
    faithful = [run_cost(s) for s in spec.train + spec.validate]
    per_method = trials * sum(c.seconds for c in runs) + 5 * sum(c.seconds for c in faithful)
    steps = trials * sum(c.steps for c in runs) + 5 * sum(c.steps for c in faithful)
    return Cost(
        steps=len(spec.methods) * steps,
        seconds=len(spec.methods) * per_method,
        bytes=max(c.bytes for c in faithful),
    )


def cmd_calibrate(args) -> int:
    from ..optimize.calibrate.report import calibrate_command, estimated_cost
    from ..optimize.calibrate.run import load_spec

    with drake_warnings_held():
        spec = load_spec(args.spec)
    out = out_arg(args.out) if args.out else output_path("results/calibrate", spec.name)
    check_output_dir(out, "--out")
    check_owned(out, "calibrate")
    trials = args.trials or spec.trials
    check_cost(
        estimated_cost(spec, trials),
        f"calibrate {spec.name!r}: {trials} trials of "
        f"{sum(len(spec.methods(spec.fit, c)) for c in spec.cases(spec.fit))} runs each",
        args.yes,
    )
    start = time.perf_counter()
    summary = calibrate_command(
        spec,
        out,
        args.trials,
        args.jobs or os.cpu_count(),
        args.scheduler,
        args.storage,
        timeout=args.timeout,
    )
    print(f"finished in {time.perf_counter() - start:.1f} s; summary: {summary}")
    return 0


def cmd_arm(args) -> int:
    from .arm import cmd_arm as command

    return command(args)


COMMANDS = {
    "run": cmd_run,
    "reproduce": cmd_reproduce,
    "sweep": cmd_sweep,
    "study": cmd_study,
    "tune": cmd_tune,
    "calibrate": cmd_calibrate,
    "arm": cmd_arm,
}
from .hardware import HARDWARE_COMMANDS  # noqa: E402  (serve, plant: fara_drake/hardware/)

COMMANDS.update(HARDWARE_COMMANDS)
