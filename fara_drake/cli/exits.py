"""How a command ends, as its exit status and one line on stderr (README's exit codes).

0 done, 1 diverged or timed out, 2 bad input, 3 a controller's bug, 4 a bug of fara-drake's
own (any exception not in EXITS: a `ValueError` from inside the library is a bug, never
bad input), 130 interrupted, 141 the reader of our output left (`| head`)."""

from __future__ import annotations

import os
import sys

from ..errors import ControllerFailure, InputError, RunTimedOut, SimulationDiverged

EXITS = (  # (what ended the command, its status, its line after "fara-drake: ")
    (InputError, 2, lambda err: f"error: {err}"),
    (SimulationDiverged, 1, str),
    (RunTimedOut, 1, str),
    (ControllerFailure, 3, str),
    (KeyboardInterrupt, 130, lambda err: "interrupted"),
)
INTERNAL = 4
BROKEN_PIPE = 141


def exit_status(command, args) -> int:
    """`command(args)`'s status; what ended it is reported in one line, never a traceback
    (FARA_DRAKE_DEBUG=1 shows the traceback of an internal error)."""
    try:
        return command(args)
    except BrokenPipeError:  # the reader of our output left: stop quietly
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return BROKEN_PIPE
    except (Exception, KeyboardInterrupt, RunTimedOut) as err:
        for kind, status, line in EXITS:
            if isinstance(err, kind):
                print(f"fara-drake: {line(err)}", file=sys.stderr)
                return status
        if os.environ.get("FARA_DRAKE_DEBUG"):
            raise
        print(f"fara-drake: {internal_error(err)}", file=sys.stderr)
        return INTERNAL


def internal_error(err: BaseException) -> str:
    text = str(err).strip().splitlines()[0] if str(err).strip() else ""
    return (
        f"internal error, a bug in fara-drake ({type(err).__name__}: {text}); "
        f"FARA_DRAKE_DEBUG=1 shows where"
    )
