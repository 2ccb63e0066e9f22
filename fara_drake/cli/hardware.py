"""`fara-drake serve` (a controller) and `fara-drake plant` (a simulated arm) over LCM, in
real time (fara_drake/hardware/)."""

from __future__ import annotations

import sys
import time
from pathlib import Path

from ..hardware.link import DEFAULT_URL, LinkSpec
from ..hardware.messages import MESSAGES
from ..sim.metrics import compute_if_measurable


# Long: the two commands' flags, one declaration each, read best in one place.
def add_hardware_commands(sub) -> None:
    """The two commands' parsers, on the `fara-drake` subparsers `sub`."""
    from ..hardware.serve_loop import LOST_POLICIES
    from .options import CASE, CONTROLLER, SCENARIO, out_option, positive_int

    out = out_option("results/hardware/...")
    serve = sub.add_parser(
        "serve",
        parents=[CASE, CONTROLLER, out, SCENARIO],
        help="run a controller against an arm over LCM, paced by the arm's status (real time)",
    )
    plant = sub.add_parser(
        "plant",
        parents=[CASE, out, SCENARIO],
        help="a simulated arm behind an LCM driver, at real-time rate 1 (a stand-in for hardware)",
    )
    for parser in (serve, plant):
        parser.add_argument(
            "--lcm",
            default=DEFAULT_URL,
            help=f"LCM URL (default {DEFAULT_URL}; give each session on one machine its own port)",
        )
        parser.add_argument(
            "--messages",
            choices=list(MESSAGES),
            default="iiwa",
            help="Drake's driver messages: lcmt_iiwa_* (default) or lcmt_panda_*",
        )
        parser.add_argument("--status-channel", help="default IIWA_STATUS or PANDA_STATUS")
        parser.add_argument("--command-channel", help="default IIWA_COMMAND or PANDA_COMMAND")
        parser.add_argument("--duration", type=float, help="seconds (default: the case's)")
        parser.add_argument(
            "--wait",
            type=float,
            default=30.0,
            help="seconds to wait for the other side's first message",
        )
    serve.add_argument(
        "--stale-periods",
        type=positive_int,
        default=100,
        help="periods without a new status that make it stale (default 100)",
    )
    serve.add_argument(
        "--lost-status",
        choices=LOST_POLICIES,
        default=LOST_POLICIES[0],
        help="what the controller samples for a status that never arrived (default: "
        "interpolate between its neighbours; hold: the last; repeat: the next)",
    )
    plant.add_argument(
        "--watchdog",
        type=float,
        default=0.1,
        help="seconds without a new command before the driver stops (0.1)",
    )


def _link(args) -> LinkSpec:
    return LinkSpec(args.lcm, args.status_channel, args.command_channel, args.messages)


def _check_seconds(flag: str, value: float) -> None:
    from ..errors import UsageError

    if not (value == value and 0 < value < float("inf")):
        raise UsageError(f"{flag} {value!r}: must be a positive number of seconds")


def _resolve(args, controller: str | None):
    """(scenario, params, out) with every input checked before any message is sent."""
    from ..config.scenario import apply_overrides, load_scenario
    from ..errors import UsageError
    from ..hardware.files import SESSION_FILES
    from ..output.results import check_output_dir, output_path
    from ..sim.metrics import RMSE_START
    from ..sim.preflight import check_buildable, check_inputs
    from .inputs import check_options_apply, drake_warnings_held, resolve_run
    from .options import option_overrides

    _check_seconds("--wait", args.wait)
    with drake_warnings_held():
        if controller is not None:
            scenario, params = resolve_run(args.case, controller, args.duration, args.param, args)
        else:
            overrides = option_overrides(args)
            if args.duration is not None:
                overrides["duration"] = args.duration
            scenario, params = apply_overrides(load_scenario(args.case), overrides), None
        if scenario.duration <= RMSE_START:
            raise UsageError(
                f"duration = {scenario.duration:g}: the RMSE window starts at "
                f"{RMSE_START:g} s, so a session must be longer"
            )
        check_inputs(scenario, params)
        if controller is not None:
            check_options_apply(args, scenario, params)
            check_buildable(scenario, controller, params)
        label = f"{scenario.name}-{controller}-serve" if controller else f"{scenario.name}-plant"
        out = Path(args.out) if args.out else output_path("results/hardware", label)
        check_output_dir(out, "--out", own_files=SESSION_FILES)
    return scenario, params, out


def cmd_serve(args) -> int:
    from ..hardware.serve import build_controller_side
    from ..hardware.serve_loop import ControllerLoop

    link = _link(args)
    scenario, params, out = _resolve(args, args.controller)
    parts = build_controller_side(scenario, args.controller, params, link)
    print(
        f"serving {args.controller} on {link.url} ({link.status_channel} -> "
        f"{link.command_channel}) for {scenario.duration:g} s ...",
        flush=True,
    )
    loop = ControllerLoop(parts, scenario, link, args.stale_periods, args.wait, args.lost_status)
    session = loop.run()
    return serve_report(session, scenario, args.controller, params, out)


