"""`fara-drake run`: one case under one controller, simulated in a process of its own
(sim/isolation.py), its table printed and its folder written (output/results.py).

Its visual options:

- `--record`: DIR/recording.html, the run replayed in Meshcat (output/recording.py: the
  arm, the reference as a ghost, the desired tip path), one self-contained file.
- `--meshcat`: a live Meshcat. Its URL is printed before the run starts; the arm moves
  there while it is simulated, and once the run is written the same page holds the
  run's recording (play it with the page's animation controls). The process then keeps
  serving until Ctrl-C, which ends it with status 0: the run is complete and written by
  then. (A run is simulated faster than real time; `--set
  simulator.target_realtime_rate=1` shows it at the speed of the arm.)
- DIR/tracking.png, the tracking error and torque per joint (output/run_figure.py), is
  drawn by default; `--no-figure` skips it (measured 3.6 s for a 15 s run of three joints
  on a 2-core machine at load 16, 0.6 s of it building the figure, the rest rendering).
A link without visual geometry is drawn as a capsule in both views (output/capsules.py).
"""

from __future__ import annotations

import contextlib
import logging
import sys
import time

from ..controllers import METHODS
from ..output.results import RUN_FILES, check_output_dir, output_path, write_run
from ..output.run_table import format_table
from ..runtime.deadline import MIN_SECONDS, deadline, default_timeout
from ..sim import metrics as metrics_lib
from ..sim.isolation import ProcessDied, call_isolated, died_error
from ..sim.preflight import check_buildable, check_cost, check_window, describe, run_cost
from ..sim.run_record import effort_check, joint_limits, settling_bounds
from ..sim.simulation import simulate
from .inputs import (
    check_options_apply,
    controller_label,
    drake_warnings_held,
    out_arg,
    resolve_run,
)
from .options import BUDGET, CASE, CONTROLLER, SCENARIO, out_option


def add_parser(sub) -> None:
    run = sub.add_parser(
        "run",
        parents=[CASE, CONTROLLER, out_option("results/runs/CASE-CONTROLLER"), SCENARIO, BUDGET],
        help="simulate one case under one controller",
    )
    run.add_argument("--duration", type=float, help="seconds (default: the case's, 15)")
    add_visual_options(run)


def cmd_run(args) -> int:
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
    bounds, why_not, limits = run_bounds(scenario, args.controller, params, metrics)
    if why_not:
        extra["settling_time_bound_withheld"] = why_not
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


def run_bounds(scenario, controller: str, params, metrics):
    """(A5's settling bounds or None, why they are withheld or "", the effort check): the
    bounds are shown only where the assumptions of eq 44 hold (sim/run_checks.py)."""
    from ..sim.run_checks import bound_applies

    bounds = settling_bounds(controller, params, scenario.num_joints)
    limits = effort_check(scenario, metrics)
    if bounds is None:
        return None, "", limits
    why_not = bound_applies(scenario, controller, params, metrics, limits)
    return (None if why_not else bounds), why_not, limits


def check_run(args):
    """(scenario, params, output folder) of `run`, every input checked before it starts."""
    scenario, params = resolve_run(args.case, args.controller, args.duration, args.param, args)
    check_window(scenario)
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
    (sim/run_checks.tde_gate, on a scenario known to build), then the run, announced once it starts
    (in a child, stdout is the caller's)."""
    from ..sim.run_checks import tde_gate

    with drake_warnings_held():
        check_buildable(scenario, controller, params)
        tde_lines = tde_gate(scenario, controller, params)  # needs a buildable scenario
    for line in tde_lines:
        print(line, flush=True)
    print(
        f"simulating {scenario.name} with {controller} for {scenario.duration:g} s ...", flush=True
    )
    return simulate(scenario, controller, params, meshcat=meshcat)


def add_visual_options(parser) -> None:
    parser.add_argument(
        "--record",
        action="store_true",
        help="also write DIR/recording.html (the run replayed in Meshcat)",
    )
    parser.add_argument(
        "--meshcat",
        action="store_true",
        help="serve a live Meshcat (its URL is printed) and keep it, with "
        "the run's recording, until Ctrl-C",
    )
    parser.add_argument(
        "--no-figure",
        action="store_true",
        help="skip DIR/tracking.png (tracking error and torque per joint)",
    )


def start_meshcat(args):
    """A Meshcat serving now, its URL printed; None without --meshcat."""
    if not args.meshcat:
        return None
    from pydrake.geometry import Meshcat

    meshcat = Meshcat()
    print(f"Meshcat: {meshcat.web_url()}", flush=True)
    return meshcat


def visual_files(args, trajectory, effort_limits, meshcat=None) -> dict[str, bytes]:
    """{name: bytes} of the run folder's figure and recording, as the options ask. With
    a live Meshcat, the recording is published there too."""
    files = {}
    if not args.no_figure:
        from ..output.run_figure import tracking_png
        from ..sim.metrics import RMSE_START

        files["tracking.png"] = tracking_png(trajectory, RMSE_START, effort_limits)
    if args.record or meshcat is not None:
        from ..output.recording import recording_html

        with _quiet_meshcat(meshcat is None):  # no "listening at" line for a file
            html = recording_html(trajectory, meshcat=meshcat)
        if args.record:
            files["recording.html"] = html.encode()
    return files


@contextlib.contextmanager
def _quiet_meshcat(quiet: bool):
    """Drake's INFO lines (Meshcat's "listening for connections") held back while a
    recording is made for a file only: nobody is meant to connect to that Meshcat."""
    logger = logging.getLogger("drake")
    level = logger.level
    if quiet:
        logger.setLevel(logging.WARNING)
    try:
        yield
    finally:
        logger.setLevel(level)


def serve(meshcat) -> int:
    """Keeps the live Meshcat until Ctrl-C; the run is already written, so status 0. The
    prompt is inside the try: a Ctrl-C the moment it is read still ends with 0."""
    try:
        print(
            f"Meshcat at {meshcat.web_url()} holds the run's recording; press Ctrl-C to stop",
            flush=True,
        )
        while True:
            time.sleep(0.5)
    except KeyboardInterrupt:
        print("stopped serving Meshcat", file=sys.stderr)
    return 0
