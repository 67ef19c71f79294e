"""Deleting (recoverably), restoring, purging, and erasing a trainee completely.

* :meth:`~LifecyclePart.delete_session` moves a session to the bin (``deleted_at``/``deleted_by``): it disappears
  from every listing, and :meth:`~LifecyclePart.restore_session` brings it back within the retention period
  (default 30 days, ``$NNFB_RETENTION_DAYS``).
* :meth:`~LifecyclePart.purge_expired` removes, for good, the deleted sessions past the retention period (with
  their strokes, feedback runs and decisions); an administrator may purge given deleted sessions at once with
  :meth:`~LifecyclePart.purge_sessions`. The dashboard calls :meth:`purge_expired` when it starts; a centre can
  also run ``python -m nnfb sessions purge --all-expired`` daily.
* :meth:`~LifecyclePart.erase_trainee` (administrators only) removes everything stored about one trainee:
  every session of theirs, of every owner, deleted or not (hard delete, with runs and decisions); their strokes in
  stored training tables (each such table is rewritten without them, under its new fingerprint, keeping its name
  and owner; a table left empty is removed; an educator who could use the old table only because they had stored
  the same content too must store the new table again); every stored model trained on one of those tables or
  whose metadata lists the trainee among its training participants (it was learned from their data). Sessions
  reviewed with such a model keep its hash, which no longer resolves: :meth:`SessionStore.session_model` then
  reports the model as gone, with what to do. Audit rows keep no trace of the trainee: their code and the file
  names of their imports are replaced by ``[erased]``, as is their code where an educator's note on another
  trainee's stroke mentions it; one ``erase_trainee`` row records the counts only.
"""

from __future__ import annotations

import json
import sqlite3
from collections.abc import Sequence
from datetime import datetime

import numpy as np

from nnfb.errors import InputError
from nnfb.store.access import Actor, require_admin, session_filter, visible_sessions_column, who
from nnfb.store.audit import ERASED, redact_audit, trainee_pattern
from nnfb.store.base import StoreBase
from nnfb.store.connection import first_column
from nnfb.store.records import ErasureReport, StoredSession
from nnfb.store.rows import select_sessions
from nnfb.store.tables import decode_table, delete_table, insert_table
from nnfb.text import quote


def _marks(values: Sequence[object]) -> str:
    return ",".join("?" * len(values))


