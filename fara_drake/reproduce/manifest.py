"""What an earlier `reproduce` made in its output folder, file by file.

The manifest (MANIFEST, a JSON file in the folder) lists the top-level names reproduce made
(`items`: REPORT.md, runs/, figures/, ...) and every file inside them (`files`, paths
relative to the folder). Each of those folders is replaced as a unit, so a file in one of
them that is not listed (a user's note in tables/, a figure of their own in figures/)
would be lost: `foreign_files` finds them, and reproduce refuses such a folder before any
work. A manifest of an older reproduce lists no files: every file in its folders then
counts as unlisted.
"""

from __future__ import annotations

import json
import os
from pathlib import Path

MANIFEST = ".fara-drake-reproduce.json"


def read(out_dir: Path) -> dict:
    try:
        data = json.loads((Path(out_dir) / MANIFEST).read_text())
    except (OSError, ValueError, UnicodeDecodeError):
        return {}
    return data if isinstance(data, dict) else {}


def _strings(value) -> set:
    return {x for x in value if isinstance(x, str)} if isinstance(value, list) else set()


def made_items(out_dir: Path) -> set:
    """The top-level names in out_dir that an earlier reproduce made."""
    return _strings(read(out_dir).get("items"))


def files_under(folder: Path, root: Path) -> list[str]:
    """Every file (and symlink) below `folder`, as a path relative to `root`."""
    found = []
    for here, dirs, files in os.walk(folder):
        dirs.sort()
        for name in sorted(files) + [d for d in dirs if os.path.islink(os.path.join(here, d))]:
            found.append(Path(os.path.relpath(os.path.join(here, name), root)).as_posix())
    return found


def foreign_files(out_dir: Path, items) -> list[str]:
    """The files inside reproduce's folders `items` of out_dir that its manifest does not
    list (they would be replaced along with the folder)."""
    listed = _strings(read(out_dir).get("files"))
    foreign = []
    for name in sorted(items):
        if (out_dir / name).is_dir() and not (out_dir / name).is_symlink():
            foreign += [f for f in files_under(out_dir / name, out_dir) if f not in listed]
    return foreign


def contents(out_dir: Path, stage: Path, items) -> dict:
    """The manifest after the staged `items` replace their namesakes in out_dir."""
    old = read(out_dir)
    new_items = _strings(old.get("items")) | set(items)
    kept = {f for f in _strings(old.get("files")) if f.split("/")[0] not in set(items)}
    for name in items:
        if (stage / name).is_dir():
            kept |= set(files_under(stage / name, stage))
    return {"items": sorted(new_items), "files": sorted(kept)}
