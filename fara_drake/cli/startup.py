"""Ctrl-C while the command line starts, said as "interrupted" (exit 130) as later.

Importing the command line imports Drake, which takes about a second; a KeyboardInterrupt
raised inside it printed the import's traceback, and one inside pydrake's extension modules
ended in `ImportError: initialization failed` (exit 1). `cli/__init__.py` therefore imports
the commands between `hold_interrupts()` and `release_interrupts()`: a SIGINT that comes
meanwhile is noted in `CAME`, and `main` then ends with "interrupted", exit 130, before
any work. The previous handler is back once the imports are done, so importing
`fara_drake.cli` (as the tests do) leaves Ctrl-C as it was. Only the main thread can set a
handler; elsewhere, or where SIGINT is ignored, this does nothing.

This module imports only `signal`, so the hold starts a few milliseconds after Python
runs fara-drake's first line. Before that, Python's own start-up (site, .pth files: 30-80
ms on a loaded 2-core machine) answers a SIGINT with its own traceback or dies of it.
"""

from __future__ import annotations

import signal

CAME: list[int] = []  # the SIGINTs noted while held, until `main` takes them
_previous: list = []  # the handler the hold replaced


def hold_interrupts() -> None:
    """From now on, a SIGINT is appended to CAME instead of raising KeyboardInterrupt."""
    previous = signal.getsignal(signal.SIGINT)
    if previous in (signal.SIG_IGN, None):
        return
    try:
        signal.signal(signal.SIGINT, lambda signum, frame: CAME.append(signum))
    except ValueError:  # not the main thread: it cannot hold, and is not a command's start
        return
    _previous.append(previous)


def release_interrupts() -> None:
    """The handler from before `hold_interrupts` back."""
    if _previous:
        signal.signal(signal.SIGINT, _previous.pop())


def interrupted_while_starting() -> bool:
    """Whether a SIGINT came while the commands were imported; it is then taken."""
    came = bool(CAME)
    CAME.clear()
    return came
