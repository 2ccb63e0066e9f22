"""The leftovers of writers that were killed: temporary files, staging and old folders
beside their target, named `.<target>.<kind>-<pid>-<random>` so a later writer can tell a
dead writer's (removed) from a live one's (left alone)."""

from __future__ import annotations

import os
import re
import shutil
from pathlib import Path

LEFTOVER = re.compile(r"^\.(?P<target>.+)\.(?P<kind>tmp|staging|old)-(?P<pid>\d+)-[^.]+$")
# The longest suffix a leftover adds to its target's name, and one separator.
LONGEST_SUFFIX = len(".staging-4194304-abcdefgh") + 1


def pid_alive(pid: int) -> bool:
    if pid == os.getpid():
        return True
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    return True


def remove_leftovers(folder: str | Path, target: str | None = None) -> list[Path]:
    """Removes the temporary files and staging or old folders that writers which are no
    longer running left in `folder` (only those of `target` if given); returns them."""
    folder = Path(folder)
    removed = []
    try:
        entries = list(os.scandir(folder))
    except (FileNotFoundError, NotADirectoryError):
        return removed
    for entry in entries:
        match = LEFTOVER.match(entry.name)
        if not match or (target is not None and match["target"] != target):
            continue
        if pid_alive(int(match["pid"])):
            continue
        path = Path(entry.path)
        if entry.is_dir(follow_symlinks=False):
            shutil.rmtree(path, ignore_errors=True)
        else:
            path.unlink(missing_ok=True)
        removed.append(path)
    return removed


def restore_interrupted_swap(target: Path) -> None:
    """A writer killed between the two renames of a swap left the old folder under its
    hidden name and no target: put the old folder back, so the target is whole again."""
    if target.exists() or not target.parent.is_dir():
        return
    olds = []
    for entry in os.scandir(target.parent):
        match = LEFTOVER.match(entry.name)
        if (
            match
            and match["target"] == target.name
            and match["kind"] == "old"
            and entry.is_dir()
            and not pid_alive(int(match["pid"]))
        ):
            olds.append((entry.stat().st_mtime_ns, entry.path))
    if olds:
        os.rename(max(olds)[1], target)  # the newest old folder


def leftover_name(target: Path, kind: str) -> str:
    return f".{target.name}.{kind}-{os.getpid()}-"
