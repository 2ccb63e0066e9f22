"""The one process pool of the package: paper runs, sweeps, tuning and scripts all start
their worker processes here; `Executor` runs jobs on it or on a Dask cluster."""

from __future__ import annotations

import dataclasses
import multiprocessing
import numbers
import os
import threading
from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait
from concurrent.futures.process import BrokenProcessPool

from ..errors import InputError
from .scheduler_probe import not_a_scheduler
from .workers import WorkerCrash, init_worker, stop_pool, worker_exit_status


def process_pool(jobs: int, fork_if_alone: bool = False) -> ProcessPoolExecutor:
    """`jobs` worker processes started from a clean fork server: forking the caller
    directly is unsafe once it runs threads (Meshcat's server, for one). With
    `fork_if_alone`, a caller whose only thread is the main one is forked instead (its
    workers start without importing Drake again). The workers ignore Ctrl-C and end with
    the main process (fara_drake.runtime.workers.init_worker)."""
    if isinstance(jobs, bool) or not isinstance(jobs, numbers.Integral) or jobs < 1:
        raise InputError(f"jobs = {jobs!r}: must be a whole number >= 1")
    alone = (
        fork_if_alone
        and threading.active_count() == 1
        and "fork" in multiprocessing.get_all_start_methods()
    )
    return ProcessPoolExecutor(
        int(jobs),
        mp_context=multiprocessing.get_context("fork" if alone else "forkserver"),
        initializer=init_worker,
        initargs=(os.getpid(),),
    )


CONNECT_TIMEOUT = 5.0  # s: how long to wait for a Dask scheduler to answer


def connect(scheduler: str, error=InputError):
    """The one way to a Dask cluster: a client of `scheduler`, or `error` (InputError) in
    one line: at once for an empty address, where nothing listens or for an address Dask
    cannot parse ("not a scheduler address"), within CONNECT_TIMEOUT seconds where no
    scheduler answers (runtime.scheduler_probe), and Dask's own refusal after that."""
    try:
        from dask.distributed import Client
    except ImportError:
        raise error("--scheduler needs dask.distributed: pip install 'fara-drake[dask]'") from None
    if not str(scheduler).strip():
        raise error(
            f"--scheduler {scheduler!r}: an empty address is not a Dask scheduler; give "
            f"one (tcp://host:8786), or leave --scheduler out to run on local processes"
        )
    try:
        _parse(scheduler)
    except ValueError as err:
        raise error(
            f"--scheduler {scheduler!r}: not a scheduler address ({_reason(err)})"
        ) from None
    absent = not_a_scheduler(scheduler, CONNECT_TIMEOUT)
    if absent:
        raise error(f"--scheduler {scheduler!r}: no Dask scheduler reached there ({absent})")
    try:
        return Client(scheduler, timeout=CONNECT_TIMEOUT)
    except (ValueError, TypeError, AttributeError) as err:  # what its client refuses of it
        raise error(
            f"--scheduler {scheduler!r}: not a scheduler address ({_reason(err)})"
        ) from None
    except (OSError, TimeoutError) as err:
        raise error(
            f"--scheduler {scheduler!r}: no Dask scheduler reached there within "
            f"{CONNECT_TIMEOUT:g} s ({_reason(err)})"
        ) from None


def _parse(scheduler) -> None:
    """Dask's own reading of the address (ValueError), without starting a client (whose
    IO-loop thread once failed its own start assertion in the suite, on a loaded machine)."""
    from distributed.comm.addressing import parse_address
    from distributed.comm.registry import get_backend

    scheme, location = parse_address(str(scheduler))
    backend = get_backend(scheme)
    if scheme in ("tcp", "tls", "ws", "wss"):
        backend.get_address_host_port(location)


def _reason(err: BaseException) -> str:
    return str(err).splitlines()[0][:200] if str(err) else type(err).__name__


def check_scheduler(scheduler: str, error=InputError) -> None:
    """`error` in one line unless a Dask scheduler answers at `scheduler` (`connect`): the
    whole connection is made, then closed, so a command refuses before it writes."""
    connect(scheduler, error).close()


