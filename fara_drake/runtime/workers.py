"""Worker processes that never outlive the main one, and a map over them that survives a
worker's crash.

- `init_worker(main_pid)` (a pool initializer): Ctrl-C is the main process's to handle
  (workers ignore SIGINT, so none prints a traceback), and a worker exits as soon as the
  main process is gone, however it died (a watcher thread waits on a pidfd, or polls).
  On Linux the worker also asks for SIGKILL when its parent (the fork server) dies. The
  fork server itself exits once the main process and every worker have gone.
- `isolated_map(fn, items, jobs, make_pool)`: yields (item, result) as items finish; a
  worker that dies (a segfault in Drake, os._exit, the OOM killer) breaks the pool: the
  pool is recreated, the items that were in flight are run again one at a time, and the
  one that kills its worker alone is yielded as a `WorkerCrash`, so the map goes on.
- `stop_pool(pool)`: on Ctrl-C or any error, kills the workers at once instead of
  waiting for their runs to end.
"""

from __future__ import annotations

import ctypes
import os
import select
import signal
import sys
import threading
import time
from concurrent.futures import FIRST_COMPLETED, wait
from concurrent.futures.process import BrokenProcessPool
from contextlib import contextmanager
from dataclasses import dataclass

_PR_SET_PDEATHSIG = 1


@dataclass(frozen=True)
class WorkerCrash:
    """The result of an item whose worker process died while running it."""

    exitcode: int | None

    @property
    def reason(self) -> str:
        if self.exitcode is not None and self.exitcode < 0:
            try:
                name = signal.Signals(-self.exitcode).name
            except ValueError:
                name = f"signal {-self.exitcode}"
            return f"the worker process was killed by {name}"
        from .deadline import HUNG_STATUS

        if self.exitcode == HUNG_STATUS:
            return (
                "the worker process was stopped: it was past its time limit and did not "
                "return to Python (a hang in compiled code)"
            )
        if self.exitcode is not None:
            return f"the worker process exited with status {self.exitcode}"
        return "the worker process died"


def init_worker(main_pid: int) -> None:
    """Pool initializer: see the module docstring."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    if sys.platform.startswith("linux"):
        try:
            ctypes.CDLL(None, use_errno=True).prctl(_PR_SET_PDEATHSIG, signal.SIGKILL, 0, 0, 0)
        except (OSError, AttributeError):
            pass
    threading.Thread(
        target=_exit_with, args=(main_pid,), daemon=True, name="exit-with-main"
    ).start()


def _exit_with(main_pid: int) -> None:
    """Returns never; ends this process once `main_pid` has ended."""
    try:
        fd = os.pidfd_open(main_pid)
    except (AttributeError, OSError):
        fd = None
    if fd is not None:
        select.select([fd], [], [])
    else:
        while _alive(main_pid):
            time.sleep(0.5)
    os._exit(1)


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        pass
    return True


def _processes(pool) -> list:
    return list((getattr(pool, "_processes", None) or {}).values())


def stop_pool(pool) -> None:
    """Kills the pool's workers now and shuts it down without waiting for their runs."""
    processes = _processes(pool)
    for process in processes:
        try:
            process.kill()
        except (OSError, AttributeError, ValueError):
            pass
    pool.shutdown(wait=False, cancel_futures=True)
    for process in processes:
        try:
            process.join(2.0)
        except (AssertionError, ValueError):
            pass
    join_manager(pool)


def join_manager(pool, seconds: float = 5.0) -> None:
    """Waits for the pool's manager thread to end (it does once the pool is shut down or
    broken). Left running, it races two things: the interpreter's exit hook, which writes
    to the wake-up pipe the thread closes ("Exception ignored ... Bad file descriptor"
    under a one-line error), and a caller reading a dead worker's exit status, which the
    thread reads too (a fork-server worker's status can be read once; the second reader
    gets 255)."""
    manager = getattr(pool, "_executor_manager_thread", None)
    if manager is not None:
        manager.join(seconds)


@contextmanager
def pool_of(make_pool, jobs: int):
    """`with pool_of(process_pool, 4) as pool:` waits for the pool's work on success, and
    stops its workers at once on an error or Ctrl-C (a plain `with pool:` would wait for
    every queued run first)."""
    pool = make_pool(jobs)
    try:
        yield pool
    except BaseException:
        stop_pool(pool)
        raise
    pool.shutdown(wait=True)


def exit_status(processes, timeout: float, skip_zero: bool = False) -> int | None:
    """The exit status of the first of `processes` that has one, each joined for up to
    `timeout` s first (a dead one: only until it is reaped; one that cannot be joined is
    passed over); a status of 0 is passed over too if `skip_zero`. None if none has one."""
    for process in processes:
        try:
            process.join(timeout)
        except (AssertionError, ValueError):
            continue
        if process.exitcode is not None and not (skip_zero and process.exitcode == 0):
            return process.exitcode
    return None


def worker_exit_status(pool) -> int | None:
    """The exit status of the worker of a broken one-worker pool (a worker that ended
    cleanly, status 0, is not the one that broke it)."""
    return exit_status(_processes(pool), 1.0, skip_zero=True)


def _until_broken(pool, fn, queue: list, jobs: int, running: dict, suspects: list):
    """Yields (item, fn(item)) as `pool` finishes the items of `queue` (taken from its
    end), at most 2 jobs in flight; returns True if the pool broke, with the items still
    in flight in `running` and the one whose result broke it in `suspects`."""
    broken = False
    while (queue or running) and not broken:
        while queue and len(running) < 2 * jobs and not broken:
            item = queue.pop()
            try:
                running[pool.submit(fn, item)] = item
            except BrokenProcessPool:
                queue.append(item)
                broken = True
        if not running:
            break
        done, _ = wait(running, return_when=FIRST_COMPLETED)
        for future in done:
            item = running.pop(future)
            try:
                result = future.result()
            except BrokenProcessPool:
                suspects.append(item)
                broken = True
                continue
            yield item, result
    return broken


def isolated_map(fn, items, jobs: int, make_pool):
    """Yields (item, fn(item) or WorkerCrash) for every item, in the order they finish.
    `make_pool(jobs)` makes a process pool (see the module docstring for crashes); at most
    2 jobs items are in flight, so a broken pool loses no more than that much work."""
    queue = list(items)[::-1]
    pool = make_pool(jobs)
    try:
        while queue:
            running, suspects = {}, []
            broken = yield from _until_broken(pool, fn, queue, jobs, running, suspects)
            if not broken:
                break
            if not suspects and not running:
                raise BrokenProcessPool("the worker processes die as they start")
            # The pool broke: every item in flight is a suspect. Each runs alone, so only
            # the one that kills its worker is recorded as a crash.
            suspects += list(running.values())
            stop_pool(pool)
            pool = make_pool(1)
            for item in suspects:
                try:
                    result = pool.submit(fn, item).result()
                except BrokenProcessPool:
                    result = WorkerCrash(worker_exit_status(pool))
                    stop_pool(pool)
                    pool = make_pool(1)
                yield item, result
            stop_pool(pool)
            pool = make_pool(jobs)
    finally:
        stop_pool(pool)
