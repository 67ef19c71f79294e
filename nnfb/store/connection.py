"""Opening the library's SQLite file (WAL, busy timeout, foreign keys), its write transactions, and one clear line
for every way the file itself can be unusable (not a database, read-only, damaged, disk full)."""

from __future__ import annotations

import os
import sqlite3
import threading
import time
from collections.abc import Iterator, Sequence
from contextlib import contextmanager
from pathlib import Path
from typing import Any

from nnfb.errors import InputError
from nnfb.store.location import DB_ENV
from nnfb.text import quote

BUSY_TIMEOUT_MS = 30_000


def file_error(err: sqlite3.Error, path: Path) -> InputError | None:
    """The one-line :class:`InputError` for an SQLite error caused by the file (``None`` for any other error)."""
    where = quote(str(path))
    name = getattr(err, "sqlite_errorname", "") or ""
    if name == "SQLITE_NOTADB" or "file is not a database" in str(err):
        return InputError(
            f"{where} is not an SQLite database ({err}); give the path of an nnfb session "
            "library, or a new file name to create one."
        )
    if name.startswith("SQLITE_CORRUPT") or "malformed" in str(err):
        return InputError(
            f"The session library {where} is damaged (a corrupt page: {err}); restore it from a "
            "backup, or rescue what is readable with 'sqlite3 FILE .recover'."
        )
    if name.startswith(("SQLITE_READONLY", "SQLITE_CANTOPEN")) or "readonly" in str(err):
        return InputError(
            f"The session library {where} is read-only: it and its folder must be writable (SQLite "
            f"keeps {quote(path.name + '-wal')} and {quote(path.name + '-shm')} next to it); make "
            f"them writable, or copy the file to a writable folder and give that with --db or "
            f"{DB_ENV}."
        )
    if name == "SQLITE_FULL":
        return InputError(f"The disk holding the session library {where} is full; free some space and try again.")
    if name.startswith("SQLITE_IOERR"):
        return InputError(
            f"The session library {where} cannot be read or written ({err}); check the disk and try again."
        )
    return None


def open_connection(path: Path) -> sqlite3.Connection:
    """A new connection to ``path`` in autocommit mode (every transaction is an explicit :func:`transaction`)."""
    where = quote(str(path))
    if path.is_dir():
        raise InputError(
            f"The session library {where} is a folder; give a database file path such as "
            f"{quote(str(path / 'sessions.db'))}."
        )
    if path.exists() and not path.is_file():
        raise InputError(f"The session library {where} is not a regular file; give a database file path.")
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
    except OSError as err:
        raise InputError(
            f"Cannot create the folder of the session library {where} ({err.strerror or err}); "
            f"choose another --db or set {DB_ENV}."
        ) from err
    if not path.exists() and not os.access(path.parent, os.W_OK):
        raise InputError(
            f"Cannot create the session library {where}: its folder is read-only; choose another --db or set {DB_ENV}."
        )
    try:
        conn = sqlite3.connect(path, timeout=BUSY_TIMEOUT_MS / 1000, isolation_level=None)
    except sqlite3.Error as err:
        raise file_error(err, path) or InputError(
            f"Cannot open the session library {where}: {err}; choose another --db or set {DB_ENV}."
        ) from err
    try:
        conn.execute(f"PRAGMA busy_timeout = {BUSY_TIMEOUT_MS}")
        conn.execute("PRAGMA foreign_keys = ON")
        _enable_wal(conn)
        conn.execute("PRAGMA synchronous = NORMAL")  # safe with WAL: a power cut loses at most the last commit
    except sqlite3.Error as err:
        conn.close()
        raise file_error(err, path) or InputError(
            f"{where} is not an SQLite database ({err}); give the path of an nnfb session library, or a new "
            "file name to create one."
        ) from err
    return conn


# Files already found intact, by (path, size and mtime of the file and of its WAL): checked again once changed.
_INTACT: set[tuple[object, ...]] = set()
_INTACT_LOCK = threading.Lock()


