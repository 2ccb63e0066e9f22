"""Writing results safely.

- Files are written atomically: a temporary file beside the target, then a rename; the
  file gets the mode the umask allows (as `open` would), not mkstemp's 0600.
- A run's folder is replaced as a unit (`replace_folder`): its files are written into a
  staging folder beside it, which is then swapped in (an atomic exchange of the two
  folders where the system offers one, else two renames whose every intermediate state
  leaves one whole folder on disk). Leftovers of a writer that was killed (temporary
  files, staging and old folders) are cleaned up by the next write.
- `safe_name` turns any name (a scenario's, a controller's `file.py:factory`, a spec's)
  into one folder name, so no name steers a path outside its output root.
- `check_output_dir` (output/checks.py) finds, before any work starts, an output folder
  that cannot be written; killed writers' leftovers are named in output/leftovers.py.
"""

from __future__ import annotations

import ctypes
import errno
import hashlib
import io
import json
import math
import os
import re
import secrets
import shutil
import tempfile
from pathlib import Path

import numpy as np

from .checks import check_output_dir as check_output_dir  # re-exported, as before
from .leftovers import leftover_name, remove_leftovers, restore_interrupted_swap

RUN_FILES = ("metrics.json", "timeseries.csv", "tracking.png", "recording.html")
MAX_NAME = 80


# ------------------------------------------------------------------------------ names


def safe_name(name: str) -> str:
    """`name` as one folder name: letters, digits and `._+-=` kept, anything else (path
    separators, `..`, spaces, colons) turned into `_`; never hidden, never empty, at most
    MAX_NAME characters (a long name keeps a hash of the whole so names stay distinct)."""
    text = re.sub(r"[^A-Za-z0-9._+=-]+", "_", str(name)).strip("._")
    text = re.sub(r"\.{2,}", ".", text) or "unnamed"
    if len(text) > MAX_NAME:
        digest = hashlib.sha1(str(name).encode()).hexdigest()[:8]
        text = f"{text[: MAX_NAME - 9]}-{digest}"
    return text


def output_path(root: str | Path, *names: str) -> Path:
    """root / safe_name(n1) / safe_name(n2) ...: always inside root."""
    path = Path(root)
    for name in names:
        path = path / safe_name(name)
    return path


# ----------------------------------------------------------------------- permissions


def _umask() -> int:
    try:  # Linux says it without changing it
        for line in Path("/proc/self/status").read_text().splitlines():
            if line.startswith("Umask:"):
                return int(line.split()[1], 8)
    except (OSError, ValueError):
        pass
    mask = os.umask(0o022)
    os.umask(mask)
    return mask


def file_mode() -> int:
    return 0o666 & ~_umask()


def folder_mode() -> int:
    return 0o777 & ~_umask()


# ------------------------------------------------------------------------ atomic files


