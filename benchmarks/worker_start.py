"""What a pool worker costs to start, with and without the fork server's preload
(fara_drake/cli/main.preload_workers): a process that runs threads (as the test suite's
workers and a Meshcat session do) starts its workers from the fork server; each start is
timed here through `call_isolated` of a trivial call, in a fresh process per mode.

    .venv/bin/python benchmarks/worker_start.py [--calls 10]

Prints the mean wall time per call of each mode and their ratio (one run, same machine
state)."""

from __future__ import annotations

import argparse
import subprocess
import sys

PROBE = """
import os, sys, threading, time
from fara_drake.cli.main import preload_workers
from fara_drake.sim.isolation import call_isolated
if __name__ == "__main__":
    if sys.argv[1] == "preload":
        preload_workers()
    threading.Thread(target=time.sleep, args=(600,), daemon=True).start()
    call_isolated(os.getpid)  # the fork server's own start is not a worker's
    start = time.perf_counter()
    for _ in range(int(sys.argv[2])):
        call_isolated(os.getpid)
    print((time.perf_counter() - start) / int(sys.argv[2]))
"""


def per_call(mode: str, calls: int) -> float:
    done = subprocess.run(
        [sys.executable, "-c", PROBE, mode, str(calls)], capture_output=True, text=True
    )
    if done.returncode != 0:
        raise SystemExit(done.stderr)
    return float(done.stdout.split()[-1])


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--calls", type=int, default=10)
    calls = parser.parse_args().calls
    plain, preloaded = per_call("plain", calls), per_call("preload", calls)
    print("| fork server | wall per worker start and call |")
    print("|---|---|")
    print(f"| plain | {plain * 1e3:.0f} ms |")
    print(f"| preloaded | {preloaded * 1e3:.0f} ms |")
    print(f"ratio plain / preloaded: {plain / preloaded:.1f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