def _state(path: Path) -> tuple[object, ...]:
    def stat(p: Path) -> tuple[int, int] | None:
        try:
            s = p.stat()
        except OSError:
            return None
        return (s.st_size, s.st_mtime_ns)

    return (str(path.resolve()), stat(path), stat(path.with_name(path.name + "-wal")))


def check_intact(conn: sqlite3.Connection, path: Path) -> None:
    """:class:`InputError` if SQLite's ``quick_check`` finds a damaged page (done once per state of the file)."""
    key = _state(path)
    with _INTACT_LOCK:
        if key in _INTACT:
            return
    try:
        problems = [row[0] for row in conn.execute("PRAGMA quick_check(3)")]
    except sqlite3.Error as err:
        raise file_error(err, path) or InputError(f"Cannot check {quote(str(path))}: {err}.") from err
    if problems != ["ok"]:
        raise InputError(
            f"The session library {quote(str(path))} is damaged ({'; '.join(problems)[:200]}); "
            "restore it from a backup, or rescue what is readable with 'sqlite3 FILE .recover'."
        )
    with _INTACT_LOCK:
        if len(_INTACT) > 10_000:  # one entry per state of a file: forget old states now and then
            _INTACT.clear()
        _INTACT.add(key)


@contextmanager
def transaction(conn: sqlite3.Connection, path: Path) -> Iterator[sqlite3.Connection]:
    """One write transaction (``BEGIN IMMEDIATE``): committed if the block succeeds, rolled back if it raises."""
    try:
        conn.execute("BEGIN IMMEDIATE")
    except sqlite3.OperationalError as err:
        if file_error(err, path) is not None:
            raise
        raise InputError(
            f"The session library {quote(str(path))} stayed locked by another writer for "
            f"{BUSY_TIMEOUT_MS // 1000} s ({err}); try again."
        ) from err
    try:
        yield conn
    except BaseException:
        if conn.in_transaction:
            conn.execute("ROLLBACK")
        raise
    conn.execute("COMMIT")


def first_column(conn: sqlite3.Connection, sql: str, params: Sequence[Any] = ()) -> list[Any]:
    """The first column of every row ``sql`` selects, in its order: the ids, codes or fingerprints a query
    lists."""
    return [row[0] for row in conn.execute(sql, params)]


def named_rows(conn: sqlite3.Connection, sql: str, params: Sequence[Any] = ()) -> list[dict[str, Any]]:
    """Every row ``sql`` selects as a dict from column name to value, in its order: a record's fields, when the
    query names each column after its field (``s.session_code AS session``)."""
    cursor = conn.execute(sql, params)
    names = [column[0] for column in cursor.description]
    return [dict(zip(names, row, strict=True)) for row in cursor.fetchall()]


def inserted_id(cursor: sqlite3.Cursor) -> int:
    """The row id the ``INSERT`` just run on ``cursor`` gave its new row."""
    if cursor.lastrowid is None:  # sqlite3 sets it after every INSERT; None would be a bug here
        raise RuntimeError("sqlite3 reported no row id after an INSERT")
    return int(cursor.lastrowid)


def _enable_wal(conn: sqlite3.Connection) -> None:
    """Switch the file to write-ahead logging, waiting out other connections that hold it.

    SQLite answers a journal-mode change on a file another process is creating or writing with "database is
    locked" at once, without calling the busy handler, so ``busy_timeout`` alone does not cover it.
    """
    deadline = time.monotonic() + BUSY_TIMEOUT_MS / 1000
    while True:
        try:
            if conn.execute("PRAGMA journal_mode").fetchone()[0].lower() != "wal":
                conn.execute("PRAGMA journal_mode = WAL")
            return
        except sqlite3.OperationalError as err:
            busy = "locked" in str(err) or "busy" in str(err)
            if not busy or time.monotonic() > deadline:
                raise
            time.sleep(0.02)
