"""`fara-drake run`'s visual options and its joint-limit columns.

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

import numpy as np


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


# ---- joint limits in the table ------------------------------------------------------


def limit_header() -> str:
    return f" {'q out rad':>10} {'v out r/s':>10}"


def limit_cells(record: dict, i: int) -> str:
    q, v = record["position_excursion"][i], record["velocity_excursion"][i]
    return f" {_amount(q):>10} {_amount(v):>10}"


def _amount(x) -> str:
    return "0" if x == 0 else f"{x:.3g}"


def limit_warning(record: dict) -> list[str]:
    """A line per kind of limit that some joint went beyond, naming the joints."""
    lines = []
    for key, what, unit in (
        ("position_excursion", "position range", "rad"),
        ("velocity_excursion", "velocity limit", "rad/s"),
    ):
        values = np.asarray(record[key], float)
        joints = [str(i + 1) for i in np.flatnonzero(values > 0)]
        if joints:
            lines.append(
                f"warning: joint(s) {', '.join(joints)} went beyond the arm's {what} "
                f"(column 'q out' / 'v out', largest {values.max():.3g} {unit})"
            )
    return lines
