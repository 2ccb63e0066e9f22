"""Wall-clock limits of runs, sweep points and trials.

A controller's import, factory or law that never returns would otherwise block `run`
forever and keep a sweep or a tuning on one point. `deadline(seconds, what)` bounds a block:

- In a process's main thread (the `run` command, each worker of the process pool) a
  SIGALRM timer raises `RunTimedOut` where the block is then running. Every system of a
  fara-drake diagram that calls Python code (the controllers, the monitor) lets it arrive
  within one integration step; a Python loop, a sleep or a wait in a plugin is interrupted
  there. It is a BaseException, so a controller's `except Exception` cannot swallow it.
- A hang that never returns to Python (inside a C extension) cannot be interrupted: after
  a further `GRACE` seconds a watchdog thread ends the process with status `HUNG_STATUS`
  (after `announce`, a one-line message on stderr, which only the command line asks for).
  A pool worker that ends so is recorded as a failed point by the crash handling of
  runtime.workers.
- Outside the main thread (a Dask worker's task threads) no timer can be set and the block
  runs unbounded: a Dask cluster has its own limits.

`default_timeout(cost)` derives the limit from the cost estimate of sim.preflight:
`MIN_SECONDS` plus `FACTOR` times the estimated seconds. The estimate is a rough one (the
paper runs take 2-5 times it), so the limit is far above any run that works and still
finite for one that hangs. `--timeout SECONDS` sets it on the command line.
"""

from __future__ import annotations

import contextlib
import math
import os
import signal
import threading

from ..errors import RunTimedOut

MIN_SECONDS = 120.0  # never less: a slow machine, a cold import of Drake
FACTOR = 50.0  # times preflight's estimate of the run's seconds
GRACE = 10.0  # s after the limit before a hang outside Python ends the process
HUNG_STATUS = 124  # the exit status of a process ended by the watchdog (as timeout(1))
MAX_SECONDS = 1e7  # about 116 days: a limit beyond it is no limit


def default_timeout(cost) -> float:
    """The wall-clock limit (s) of work whose estimate is `cost` (a preflight.Cost, or a
    number of seconds)."""
    seconds = getattr(cost, "seconds", cost)
    return float(min(MAX_SECONDS, MIN_SECONDS + FACTOR * float(seconds)))


def check_timeout(value, field: str = "--timeout") -> float:
    """`value` as a limit in seconds; InputError naming `field` unless 0 < value <= MAX."""
    from ..errors import InputError

    ok = isinstance(value, (int, float)) and not isinstance(value, bool)
    if not (ok and math.isfinite(value) and 0 < value <= MAX_SECONDS):
        raise InputError(
            f"{field} = {value!r}: must be a number of seconds > 0 and at most {MAX_SECONDS:g}"
        )
    return float(value)


@contextlib.contextmanager
def deadline(seconds: float | None, what: str, announce: bool = False):
    """Raises RunTimedOut in the block after `seconds` of wall-clock time (None: no limit);
    see the module docstring for a block that does not return to Python."""
    if seconds is None or threading.current_thread() is not threading.main_thread():
        yield
        return
    seconds = float(seconds)

    def expire(signum, frame):
        raise RunTimedOut(what, seconds)

    previous = signal.signal(signal.SIGALRM, expire)
    done = threading.Event()
    watchdog = threading.Thread(
        target=_watch, args=(done, seconds, what, announce), daemon=True, name="deadline-watchdog"
    )
    signal.setitimer(signal.ITIMER_REAL, seconds)
    watchdog.start()
    try:
        yield
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0)
        done.set()
        signal.signal(signal.SIGALRM, previous)


def _watch(done: threading.Event, seconds: float, what: str, announce: bool) -> None:
    if done.wait(seconds + GRACE):
        return
    if announce:
        line = (
            f"fara-drake: {what} timed out after {seconds:g} s of wall-clock time and "
            f"did not return to Python within {GRACE:g} s more (a hang in compiled code); "
            f"stopped\n"
        )
        with contextlib.suppress(OSError):
            os.write(2, line.encode())
    os._exit(1 if announce else HUNG_STATUS)
