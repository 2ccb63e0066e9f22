"""Which output folders fara-drake made, so it never writes into one it did not.

`sweep`, `study`, `tune` and `calibrate` add files to their output folder over several
invocations (a resumed sweep, a tuning continued to more trials), so unlike a run's folder
it is not replaced as a whole. Each marks the folder it makes with MARKER, naming the
command; `check_owned` then refuses, before any work, an existing folder that holds
anything and carries no marker of that command: a user's own folder, or another command's.

A folder made by an older fara-drake, before the marker, is recognised by what only that
command leaves: a sweep's (or study's) `points/*.json` rows, a tuning's or calibration's
`study.db`.
"""

from __future__ import annotations

import json
import os
from pathlib import Path

from ..errors import InputError
from .leftovers import LEFTOVER
from .results import atomic_write_text

MARKER = ".fara-drake.json"
COMMANDS = ("sweep", "study", "tune", "calibrate")


def marker_command(folder: str | Path) -> str | None:
    """The command named by `folder`'s marker, or None (no marker, or unreadable)."""
    try:
        data = json.loads((Path(folder) / MARKER).read_text(encoding="utf-8"))
    except (OSError, ValueError, UnicodeDecodeError):
        return None
    command = data.get("command") if isinstance(data, dict) else None
    return command if command in COMMANDS else None


def _contents(folder: Path) -> list[str]:
    try:
        names = os.listdir(folder)
    except (FileNotFoundError, NotADirectoryError):
        return []
    return sorted(n for n in names if n != MARKER and not LEFTOVER.match(n))


def _legacy(folder: Path, command: str) -> bool:
    """Made by this command before folders were marked (see the module docstring)."""
    if command in ("sweep", "study"):
        for path in sorted((folder / "points").glob("*.json"))[:1]:
            try:
                row = json.loads(path.read_text(encoding="utf-8"))
            except (OSError, ValueError, UnicodeDecodeError):
                return False
            return isinstance(row, dict) and {"id", "status", "method"} <= set(row)
        return False
    return (folder / "study.db").is_file()


def check_owned(folder: str | Path, command: str, field: str = "--out") -> None:
    """Raises InputError naming `field` if `folder` exists, holds anything, and was not
    made by `command` (module docstring)."""
    folder = Path(folder)
    contents = _contents(folder)
    if not contents:
        return
    made_by = marker_command(folder)
    if made_by == command or (made_by is None and _legacy(folder, command)):
        return
    shown = str(folder) if len(str(folder)) <= 100 else str(folder)[:60] + "..."
    what = (
        f"was made by `fara-drake {made_by}`"
        if made_by
        else f"was not made by `fara-drake {command}`"
    )
    raise InputError(
        f"{field} {shown!r}: the folder {what} (it holds "
        f"{', '.join(contents[:3])}{', ...' if len(contents) > 3 else ''}), and "
        f"{command} writes only into a new folder or one of its own; choose "
        f"another --out"
    )


def claim(folder: str | Path, command: str) -> Path:
    """Makes `folder` (and its parents) and marks it as `command`'s, unless it carries a
    marker already (a sweep inside a study's folder keeps the study's)."""
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    if marker_command(folder) is None:
        atomic_write_text(folder / MARKER, json.dumps({"command": command}) + "\n")
    return folder
