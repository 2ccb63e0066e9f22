"""One call in a process of its own, so that a controller which ends its process (a
segfault, `os._exit`, an abort in Drake) is reported instead of taking the caller with it.

`call_isolated(fn, *args)` runs fn(*args) in one worker of `runtime.pool.process_pool`
(forked from the caller when it runs no other thread, else started from the fork server;
Ctrl-C left to the caller, ended with it) and returns its result or
re-raises its exception here. A process that dies without an answer raises `ProcessDied`
with its exit status; `died_error` turns that into the error to report: a controller's
bug (`ControllerExit`) when a user's controller ran, else a bug below fara-drake's Python
(Drake, or fara-drake's own systems).

Why a process and not `faulthandler`: faulthandler prints where a segfault happened but
the process still dies with the signal, and nothing inside a process survives `os._exit`
or SIGKILL; only a parent sees those and can say what happened.
"""

from __future__ import annotations

import pickle
import signal
import sys
from concurrent.futures.process import BrokenProcessPool

from ..errors import ControllerExit


class ProcessDied(Exception):
    """The process running an isolated call ended without an answer."""

    def __init__(self, exitcode: int | None):
        self.exitcode = exitcode
        super().__init__(describe_exit(exitcode))


def describe_exit(exitcode: int | None) -> str:
    """`killed its process with SIGSEGV`, `ended its process with exit status 0`, ..."""
    if exitcode is not None and exitcode < 0:
        try:
            name = signal.Signals(-exitcode).name
        except ValueError:
            name = f"signal {-exitcode}"
        return f"killed its process with {name}"
    if exitcode is not None:
        return f"ended its process with exit status {exitcode} (os._exit or an abort)"
    return "ended its process"


def _call_in_child(path: list, controller: str | None, fn, payload: bytes):
    """In the child: the caller's import path first (a controller given as module:factory
    is found as in the caller), `controller` loaded (the arguments may hold instances of a
    user's parameter class, which unpickle only once its module is loaded), then fn."""
    sys.path[:0] = [p for p in path if p not in sys.path]
    if controller is not None:
        from ..controllers import get_method

        get_method(controller)
    return fn(*pickle.loads(payload))


def call_isolated(fn, *args, controller: str | None = None):
    """fn(*args) in a process of its own (module docstring), with `controller` (a method
    name) loaded there first; raises ProcessDied."""
    from ..runtime.pool import process_pool
    from ..runtime.workers import exit_status, join_manager, stop_pool

    pool = process_pool(1, fork_if_alone=True)
    try:
        future = pool.submit(_call_in_child, list(sys.path), controller, fn, pickle.dumps(args))
        processes = list(getattr(pool, "_processes", {}).values())
        try:
            return future.result()
        except BrokenProcessPool:
            join_manager(pool, 10.0)  # it reaps the dead worker; its status is then kept
            # It has died: the join only waits for it to be reaped (a status of 0 counts).
            raise ProcessDied(exit_status(processes, 10.0)) from None
    finally:
        stop_pool(pool)


def died_error(died: ProcessDied, controller: str, user_controller: bool) -> Exception:
    """The error to report for a run whose process died: a user's controller's bug
    (ControllerExit, exit 3), or, under a built-in one, a bug below fara-drake's Python."""
    if user_controller:
        return ControllerExit(controller, describe_exit(died.exitcode), "the run was simulated")
    return RuntimeError(
        f"the process simulating {controller} {describe_exit(died.exitcode)}: "
        f"a crash in Drake or in fara-drake"
    )