def cmd_plant(args) -> int:
    from ..hardware.arm import run_arm

    link = _link(args)
    _check_seconds("--watchdog", args.watchdog)
    scenario, _, out = _resolve(args, None)
    if args.watchdog < scenario.control_period:
        from ..errors import UsageError

        raise UsageError(
            f"--watchdog {args.watchdog:g}: must be at least one control period "
            f"({scenario.control_period:g} s)"
        )
    print(
        f"arm {scenario.name} on {link.url} ({link.command_channel} -> "
        f"{link.status_channel}), watchdog {args.watchdog:g} s; waiting for a command ...",
        flush=True,
    )
    start = time.perf_counter()
    session = run_arm(scenario, link, args.watchdog, args.wait)
    return plant_report(session, out, time.perf_counter() - start)


def serve_report(session, scenario, controller: str, params, out) -> int:
    """Writes the controller side's folder, prints its table and timing; 1 if it stopped."""
    from ..output.run_table import format_table
    from ..sim.run_record import effort_check, settling_bounds

    trajectory, timing = session.trajectory, session.timing
    metrics = compute_if_measurable(trajectory)
    extra = {
        "params": params.as_dict() if params is not None else {},
        "wall_time": timing["wall_s"],
        "timing": timing,
        "stopped": session.stop,
        "seen_by": "controller (measured status)",
    }
    bounds = settling_bounds(controller, params, scenario.num_joints)
    limits = effort_check(scenario, metrics) if metrics is not None else None
    if bounds is not None:
        extra["settling_time_bound"] = bounds
    extra.update(limits or {})
    _write_serve_session(session, controller, metrics, extra, out)
    if metrics is not None:
        print(format_table(metrics, bounds, limits))
    _print_serve_timing(timing, out)
    return report_stop(session.stop)


def _write_serve_session(session, controller: str, metrics, extra: dict, out) -> None:
    from ..hardware.files import timing_figure, write_session

    figure = timing_figure(
        f"serve {controller}: timing",
        {"status to command": session.latency, "compute per step": session.compute},
        session.timing["budget_ms"],
    )
    columns = {
        "wall": session.wall,
        "latency_ms": 1e3 * session.latency,
        "compute_ms": 1e3 * session.compute,
    }
    write_session(out, session.trajectory, metrics, extra, columns, figure)


def _print_serve_timing(timing: dict, out) -> None:
    _print_timing(
        "controller",
        timing,
        ("latency_ms", "status to command"),
        ("compute_ms", "compute per step"),
        ("jitter_ms", "status period jitter"),
    )
    print(
        f"statuses lost {timing['lost_statuses']} (in {timing['lost_gaps']} gaps, the longest "
        f"{timing['longest_gap_periods']} periods; policy {timing['lost_policy']}), repeated "
        f"{timing['repeated_statuses']}, skipped {timing['skipped_statuses']}; overruns "
        f"{timing['overruns']}; wrote {out}/metrics.json, timeseries.csv, timing.png"
    )


def plant_report(session, out, wall: float) -> int:
    """Writes the arm side's folder, prints its table and timing; 1 if the driver stopped."""
    from ..hardware.files import timing_figure, write_session
    from ..output.run_table import format_table

    trajectory, timing = session.trajectory, session.timing
    metrics = compute_if_measurable(trajectory)
    extra = {
        "wall_time": wall,
        "timing": timing,
        "stopped": session.stop,
        "seen_by": "arm (true state)",
    }
    figure = timing_figure(
        "plant: timing",
        {"status to command": session.latency, "status period jitter": session.jitter},
        1e3 * trajectory.scenario.control_period,
    )
    write_session(
        out, trajectory, metrics, extra, {"wall": session.wall, "command_age": session.age}, figure
    )
    if metrics is not None:
        print(format_table(metrics))
    _print_timing(
        "arm", timing, ("latency_ms", "status to command"), ("jitter_ms", "status period jitter")
    )
    print(
        f"clamped periods {timing['clamped_periods']}; wrote {out}/metrics.json, "
        f"timeseries.csv, timing.png"
    )
    return report_stop(session.stop)


def _print_timing(side: str, timing: dict, *items) -> None:
    from ..hardware.timing import describe

    for key, label in items:
        print(describe(f"{side} {label}", timing[key]))
    m = timing["deadline_misses"]
    if m["total"]:
        print(
            f"{side} deadline misses: {m['count']} of {m['total']} ({100 * m['fraction']:.2f} %)"
        )


def report_stop(stop: str | None) -> int:
    if stop is None:
        return 0
    print(f"fara-drake: {stop}", file=sys.stderr)
    return 1


HARDWARE_COMMANDS = {"serve": cmd_serve, "plant": cmd_plant}
