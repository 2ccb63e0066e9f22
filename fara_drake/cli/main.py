"""The `fara-drake` command line. Composes the library, writes files, shows progress."""

from __future__ import annotations

import argparse
import multiprocessing
import os
import sys

from . import arm, calibrate, hardware, reproduce, run, study, sweep, tune
from .exits import exit_status
from .options import Parser
from .startup import interrupted_while_starting

COMMANDS = {  # name: the function that runs it; each module also adds its parser
    "run": run.cmd_run,
    "reproduce": reproduce.cmd_reproduce,
    "sweep": sweep.cmd_sweep,
    "study": study.cmd_study,
    "tune": tune.cmd_tune,
    "calibrate": calibrate.cmd_calibrate,
    "arm": arm.cmd_arm,
    **hardware.HARDWARE_COMMANDS,  # serve, plant: fara_drake/hardware/
}


# What a pool's worker imports before its first job: the fork server imports these once, so
# each worker forked from it starts with Drake and fara-drake loaded (0.4-0.6 CPU-s saved
# per worker; benchmarks/worker_start.py). Only for the commands that start pools of many
# workers: `run`'s one isolated call gains nothing, and a preloading fork server is slower
# to fork its first worker (a run timed out before then left the late worker's traceback
# under its one-line message: 2 runs in 25 on a loaded machine, none without the preload).
# The fork server is one per process, so setting this is the program's, never the library's.
WORKER_MODULES = (
    "fara_drake.sim.simulation",
    "fara_drake.sim.isolation",
    "fara_drake.studies.sweep",
    "fara_drake.optimize.trials",
)
POOL_COMMANDS = ("reproduce", "sweep", "study", "tune", "calibrate")


def preload_workers() -> None:
    """Has this process's fork server import WORKER_MODULES (with `__main__`, its default)
    before it forks its first worker; a no-op where there is no fork server."""
    if "forkserver" in multiprocessing.get_all_start_methods():
        multiprocessing.get_context("forkserver").set_forkserver_preload(
            ["__main__", *WORKER_MODULES]
        )


def build_parser() -> argparse.ArgumentParser:
    parser = Parser(prog="fara-drake", description=__doc__)
    sub = parser.add_subparsers(dest="command", required=True, parser_class=Parser)
    for module in (run, reproduce, sweep, study, tune, calibrate):
        module.add_parser(sub)
    arm.add_arm_parser(sub)
    hardware.add_hardware_commands(sub)
    return parser


def main(argv=None) -> int:
    """Exit status (cli/exits.py): 0 done, 1 diverged, 2 bad input, 3 a controller's bug,
    4 a bug of fara-drake's own, 130 interrupted."""
    if os.getcwd() not in sys.path and "" not in sys.path:
        # As `python -m` does: `--controller mymodule:factory` finds modules here.
        sys.path.insert(0, os.getcwd())
    return exit_status(_run_command, argv)


def _run_command(argv) -> int:
    if interrupted_while_starting():  # Ctrl-C while the commands were imported
        raise KeyboardInterrupt
    args = build_parser().parse_args(argv)
    if args.command in POOL_COMMANDS:
        preload_workers()
    return COMMANDS[args.command](args)
