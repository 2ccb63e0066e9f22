"""The one reader of a dead worker's exit status (runtime.workers.exit_status), which the
process pool (a broken pool's worker: joined 1 s, a clean exit passed over) and the isolated
call (its one process: joined 10 s, a status of 0 reported) share; real processes."""

from __future__ import annotations

import multiprocessing
import os
import signal
import time

from fara_drake.runtime.workers import exit_status

FORK = multiprocessing.get_context("fork")


def ended(status: int):
    process = FORK.Process(target=os._exit, args=(status,))
    process.start()
    return process


def test_the_first_status_is_read_and_zero_is_passed_over_only_when_asked():
    clean, failed = ended(0), ended(3)
    assert exit_status([clean, failed], 10.0) == 0  # isolation: a status of 0 is an answer
    assert exit_status([clean, failed], 1.0, skip_zero=True) == 3  # the pool: the culprit
    assert exit_status([clean], 1.0, skip_zero=True) is None


def test_a_killed_process_reads_as_its_signal_and_one_never_started_is_passed_over():
    killed = FORK.Process(target=time.sleep, args=(60,))
    killed.start()
    killed.kill()
    never = FORK.Process(target=time.sleep, args=(60,))  # join() raises AssertionError
    assert exit_status([never, killed], 10.0) == -signal.SIGKILL


def test_a_process_still_running_has_no_status_after_the_timeout():
    running = FORK.Process(target=time.sleep, args=(60,))
    running.start()
    try:
        start = time.perf_counter()
        assert exit_status([running], 0.2) is None
        assert 0.2 <= time.perf_counter() - start < 5.0  # it waited, and only that long
    finally:
        running.kill()
        running.join()
