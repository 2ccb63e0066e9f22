"""Checks made before any work starts: `check_output_dir` finds an output folder that
cannot be written (an existing file, a path under a file, a name too long, no write
permission) or that holds files a run would lose."""

from __future__ import annotations

import os
import tempfile
from pathlib import Path

from ..errors import InputError
from .leftovers import LEFTOVER, LONGEST_SUFFIX


def _nearest_existing(path: Path) -> Path:
    for candidate in (path, *path.parents):
        try:
            candidate.stat()
            return candidate
        except OSError:  # missing, under a file, a name too long: look further up
            continue
    return Path(path.anchor or ".")


def check_output_dir(
    path: str | Path, field: str = "--out", own_files: tuple[str, ...] | None = None
) -> Path:
    """Raises InputError (naming `field`, the path and the rule) if `path` cannot be made a
    folder of results: it is an existing file, lies under a file, a name in it is too long
    for the file system, or its nearest existing folder is not writable (a probe file is
    created and removed there). With `own_files`, an existing folder may hold only those
    names (the folder is replaced as a whole, so nothing else may be lost)."""
    text = str(path)
    show = f"{field} {text if len(text) <= 100 else text[:60] + '...' + text[-20:]!r}"
    # `..` after a folder that does not exist yet: the OS would resolve it only once the
    # folder is made, so read the path as mkdir will, without it.
    path = Path(os.path.abspath(path))
    if path == Path(path.anchor):
        raise InputError(
            f"{show}: is the file system's root; an output must be a folder of its own"
        )
    existing = _nearest_existing(path)
    if existing.exists() and not existing.is_dir():
        where = (
            "is an existing file"
            if existing == path
            else f"lies under {str(existing)!r}, which is a file"
        )
        raise InputError(f"{show}: {where}; an output must be a folder")
    _check_lengths(path, existing, show)
    _probe(existing, show)
    if path.is_dir():
        _probe(path, show)
        if own_files is not None:
            _check_not_working_folder(path, show)
            _check_only_own_files(path, own_files, show)
    return path


def _check_only_own_files(path: Path, own_files: tuple[str, ...], show: str) -> None:
    """A folder replaced as a whole holds nothing but `own_files` (and leftovers)."""
    foreign = sorted(
        p.name for p in path.iterdir() if p.name not in own_files and not LEFTOVER.match(p.name)
    )
    if foreign:
        raise InputError(
            f"{show}: the folder holds files that are not a run's results "
            f"({', '.join(foreign[:3])}); it would be replaced as a whole, "
            f"so choose a new or a run's folder"
        )


def _check_not_working_folder(path: Path, show: str) -> None:
    """A folder replaced as a whole is renamed: never the working folder or one above it."""
    here = Path(os.path.realpath(os.getcwd()))
    if here == Path(os.path.realpath(path)) or Path(os.path.realpath(path)) in here.parents:
        raise InputError(
            f"{show}: is the working folder or holds it; the output folder is "
            f"replaced as a whole, so name a folder inside it"
        )


def _check_lengths(path: Path, existing: Path, show: str) -> None:
    """Every folder still to be made fits the file system's name limit, the last one with
    room for the hidden staging name beside it, and so does the whole path."""
    folder = existing if existing.is_dir() else existing.parent
    try:
        name_max = os.pathconf(folder, "PC_NAME_MAX")
        path_max = os.pathconf(folder, "PC_PATH_MAX")
    except (OSError, ValueError):
        name_max, path_max = 255, 4096
    absolute = path.absolute()
    new_parts = absolute.parts[len(existing.parts) :] if absolute != existing else ()
    for part in new_parts or absolute.parts[-1:]:
        if len(os.fsencode(part)) + LONGEST_SUFFIX > name_max:
            raise InputError(
                f"{show}: a name in it is {len(os.fsencode(part))} bytes long; "
                f"the file system allows {name_max - LONGEST_SUFFIX} for an output"
            )
    if len(os.fsencode(str(absolute))) + 2 * LONGEST_SUFFIX > path_max:
        raise InputError(
            f"{show}: the path is {len(os.fsencode(str(absolute)))} bytes long; "
            f"the file system allows {path_max - 2 * LONGEST_SUFFIX} for an output"
        )


def _probe(folder: Path, show: str) -> None:
    """Creates and removes a file in `folder`; its modification time is put back, so the
    check leaves no trace."""
    try:
        before = os.stat(folder)
        fd, probe = tempfile.mkstemp(dir=folder, prefix=f".probe.tmp-{os.getpid()}-")
        os.close(fd)
        os.unlink(probe)
    except OSError as err:
        raise InputError(
            f"{show}: cannot write in {str(folder)!r} ({err.strerror or type(err).__name__})"
        ) from None
    try:
        os.utime(folder, ns=(before.st_atime_ns, before.st_mtime_ns))
    except OSError:
        pass