def atomic_write_bytes(path: str | Path, data: bytes, clean: bool = True) -> Path:
    """Writes `path` atomically (temporary file, then rename). With `clean`, first removes
    the temporary files that killed writers of this path left behind."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    if clean:
        remove_leftovers(path.parent, path.name)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=leftover_name(path, "tmp"))
    try:
        with os.fdopen(fd, "wb") as f:
            os.fchmod(f.fileno(), file_mode())
            f.write(data)
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
    return path


def atomic_write_text(path: str | Path, text: str, clean: bool = True) -> Path:
    return atomic_write_bytes(path, text.encode(), clean)


# ---------------------------------------------------------------------- whole folders


def _exchange(a: Path, b: Path) -> bool:
    """Atomically swaps two existing paths (Linux renameat2 RENAME_EXCHANGE); False where
    the system or the file system has no such call."""
    try:
        libc = ctypes.CDLL(None, use_errno=True)
        renameat2 = libc.renameat2
    except (OSError, AttributeError):
        return False
    at_fdcwd, rename_exchange = -100, 2
    renameat2.argtypes = [
        ctypes.c_int,
        ctypes.c_char_p,
        ctypes.c_int,
        ctypes.c_char_p,
        ctypes.c_uint,
    ]
    if renameat2(at_fdcwd, os.fsencode(a), at_fdcwd, os.fsencode(b), rename_exchange) == 0:
        return True
    code = ctypes.get_errno()
    if code in (errno.EINVAL, errno.ENOSYS, errno.EOPNOTSUPP):
        return False
    raise OSError(code, os.strerror(code), str(b))


def swap_in(stage: Path, target: Path, exchange=_exchange, rename=os.rename) -> None:
    """Puts the finished folder `stage` at `target`, replacing any folder there as a unit.
    At every instant either the old folder or the new one is whole on disk: where the
    folders cannot be exchanged atomically, the old one is first renamed to a hidden name
    (and put back by the next write if this process dies before the second rename)."""
    if not target.exists():
        rename(stage, target)
        return
    if exchange(stage, target):
        shutil.rmtree(stage, ignore_errors=True)  # now holds the old files
        return
    old = target.with_name(leftover_name(target, "old") + secrets.token_hex(4))
    rename(target, old)
    rename(stage, target)
    shutil.rmtree(old, ignore_errors=True)


def staging_folder(target: str | Path) -> Path:
    """A new, empty hidden folder beside `target` in which to build its next version
    (removed by the next writer if this process dies)."""
    target = Path(target)
    target.parent.mkdir(parents=True, exist_ok=True)
    stage = Path(tempfile.mkdtemp(dir=target.parent, prefix=leftover_name(target, "staging")))
    os.chmod(stage, folder_mode())
    return stage


def replace_folder(target: str | Path, files: dict[str, bytes], swap=swap_in) -> Path:
    """Makes `target` a folder holding exactly `files` ({name: bytes}), replacing an older
    one as a unit (see the module docstring)."""
    target = Path(target)
    if target.is_symlink():  # replace the folder the link names; the link stays
        target = Path(os.path.realpath(target))
    target.parent.mkdir(parents=True, exist_ok=True)
    restore_interrupted_swap(target)
    remove_leftovers(target.parent, target.name)
    stage = staging_folder(target)
    try:
        for name, data in files.items():
            with open(stage / name, "wb") as f:
                f.write(data)
            os.chmod(stage / name, file_mode())
        swap(stage, target)
    except BaseException:
        shutil.rmtree(stage, ignore_errors=True)
        raise
    return target


# ------------------------------------------------------------------------ run records


def json_safe(value):
    """NaN and inf become null (JSON has no NaN); numpy scalars become floats."""
    if isinstance(value, dict):
        return {k: json_safe(v) for k, v in value.items()}
    if isinstance(value, (list, tuple, np.ndarray)):
        return [json_safe(v) for v in value]
    if isinstance(value, (bool, np.bool_)):
        return bool(value)
    if isinstance(value, (float, np.floating)):
        return float(value) if math.isfinite(value) else None
    if isinstance(value, np.integer):
        return int(value)
    return value


def metrics_record(trajectory, metrics, extra: dict | None = None) -> dict:
    scenario = trajectory.scenario
    record = {
        "case": scenario.name,
        "controller": trajectory.controller,
        "duration": scenario.duration,
        "control_period": scenario.control_period,
        **metrics.as_dict(),
    }
    record.update(extra or {})
    return json_safe(record)


def timeseries_csv(trajectory) -> str:
    n = trajectory.q.shape[1]
    header = ["t"] + [f"{p}{i + 1}" for p in ("q", "v", "qd", "tau") for i in range(n)]
    columns = [trajectory.t, trajectory.q, trajectory.v, trajectory.q_d, trajectory.tau]
    if getattr(trajectory, "tau_applied", None) is not None:  # actuators changed the command
        header += [f"tau_applied{i + 1}" for i in range(n)]
        columns.append(trajectory.tau_applied)
    table = np.column_stack(columns)
    buffer = io.StringIO()
    np.savetxt(buffer, table, delimiter=",", fmt="%.15g", header=",".join(header), comments="")
    return buffer.getvalue()


def write_run(
    out_dir: str | Path,
    trajectory,
    metrics,
    extra: dict | None = None,
    files: dict[str, bytes] | None = None,
) -> dict:
    """Makes DIR hold metrics.json and timeseries.csv of one run, and `files` ({name:
    bytes}: a figure, a recording), replacing an older run there as a unit; returns the
    metrics record."""
    record = metrics_record(trajectory, metrics, extra)
    replace_folder(
        out_dir,
        {
            "timeseries.csv": timeseries_csv(trajectory).encode(),
            "metrics.json": (json.dumps(record, indent=2) + "\n").encode(),
            **(files or {}),
        },
    )
    return record


def read_timeseries(path: str | Path) -> dict[str, np.ndarray]:
    data = np.genfromtxt(path, delimiter=",", names=True)
    return {name: data[name] for name in data.dtype.names}
