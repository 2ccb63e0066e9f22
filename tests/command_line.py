"""`fara-drake ARGS` run in the test's own process: `cli.main.main`, the command line's
entry point, with what a process of its own would give it and keep from it. Its exit
status and what it wrote to stdout and stderr come back as a CompletedProcess.

For the tests whose subject is a command's files, messages and exit status, not the
process boundary: that saves starting Python and importing Drake (about 1 CPU-s a
command, docs/testing.md "Suite time"). Tests of what only a process shows start one with
`run_process`: a plugin that ends its process, Ctrl-C, the installed script, a warning said
once per process, and the lines `run` prints from its child (the TDE condition, "simulating
..."), which in a process that runs threads (pytest's) go to the fork server's stdout.

As a process of its own would:
- it runs in `cwd` (the environment is the test's: monkeypatch.setenv);
- Drake's warnings reach stderr as "message" lines (Python's last-resort handler, which a
  process of its own uses: pytest's handlers are set aside for the call);
- a module it imports (a user's plugin) is forgotten after it, so a second command that
  imports another file of the same name gets that one; so is the folder it adds to
  sys.path.
"""

from __future__ import annotations

import contextlib
import io
import logging
import os
import subprocess
import sys

import fara_drake
from fara_drake.cli.main import main


def run_command(*args, cwd=None) -> subprocess.CompletedProcess:
    """`fara-drake *args` as a CompletedProcess (module docstring)."""
    out, err = io.StringIO(), io.StringIO()
    with contextlib.ExitStack() as stack:
        if cwd is not None:
            stack.enter_context(contextlib.chdir(cwd))
        stack.enter_context(_forgetting_imports())
        stack.enter_context(_warnings_to(err))
        stack.enter_context(contextlib.redirect_stdout(out))
        stack.enter_context(contextlib.redirect_stderr(err))
        code = main([str(a) for a in args])
    return subprocess.CompletedProcess(["fara-drake", *args], code, out.getvalue(), err.getvalue())


def run_process(*args, cwd=None, timeout=900) -> subprocess.CompletedProcess:
    """`fara-drake *args` as the installed command, in a process of its own."""
    command = [os.path.join(os.path.dirname(sys.executable), "fara-drake"), *map(str, args)]
    return subprocess.run(command, cwd=cwd, capture_output=True, text=True, timeout=timeout)


# Where installed modules live: they stay imported (importing numpy or Drake twice breaks).
INSTALLED = tuple(
    os.path.realpath(p)
    for p in {sys.prefix, sys.base_prefix, sys.exec_prefix, os.path.dirname(fara_drake.__file__)}
)


def _users_module(module) -> bool:
    path = getattr(module, "__file__", None)
    return path is not None and not os.path.realpath(path).startswith(INSTALLED)


@contextlib.contextmanager
def _forgetting_imports():
    modules, path = set(sys.modules), list(sys.path)
    try:
        yield
    finally:
        for name in set(sys.modules) - modules:
            if _users_module(sys.modules[name]):
                del sys.modules[name]
        sys.path[:] = path


@contextlib.contextmanager
def _warnings_to(stream):
    root = logging.getLogger()
    handlers = list(root.handlers)
    last_resort = logging.StreamHandler(stream)
    last_resort.setLevel(logging.WARNING)
    root.handlers[:] = [last_resort]
    try:
        yield
    finally:
        root.handlers[:] = handlers
