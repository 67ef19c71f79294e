"""What every part of the :class:`~nnfb.store.SessionStore` shares: the file, its connections and write
transactions, the clock, the retention period, the audit writer and the access check on one session."""

from __future__ import annotations

import json
import numbers
import os
import sqlite3
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from datetime import UTC, datetime, timedelta
from typing import Any

from nnfb.errors import InputError
from nnfb.store.access import Actor, session_filter, who
from nnfb.store.connection import check_intact, file_error, open_connection, transaction
from nnfb.store.location import resolve_db_path, retention_days
from nnfb.store.migrations import migrate
from nnfb.store.records import StoredSession
from nnfb.store.rows import select_sessions
from nnfb.text import quote


class StoreBase:
    """The library file ``path`` (see :func:`~nnfb.store.resolve_db_path`); created on first use.

    ``retention_days``: how long a deleted session stays restorable (default ``$NNFB_RETENTION_DAYS``, else 30).
    ``clock``: returns the current time as an aware ``datetime`` (default: now in UTC); tests move it forward.
    """

    def __init__(
        self,
        path: str | os.PathLike[str] | None = None,
        *,
        retention_days: int | None = None,
        clock: Callable[[], datetime] | None = None,
    ) -> None:
        self.path = resolve_db_path(path)
        self.retention_days = retention_days
        self.clock = clock
        self._ready = False

    def __repr__(self) -> str:
        return f"{type(self).__name__}({str(self.path)!r})"

    # -- time -------------------------------------------------------------------------------------------------

    @property
    def retention(self) -> timedelta:
        """The retention period of deleted sessions."""
        days = retention_days() if self.retention_days is None else self.retention_days
        if isinstance(days, bool) or not isinstance(days, int) or not 0 <= days <= 36_500:
            raise InputError(f"retention_days={days!r} is not a whole number of days from 0 to 36500.")
        return timedelta(days=days)

    def _time(self) -> datetime:
        return (self.clock or (lambda: datetime.now(UTC)))().astimezone(UTC)

    def _now(self) -> str:
        return self._time().isoformat(timespec="milliseconds")

    def _expired_before(self) -> str:
        """Sessions deleted before this time are past the retention period."""
        return (self._time() - self.retention).isoformat(timespec="milliseconds")

    # -- connections ------------------------------------------------------------------------------------------

    @contextmanager
    def _connect(self) -> Iterator[sqlite3.Connection]:
        conn = open_connection(self.path)
        try:
            if not self._ready:
                migrate(conn, self.path)
                check_intact(conn, self.path)
                self._ready = True
            yield conn
        except sqlite3.Error as err:
            converted = file_error(err, self.path)
            if converted is None:
                raise
            raise converted from err
        finally:
            conn.close()

    @contextmanager
    def _write(self) -> Iterator[sqlite3.Connection]:
        """One write transaction: committed if the block succeeds, rolled back (nothing stored) if it raises."""
        with self._connect() as conn, transaction(conn, self.path):
            yield conn

    def schema_version(self) -> int:
        """The file's schema version (:data:`~nnfb.store.SCHEMA_VERSION` once opened by this nnfb)."""
        with self._connect() as conn:
            return int(conn.execute("PRAGMA user_version").fetchone()[0])

    # -- shared steps -----------------------------------------------------------------------------------------

    def _audit(
        self,
        conn: sqlite3.Connection,
        actor: Actor | None,
        action: str,
        obj: str | None,
        detail: dict[str, Any] | None = None,
        *,
        educator: str | None = None,
    ) -> None:
        """One audit row, inside the caller's transaction (so it exists exactly when the change does)."""
        conn.execute(
            "INSERT INTO audit (at, educator, action, object, detail_json) VALUES (?, ?, ?, ?, ?)",
            (
                self._now(),
                educator if educator is not None else who(actor),
                action,
                obj,
                json.dumps(detail or {}, sort_keys=True, allow_nan=False),
            ),
        )

    def _session(
        self, conn: sqlite3.Connection, session_id: int, actor: Actor | None, *, deleted: bool = False
    ) -> StoredSession:
        """The session ``session_id`` if ``actor`` may see it (live, or in the bin with ``deleted=True``);
        otherwise the same "no stored session" error as for an id that does not exist."""
        where, params = session_filter(actor)
        state = "s.deleted_at IS NOT NULL" if deleted else "s.deleted_at IS NULL"
        found = select_sessions(conn, f"WHERE s.id = ? AND {state} AND {where}", [_session_id(session_id), *params])
        if not found:
            kind = "deleted session" if deleted else "stored session"
            hint = (
                "'python -m nnfb sessions list --deleted' shows the deleted ones"
                if deleted
                else "'python -m nnfb sessions list' shows the stored ones"
            )
            raise InputError(f"There is no {kind} {session_id} in {quote(str(self.path))}; {hint}.")
        return found[0]


def _session_id(value: object) -> int:
    """A session id as SQLite takes it (numpy integers too, e.g. from a dataframe selection)."""
    number: int | None = None
    if isinstance(value, numbers.Integral) and not isinstance(value, bool):
        number = int(value)
    elif isinstance(value, str) and value.strip().lstrip("-").isdigit():
        number = int(value)
    if number is None or not -(2**63) <= number < 2**63:
        raise InputError(f"Session id {quote(value)} is not a whole number; give the id 'sessions list' shows.")
    return number