class LifecyclePart(StoreBase):
    """Delete, restore, purge and erase (see :class:`SessionStore`)."""

    def delete_session(self, session_id: int, *, actor: Actor | None = None) -> StoredSession:
        """Move a session to the bin (hidden everywhere, restorable within the retention period); returns it."""
        with self._write() as conn:
            info = self._session(conn, session_id, actor)
            conn.execute(
                "UPDATE sessions SET deleted_at = ?, deleted_by = ? WHERE id = ?", (self._now(), who(actor), info.id)
            )
            self._audit(
                conn,
                actor,
                "delete",
                f"session:{info.id}",
                {"session": info.session, "trainee": info.trainee, "strokes": info.n_strokes},
            )
            return self._session(conn, info.id, actor, deleted=True)

    def deleted_sessions(self, *, actor: Actor | None = None) -> list[StoredSession]:
        """The sessions in the bin that ``actor`` may see, most recently deleted first."""
        where, params = session_filter(actor)
        with self._connect() as conn:
            found = select_sessions(conn, f"WHERE s.deleted_at IS NOT NULL AND {where}", params)
        return sorted(found, key=lambda s: (s.deleted_at or "", s.id), reverse=True)

    def purge_date(self, session: StoredSession) -> str | None:
        """When a deleted session is due to be purged (ISO time, UTC), or ``None`` for a live one."""
        if session.deleted_at is None:
            return None
        return (datetime.fromisoformat(session.deleted_at) + self.retention).isoformat(timespec="milliseconds")

    def restore_session(self, session_id: int, *, actor: Actor | None = None) -> StoredSession:
        """Bring a deleted session back, within the retention period; returns it.

        Refused when the owner has imported the same strokes again since (that session holds them now).
        """
        with self._write() as conn:
            info = self._session(conn, session_id, actor, deleted=True)
            if (info.deleted_at or "") < self._expired_before():
                raise InputError(
                    f"Session {info.id} was deleted on {(info.deleted_at or '')[:10]}, more than "
                    f"{self.retention.days} days ago; it is past the retention period and can no "
                    "longer be restored."
                )
            twin = conn.execute(
                "SELECT id FROM sessions WHERE owner IS ? AND fingerprint = ? AND deleted_at IS NULL",
                (info.owner, info.fingerprint),
            ).fetchone()
            if twin is not None:
                raise InputError(
                    f"Session {info.id} is not restored: session {twin[0]} holds the same strokes "
                    "(imported again since); use that one."
                )
            conn.execute("UPDATE sessions SET deleted_at = NULL, deleted_by = NULL WHERE id = ?", (info.id,))
            self._audit(
                conn, actor, "restore", f"session:{info.id}", {"session": info.session, "trainee": info.trainee}
            )
            return self._session(conn, info.id, actor)

    def purge_expired(self, *, actor: Actor | None = None) -> list[int]:
        """Remove for good the deleted sessions past the retention period that ``actor`` may see (all of them
        for the local install and administrators); returns their ids."""
        with self._write() as conn:
            ids = sorted(
                visible_sessions_column(
                    conn,
                    actor,
                    "SELECT s.id FROM sessions s",
                    "s.deleted_at IS NOT NULL AND s.deleted_at < ?",
                    [self._expired_before()],
                )
            )
            self._purge(conn, ids, actor, "past the retention period")
        return ids

    def purge_sessions(self, session_ids: Sequence[int], *, actor: Actor | None = None) -> list[int]:
        """Administrators: remove deleted sessions for good now, before the retention period ends."""
        require_admin(actor, "purge deleted sessions before the retention period ends")
        with self._write() as conn:
            ids = sorted({self._session(conn, sid, actor, deleted=True).id for sid in session_ids})
            self._purge(conn, ids, actor, "on demand")
        return ids

    def _purge(self, conn: sqlite3.Connection, ids: list[int], actor: Actor | None, reason: str) -> None:
        """Remove the sessions ``ids`` for good and audit it, with ``reason`` (nothing when there are none)."""
        if ids:
            self._hard_delete(conn, ids)
            self._audit(
                conn, actor, "purge", "sessions:" + ",".join(map(str, ids)), {"sessions": ids, "reason": reason}
            )

    def _hard_delete(self, conn: sqlite3.Connection, ids: Sequence[int]) -> None:
        """Delete sessions with their strokes, runs and decisions (foreign keys cascade), and orphan trainees."""
        for start in range(0, len(ids), 500):
            chunk = list(ids[start : start + 500])
            conn.execute(f"DELETE FROM sessions WHERE id IN ({_marks(chunk)})", chunk)
        conn.execute(
            "DELETE FROM trainees WHERE id NOT IN (SELECT trainee_id FROM sessions WHERE trainee_id IS NOT NULL)"
        )

    def erase_trainee(self, code: str, *, actor: Actor | None = None) -> ErasureReport:
        """Administrators: erase everything stored about trainee ``code`` (see the module's docstring), in one
        transaction; returns the counts. :class:`InputError` when nothing about them is stored."""
        require_admin(actor, "erase a trainee's data")
        code = str(code).strip()
        if not code:
            raise InputError("Give the trainee's code (as 'sessions list' shows it) to erase their data.")
        with self._write() as conn:
            ids = first_column(
                conn,
                "SELECT s.id FROM sessions s JOIN trainees t ON t.id = s.trainee_id WHERE t.code = ? ORDER BY s.id",
                (code,),
            )
            runs = decisions = 0
            for start in range(0, len(ids), 500):
                chunk = ids[start : start + 500]
                runs += conn.execute(
                    f"SELECT COUNT(*) FROM feedback_runs WHERE session_id IN ({_marks(chunk)})", chunk
                ).fetchone()[0]
                decisions += conn.execute(
                    f"SELECT COUNT(*) FROM decisions WHERE session_id IN ({_marks(chunk)})", chunk
                ).fetchone()[0]
            self._hard_delete(conn, ids)
            conn.execute("DELETE FROM trainees WHERE code = ?", (code,))
            tables = first_column(
                conn, "SELECT DISTINCT table_key FROM training_participants WHERE participant = ?", (code,)
            )
            rewritten = removed = 0
            fingerprints = set()  # of the tables the trainee is in: every model trained on those strokes goes
            for key in tables:
                row = conn.execute(
                    "SELECT name, owner, csv_zlib, schema_json, schema_name, fingerprint FROM training_tables "
                    "WHERE table_key = ?",
                    (key,),
                ).fetchone()
                delete_table(conn, key)
                if row is None:
                    continue
                fingerprints.add(row[5])
                table = decode_table(row[2], row[0], row[3])
                keep = np.flatnonzero(np.array([p != code for p in table.column_or_none("participant")], dtype=bool))
                if len(keep):
                    insert_table(conn, table.subset(keep), row[0], row[1], self._now(), row[4])
                    rewritten += 1
                else:
                    removed += 1
            doomed = []
            for digest, trained_on, metadata_json in conn.execute(
                "SELECT hash, training_fingerprint, metadata_json FROM models"
            ).fetchall():
                training = json.loads(metadata_json or "{}").get("training", {})
                participants = training.get("participants", []) if isinstance(training, dict) else []
                if trained_on in fingerprints or code in [str(p) for p in participants or []]:
                    doomed.append(digest)
            unlinked = 0
            if doomed:
                unlinked = conn.execute(
                    f"SELECT COUNT(*) FROM sessions WHERE model_hash IN ({_marks(doomed)})", doomed
                ).fetchone()[0]
                conn.execute(f"DELETE FROM models WHERE hash IN ({_marks(doomed)})", doomed)
            if not (ids or tables or doomed):
                raise InputError(
                    f"Nothing is stored about trainee {quote(code)} in {quote(str(self.path))}; "
                    "'python -m nnfb sessions list' shows the trainees."
                )
            redact_audit(conn, code, ids)
            pattern = trainee_pattern(code)
            for decision_id, note in conn.execute(
                "SELECT id, note FROM decisions WHERE instr(lower(note), lower(?)) > 0", (code,)
            ).fetchall():
                conn.execute("UPDATE decisions SET note = ? WHERE id = ?", (pattern.sub(ERASED, note), decision_id))
            report = ErasureReport(len(ids), runs, decisions, rewritten, removed, len(doomed), unlinked)
            self._audit(conn, actor, "erase_trainee", "trainee", report.to_dict())
        return report