class WorkerCrashed(RuntimeError):
    """`Executor.result` of a job whose worker process died running it (a segfault, the
    OOM killer, os._exit; on Dask, KilledWorker): the message says how."""


class Executor:
    """Where independent jobs run: local processes (`process_pool`), or a Dask cluster
    with `scheduler` (`connect`); `slots` is how many run at once. Used as a context
    manager. A job whose argument has a `timeout` field gets `timeout` there (if given).

    A local worker that dies breaks its pool: every job then in flight is run again alone
    in a one-worker pool, so only the one that kills its worker is a crash, and the pool
    is made again (runtime.workers.isolated_map does the same for a map)."""

    def __init__(self, jobs=1, scheduler=None, timeout=None):
        self.jobs, self.scheduler, self.timeout = jobs or 1, scheduler, timeout
        self._pool = self._client = None
        self._inflight = set()

    def __enter__(self):
        if self.scheduler:
            self._client = connect(self.scheduler)
            self.slots = max(1, sum(self._client.nthreads().values()))
        else:
            self._pool = process_pool(self.jobs)
            self.slots = self.jobs
        return self

    def __exit__(self, *exc):
        if self._client is not None:
            self._client.close()
        if self._pool is not None:
            if exc[0] is None:
                self._pool.shutdown(cancel_futures=True)
            else:
                stop_pool(self._pool)
        return False

    def submit(self, fn, arg):
        if self.timeout and dataclasses.is_dataclass(arg) and hasattr(arg, "timeout"):
            arg = dataclasses.replace(arg, timeout=self.timeout)
        if self._client is not None:
            return self._client.submit(fn, arg, pure=False)
        job = _Job(fn, arg, self._pool.submit(fn, arg))
        self._inflight.add(job)
        return job

    def next_done(self, futures):
        """One finished job of `futures` (waits for the first)."""
        if self._client is not None:
            from dask.distributed import wait as dask_wait

            done = dask_wait(futures, return_when="FIRST_COMPLETED").done
            return next(f for f in futures if f in done)
        settled = next((j for j in futures if j.settled), None)
        if settled is not None:
            return settled
        done = wait([j.future for j in futures], return_when=FIRST_COMPLETED).done
        job = next(j for j in futures if j.future in done)
        if isinstance(job.future.exception(), BrokenProcessPool):
            self._recover()
        job.settled = True
        self._inflight.discard(job)
        return job

    def result(self, job):
        """The job's result; WorkerCrashed if its worker process died running it."""
        if self._client is not None:
            from dask.distributed import KilledWorker

            try:
                return job.result()
            except KilledWorker as err:
                raise WorkerCrashed(f"the Dask workers running it died ({err})") from None
        if job.crash is not None:
            raise WorkerCrashed(
                f"{job.crash.reason} while running it (a crash in Drake or in the controller)"
            )
        return job.future.result()

    def _recover(self) -> None:
        """The pool broke: runs every job in flight alone (class docstring)."""
        stop_pool(self._pool)
        suspects = [j for j in self._inflight if not j.settled and _lost(j.future)]
        for job in suspects:
            alone = process_pool(1)
            try:
                job.future = _finished(alone.submit(job.fn, job.arg))
            except BrokenProcessPool:
                job.crash = WorkerCrash(worker_exit_status(alone))
            stop_pool(alone)
            job.settled = True
            self._inflight.discard(job)
        self._pool = process_pool(self.jobs)


class _Job:
    """A job on the local pool: its function, argument and current future."""

    def __init__(self, fn, arg, future):
        self.fn, self.arg, self.future = fn, arg, future
        self.crash, self.settled = None, False


def _lost(future) -> bool:
    """Whether a future of a broken pool never got its result (cancelled or broken)."""
    if future.cancelled() or not future.done():
        return True
    return isinstance(future.exception(), BrokenProcessPool)


def _finished(future):
    """`future` once done; raises BrokenProcessPool if its worker died."""
    exc = future.exception()
    if isinstance(exc, BrokenProcessPool):
        raise exc
    return future
