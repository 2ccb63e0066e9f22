"""The one process pool of the package: paper runs, sweeps, tuning and scripts all start
their worker processes here; `Executor` runs jobs on it or on a Dask cluster."""

from __future__ import annotations

import multiprocessing
import os
import numbers
import threading
from concurrent.futures import ProcessPoolExecutor

from ..errors import InputError
from .workers import init_worker


def process_pool(jobs: int, fork_if_alone: bool = False) -> ProcessPoolExecutor:
    """`jobs` worker processes started from a clean fork server: forking the caller
    directly is unsafe once it runs threads (Meshcat's server, for one). With
    `fork_if_alone`, a caller whose only thread is the main one is forked instead (its
    workers start without importing Drake again). The workers ignore Ctrl-C and end with
    the main process (fara_drake.runtime.workers.init_worker)."""
    if isinstance(jobs, bool) or not isinstance(jobs, numbers.Integral) or jobs < 1:
        raise ValueError(f"jobs = {jobs!r}: must be a whole number >= 1")
    alone = fork_if_alone and threading.active_count() == 1 \
        and "fork" in multiprocessing.get_all_start_methods()
    return ProcessPoolExecutor(int(jobs), mp_context=multiprocessing.get_context(
        "fork" if alone else "forkserver"), initializer=init_worker, initargs=(os.getpid(),))


class Executor:
    """Where independent jobs run: local processes (`process_pool`), or a Dask cluster
    with `scheduler`; `slots` is how many run at once. Used as a context manager."""

    def __init__(self, jobs=1, scheduler=None):
        self.jobs, self.scheduler = jobs or 1, scheduler
        self._pool = self._client = None

    def __enter__(self):
        if self.scheduler:
            try:
                from dask.distributed import Client
            except ImportError:
                raise InputError("--scheduler needs dask.distributed: "
                                 "pip install 'fara-drake[dask]'") from None
            self._client = Client(self.scheduler)
            self.slots = max(1, sum(self._client.nthreads().values()))
        else:
            self._pool = process_pool(self.jobs)
            self.slots = self.jobs
        return self

    def __exit__(self, *exc):
        if self._client is not None:
            self._client.close()
        if self._pool is not None:
            self._pool.shutdown(cancel_futures=True)
        return False

    def submit(self, fn, arg):
        if self._client is not None:
            return self._client.submit(fn, arg, pure=False)
        return self._pool.submit(fn, arg)

    def next_done(self, futures):
        """One finished future of `futures` (waits for the first)."""
        if self._client is not None:
            from dask.distributed import wait
            done = wait(futures, return_when="FIRST_COMPLETED").done
        else:
            from concurrent.futures import FIRST_COMPLETED, wait
            done = wait(futures, return_when=FIRST_COMPLETED).done
        return next(f for f in futures if f in done)
