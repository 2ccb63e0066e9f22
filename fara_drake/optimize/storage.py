"""The Optuna storage of `tune` and `calibrate`: which databases are one, and one process
per study at a time.

- `check_storage(url, error)`: a database that already holds tables but not Optuna's
  (`OPTUNA_TABLES`) is someone else's: it is refused, never given Optuna's tables beside
  its own. An SQLite file that is not an SQLite database is refused too. A new file, an
  empty database or an Optuna storage (made by fara-drake or not) is accepted. An empty
  URL and an in-memory SQLite database (`sqlite:///:memory:`, `sqlite:///`) are refused:
  they keep nothing for the next run, so a resume would start again and no claim would
  hold. A new SQLite file must be creatable (its folder exists and takes a file, tried
  with a temporary file removed at once). The check only reads: a refused URL is left
  as it was, and a missing SQLite file is not created.
- `claimed(url, names, error)`: this process holds the studies `names` while the block
  runs. Two processes on one study would interleave their trials (each marks the other's
  running trials as interrupted and queues them again), so a second one is refused in one
  line naming the holder. The claim is a study of its own, `<name>:fara-drake-lock`,
  created atomically by the database's unique study name and deleted when the block ends.
  A claim left by a process that was killed (same host, that process gone) is taken over;
  one held from another host stays until its holder ends, or until
  `optuna delete-study --study-name NAME:fara-drake-lock --storage URL` removes it.
"""

from __future__ import annotations

import contextlib
import os
import socket
import sqlite3
import time
import urllib.parse
from pathlib import Path

from ..errors import InputError

OPTUNA_TABLES = ("studies", "version_info")
LOCK_SUFFIX = ":fara-drake-lock"
SQLITE_HEADER = b"SQLite format 3\x00"


def check_storage(url: str, error=InputError, made_here: bool = False) -> None:
    """Raises `error` for a database that is not an Optuna storage (module docstring), or
    a new SQLite file in a folder that does not exist (unless `made_here`: the default
    file, in the output folder the command makes)."""
    from sqlalchemy.engine import make_url

    from ..runtime.progress import hide_password

    shown = hide_password(url)
    if not str(url).strip():
        raise error(
            f"--storage {url!r}: an empty URL is not a database; give one "
            f"(sqlite:///PATH.db), or leave --storage out for DIR/study.db"
        )
    try:
        parsed = make_url(url)
    except Exception as err:  # SQLAlchemy's ArgumentError: not a URL
        raise error(f"--storage {shown!r}: not a database URL ({_first_line(err)})") from None
    if parsed.get_backend_name() == "sqlite":
        tables = _sqlite_tables(parsed.database, shown, error, made_here)
    else:
        tables = _server_tables(url, shown, error)
    missing = [t for t in OPTUNA_TABLES if t not in tables]
    if tables and missing:
        listed = ", ".join(sorted(tables)[:5]) + (", ..." if len(tables) > 5 else "")
        raise error(
            f"--storage {shown!r}: this database holds {len(tables)} table(s) "
            f"({listed}) and is not an Optuna storage (no {missing[0]!r} table); "
            f"fara-drake does not add its tables to another database: give a new "
            f"file or an Optuna storage"
        )


def _sqlite_tables(database, shown: str, error, made_here: bool = False) -> list[str]:
    if not database or database == ":memory:":
        raise error(
            f"--storage {shown!r}: an in-memory SQLite database keeps nothing after the "
            f"run; a tuning's storage must be a file or a server the next run can reach"
        )
    if database.startswith("file:"):
        return []
    path = Path(database)
    if not path.exists():
        if not made_here:
            _check_creatable(path, shown, error)
        return []
    if not path.is_file():
        raise error(f"--storage {shown!r}: {database} is not a file")
    try:
        with open(path, "rb") as f:
            head = f.read(len(SQLITE_HEADER))
    except OSError as err:
        raise error(f"--storage {shown!r}: {database} cannot be read ({err.strerror})") from None
    if not head:
        return []
    if head != SQLITE_HEADER:
        raise error(
            f"--storage {shown!r}: {database} is not an SQLite database (a file of "
            f"another kind); give a new file or an Optuna storage"
        )
    uri = f"file:{urllib.parse.quote(str(path.resolve()))}?mode=ro"
    try:
        with contextlib.closing(sqlite3.connect(uri, uri=True)) as db:
            rows = db.execute("SELECT name FROM sqlite_master WHERE type = 'table'").fetchall()
    except sqlite3.Error as err:
        raise error(
            f"--storage {shown!r}: {database} cannot be read as SQLite ({_first_line(err)})"
        ) from None
    return [r[0] for r in rows if not r[0].startswith("sqlite_")]


