"""Progress of a long command with an ETA: a tqdm bar on a terminal, plain lines otherwise
(logs and CI). Used by the command line only."""

from __future__ import annotations

import re
import sys
import time

from tqdm import tqdm


class Progress:
    """`update(message)` after each finished item; `write(message)` for anything else."""

    def __init__(self, total: int, desc: str = "", initial: int = 0, stream=None, start=None):
        self.stream = stream or sys.stdout
        self.total, self.done, self.initial = total, initial, initial
        self.start = start if start is not None else time.perf_counter()
        self.bar = None
        if self.stream.isatty():
            self.bar = tqdm(
                total=total,
                initial=initial,
                desc=desc,
                file=self.stream,
                dynamic_ncols=True,
                smoothing=0.1,
            )
            self.bar.start_t -= time.perf_counter() - self.start  # the command's own start

    def update(self, message: str = "", done: int | None = None) -> None:
        step = (done - self.done) if done is not None else 1
        self.done += step
        if self.bar is not None:
            self.bar.set_postfix_str(message, refresh=False)
            self.bar.update(step)
            return
        print(f"[{self.done}/{self.total}] {message} ({self.eta()})", file=self.stream, flush=True)

    def eta(self) -> str:
        elapsed = time.perf_counter() - self.start
        ran = self.done - self.initial
        left = (self.total - self.done) * elapsed / ran if ran > 0 else float("nan")
        eta = tqdm.format_interval(left) if left == left else "?"
        return f"{tqdm.format_interval(elapsed)} elapsed, ETA {eta}"

    def write(self, message: str) -> None:
        if self.bar is not None:
            self.bar.write(message, file=self.stream)
        else:
            print(message, file=self.stream, flush=True)

    def close(self) -> None:
        if self.bar is not None:
            self.bar.close()


COUNT = re.compile(r"^\s*\[(\d+)/(\d+)\]\s*")


class MessageProgress:
    """A `progress(message)` callback for commands that report "[k/N] ..." lines (sweep,
    study, reproduce): those drive a Progress with an ETA, other lines pass through."""

    def __init__(self, stream=None):
        self.stream = stream or sys.stdout
        self.progress = None
        self.start = time.perf_counter()  # items often finish in bursts: time from here

    def __call__(self, message: str) -> None:
        match = COUNT.match(message)
        if not match:
            (self.progress.write if self.progress else self._print)(message)
            return
        done, total = int(match.group(1)), int(match.group(2))
        if self.progress is None or self.progress.total != total or done <= self.progress.done:
            self.close()
            self.progress = Progress(total, initial=done - 1, stream=self.stream, start=self.start)
        self.progress.update(message[match.end() :], done=done)
        if done >= total:
            self.close()

    def _print(self, message: str) -> None:
        print(message, file=self.stream, flush=True)

    def close(self) -> None:
        if self.progress is not None:
            self.progress.close()
            self.progress = None


class StudyProgress:
    """A `progress(event)` callback for an Optuna run (tune, calibrate): a "start" event
    opens a Progress and writes `header(event)` with the storage and the Dask scheduler,
    a "trial" event advances it with `describe(event)`, a "phase" event closes it and
    prints its message, a "point" event prints its message (a step of a phase)."""

    def __init__(self, desc: str, header, describe, stream=None, scheduler=None):
        self.desc, self.header, self.describe = desc, header, describe
        self.stream, self.scheduler = stream, scheduler
        self.bar = None

    def __call__(self, event: dict) -> None:
        if event["kind"] == "start":
            self.bar = Progress(event["total"], self.desc, event["done"], self.stream)
            self.bar.write(
                f"{self.header(event)}; storage {hide_password(event['storage'])}"
                + (f"; workers on {self.scheduler}" if self.scheduler else "")
            )
        elif event["kind"] == "trial":
            self.bar.update(self.describe(event), done=event["done"])
        elif event["kind"] == "point":  # a step of a phase
            print(f"  {event['message']}", file=self.stream or sys.stdout, flush=True)
        else:
            self.close()
            print(event["message"] + " ...", file=self.stream or sys.stdout, flush=True)

    def close(self) -> None:
        if self.bar is not None:
            self.bar.close()


def hide_password(url: str) -> str:
    """A storage URL fit to print: a database password becomes ***."""
    from sqlalchemy.engine import make_url

    try:
        parsed = make_url(url)
    except Exception:  # not a URL SQLAlchemy parses: the error says so
        return url
    return parsed.render_as_string(hide_password=True) if parsed.password else url