def _check_creatable(path: Path, shown: str, error) -> None:
    """Raises `error` unless SQLite can create `path`: its folder exists and a file can be
    made there (tried with a temporary file, removed at once: /proc, a read-only mount)."""
    import tempfile

    if not path.parent.is_dir():
        raise error(f"--storage {shown!r}: the folder {path.parent} does not exist")
    try:
        with tempfile.NamedTemporaryFile(dir=path.parent, prefix=".fara-drake-probe-"):
            pass
    except OSError as err:
        raise error(
            f"--storage {shown!r}: no file can be made in {path.parent} "
            f"({err.strerror or type(err).__name__})"
        ) from None


def _server_tables(url: str, shown: str, error) -> list[str]:
    from sqlalchemy import create_engine, inspect

    try:
        engine = create_engine(url)
    except ImportError as err:
        raise error(
            f"--storage {shown!r}: {err} (the database's driver, such as "
            f"psycopg2-binary for PostgreSQL)"
        ) from None
    except Exception as err:
        raise error(f"--storage {shown!r}: {type(err).__name__}: {_first_line(err)}") from None
    try:
        return list(inspect(engine).get_table_names())
    except Exception as err:  # SQLAlchemy's OperationalError and kin, in one line
        raise error(f"--storage {shown!r}: {type(err).__name__}: {_first_line(err)}") from None
    finally:
        engine.dispose()


def _first_line(err) -> str:
    text = str(err).strip()
    return (text.splitlines()[0] if text else type(err).__name__)[:300]


@contextlib.contextmanager
def claimed(url: str, names, error=InputError):
    """Holds the studies `names` of storage `url` while the block runs (module docstring);
    raises `error` if another process holds one."""
    import optuna

    storage = rdb_storage(url)
    held = []
    try:
        for name in names:
            _claim(storage, url, name + LOCK_SUFFIX, error)
            held.append(name + LOCK_SUFFIX)
        yield
    finally:
        for lock in held:
            with contextlib.suppress(Exception):
                optuna.delete_study(study_name=lock, storage=storage)


def rdb_storage(url: str, attempts: int = 5):
    """Optuna's RDBStorage of `url`. A new SQLite file whose schema another process is
    creating at the same moment fails with an IntegrityError or a locked database: wait and
    open again (the other process's schema is then complete)."""
    import optuna
    from sqlalchemy.exc import IntegrityError, OperationalError

    for attempt in range(attempts):
        try:
            return optuna.storages.RDBStorage(url)
        except (IntegrityError, OperationalError):
            if attempt == attempts - 1:
                raise
            time.sleep(0.5 * (attempt + 1))


def _claim(storage, url: str, lock: str, error) -> None:
    import optuna

    from ..runtime.progress import hide_password

    me = holder_of(os.getpid())
    for attempt in range(2):
        try:
            study = optuna.create_study(storage=storage, study_name=lock)
            study.set_user_attr("holder", me)
            return
        except optuna.exceptions.DuplicatedStudyError:
            held = optuna.load_study(study_name=lock, storage=storage).user_attrs.get("holder")
            if attempt == 0 and is_gone(held):
                optuna.delete_study(study_name=lock, storage=storage)
                continue
            who = (
                f"pid {held.get('pid')} on {held.get('host')}"
                if isinstance(held, dict)
                else "a process starting now"
            )
            name = lock[: -len(LOCK_SUFFIX)]
            raise error(
                f"study {name!r} in {hide_password(url)} is in use by another "
                f"fara-drake process ({who}); two processes on one study would mix "
                f"their trials: wait for it to end, or use another --out, --storage "
                f"or name"
            ) from None


def holder_of(pid: int) -> dict:
    """Who holds a claim: host, pid and the process's start time (against a reused pid)."""
    return {"host": socket.gethostname(), "pid": pid, "started": _started(pid)}


def is_gone(holder) -> bool:
    """Whether the process that made a claim has ended (only known on this host)."""
    if not isinstance(holder, dict) or holder.get("host") != socket.gethostname():
        return False
    pid = holder.get("pid")
    if not isinstance(pid, int) or pid <= 0:
        return False
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return True
    except PermissionError:
        pass
    return _started(pid) != holder.get("started")


def _started(pid: int):
    """The process's start time in clock ticks since boot (Linux), else None."""
    try:
        text = Path(f"/proc/{pid}/stat").read_text()
    except OSError:
        return None
    return int(text.rsplit(")", 1)[1].split()[19])
