"""The :class:`SessionStore`: imports, listings, stored sessions and feedback runs of one library file; deleting,
models, decisions, accounts and the audit come from the parts it is built of (``lifecycle``, ``models``,
``decisions``, ``accounts``, ``audit``)."""

from __future__ import annotations

import dataclasses
import hashlib
import json
import os
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from nnfb.data import StrokeTable, load_strokes
from nnfb.errors import InputError
from nnfb.results import FeedbackRun
from nnfb.schema import Schema, find_schema_file
from nnfb.store.access import Actor, owner_of, session_filter, visible_sessions_column
from nnfb.store.accounts import AccountsPart
from nnfb.store.audit import AuditPart
from nnfb.store.connection import inserted_id
from nnfb.store.decisions import DecisionsPart
from nnfb.store.lifecycle import LifecyclePart
from nnfb.store.models import ModelsPart, require_model
from nnfb.store.records import ImportResult, StoredRun, StoredSession
from nnfb.store.rows import (
    Rows,
    check_date,
    date_from_name,
    frame_from_rows,
    group_fingerprints,
    insert_session,
    natural_key,
    read_table,
    select_sessions,
    split_sessions,
    time_order,
)
from nnfb.store.runs import canonical, jsonable, result_from_record, result_record, settings_match, stored_run
from nnfb.text import quote


class SessionStore(LifecyclePart, ModelsPart, DecisionsPart, AccountsPart, AuditPart):
    """The session library in the SQLite file ``path`` (see :func:`resolve_db_path`); created on first use.

    Every method that reads or changes sessions takes ``actor`` (an :class:`~nnfb.store.Actor`, or ``None`` for
    the single-user install without login, which sees everything): an educator sees only the sessions it owns,
    an administrator all (see :mod:`nnfb.store.access`).

    Example::

        store = SessionStore("sessions.db")
        alice = Actor("alice")
        result = store.import_file("sample_data/sessions/novice13_session1.csv", actor=alice)
        table = store.session_table(result.session_ids[0], actor=alice)
    """

    # -- import -----------------------------------------------------------------------------------------------

    def import_file(
        self,
        path: str | os.PathLike[str],
        *,
        schema: Schema | str | os.PathLike[str] | None = None,
        trainee: str | None = None,
        date: str | None = None,
        actor: Actor | None = None,
    ) -> ImportResult:
        """Store the stroke table at ``path`` (with the schema file next to it, if any); see :meth:`import_bytes`."""
        source = Path(path)
        if schema is None:
            schema = find_schema_file(source)
        if isinstance(schema, (str, os.PathLike)):
            schema = Schema.load(Path(schema))
        if source.is_file():
            try:
                raw = source.read_bytes()
            except OSError as err:
                raise InputError(f"File {quote(str(source))} cannot be read ({err.strerror or err}).") from err
            return self.import_bytes(raw, source.name, schema=schema, trainee=trainee, date=date, actor=actor)
        load_strokes(source)  # raises the loader's one-line message for a missing file or a folder
        raise InputError(f"{quote(str(source))} is not a file; give the path of a stroke table (CSV).")

    def import_bytes(
        self,
        raw: bytes,
        name: str,
        *,
        schema: Schema | None = None,
        trainee: str | None = None,
        date: str | None = None,
        actor: Actor | None = None,
    ) -> ImportResult:
        """Store a stroke table given as a file's bytes (e.g. an upload) under the file name ``name``.

        The table is validated with :func:`~nnfb.data.load_strokes` (every column except the id columns and the
        label is a feature) and stored with :meth:`import_table`. There is no shortcut by the bytes' hash: the
        same bytes may hold sessions the educator has since deleted, or other features under another schema.
        """
        table = load_strokes(raw, name=name, schema=schema)
        result = self.import_table(
            table, name, content_sha256=hashlib.sha256(raw).hexdigest(), trainee=trainee, date=date, actor=actor
        )
        return dataclasses.replace(result, warnings=table.warnings)

    def import_table(
        self,
        table: StrokeTable,
        source_name: str,
        *,
        content_sha256: str | None = None,
        trainee: str | None = None,
        date: str | None = None,
        actor: Actor | None = None,
    ) -> ImportResult:
        """Store a validated table as one session per (participant, session) pair, in one transaction, owned by
        ``actor`` (``None``: the local install).

        A session whose strokes the same owner already holds (same :attr:`StrokeTable.fingerprint`, whatever
        the file's line endings, quoting or spacing; deleted sessions do not count) is not stored again: the
        result lists the stored one. Another owner's sessions are never looked at. ``content_sha256`` records
        the source file (default: ``table.content_hash``, else the fingerprint). ``trainee`` names the trainee of
        a table without a participant column; ``date`` (YYYY-MM-DD, default: a date in ``source_name``) applies
        to every session of the table. The import writes one ``import`` audit row.
        """
        digest = content_sha256 or table.content_hash or table.fingerprint
        when = check_date(date) or date_from_name(source_name)
        default_trainee = trainee.strip() if trainee and trainee.strip() else None
        groups = split_sessions(table, source_name, default_trainee)
        fingerprints = group_fingerprints(table, groups)
        owner = owner_of(actor)
        data: Rows | None = None
        ids: list[int] = []
        created: list[int] = []
        with self._write() as conn:
            # Checked inside the write lock: a concurrent import of the same strokes waits and then finds them.
            imported_at = self._now()
            for (trainee_code, session_code, rows), fingerprint in zip(groups, fingerprints, strict=True):
                found = conn.execute(
                    "SELECT id FROM sessions WHERE owner IS ? AND fingerprint = ? AND deleted_at "
                    "IS NULL ORDER BY id LIMIT 1",
                    (owner, fingerprint),
                ).fetchone()
                if found is not None:
                    ids.append(int(found[0]))
                    continue
                data = data or Rows.of(table)
                session_id = insert_session(
                    conn,
                    table,
                    data,
                    rows,
                    trainee_code,
                    session_code,
                    source_name,
                    digest,
                    when,
                    imported_at,
                    owner,
                    fingerprint,
                )
                ids.append(session_id)
                created.append(session_id)
            by_id = {}
            for start in range(0, len(ids), 500):  # SQLite limits the number of bound parameters
                chunk = ids[start : start + 500]
                by_id.update(
                    {s.id: s for s in select_sessions(conn, f"WHERE s.id IN ({','.join('?' * len(chunk))})", chunk)}
                )
            self._audit(
                conn,
                actor,
                "import",
                "sessions:" + ",".join(map(str, ids)),
                {
                    "source": source_name,
                    "created": created,
                    "existing": [i for i in ids if i not in created],
                    "strokes": sum(by_id[i].n_strokes for i in created),
                },
            )
        return ImportResult(source_name, digest, tuple(by_id[i] for i in ids), tuple(created))

    # -- reading ----------------------------------------------------------------------------------------------

    def list_sessions(self, *, trainee: str | None = None, actor: Actor | None = None) -> list[StoredSession]:
        """The stored sessions ``actor`` may see (or one trainee's), in time order: by trainee, date, session
        name, then import time. Deleted sessions are not listed (see :meth:`deleted_sessions`)."""
        where, params = session_filter(actor)
        clause = f"WHERE s.deleted_at IS NULL AND {where}"
        if trainee is not None:
            clause += " AND t.code = ?"
            params = [*params, trainee]
        with self._connect() as conn:
            sessions = select_sessions(conn, clause, params)
        return sorted(sessions, key=time_order)

    def trainees(self, *, actor: Actor | None = None) -> list[str]:
        """Codes of the trainees with at least one stored session ``actor`` may see, sorted naturally ("N2"
        before "N10")."""
        with self._connect() as conn:
            codes = visible_sessions_column(
                conn,
                actor,
                "SELECT DISTINCT t.code FROM trainees t JOIN sessions s ON s.trainee_id = t.id",
                "s.deleted_at IS NULL",
            )
        return sorted(codes, key=natural_key)

    def get_session(self, session_id: int, *, actor: Actor | None = None) -> StoredSession:
        """The stored session ``session_id``; :class:`InputError` if there is none ``actor`` may see."""
        with self._connect() as conn:
            return self._session(conn, session_id, actor)

    def session_frame(self, session_id: int, *, actor: Actor | None = None) -> pd.DataFrame:
        """The session's stroke table as imported: its id columns, label (expert/novice) and features."""
        with self._connect() as conn:
            info = self._session(conn, session_id, actor)
            columns = json.loads(
                conn.execute("SELECT columns_json FROM sessions WHERE id = ?", (info.id,)).fetchone()[0]
            )
            rows = conn.execute(
                "SELECT stroke, time, label, values_json FROM strokes WHERE session_id = ? ORDER BY position",
                (info.id,),
            ).fetchall()
        return frame_from_rows(info, columns, rows)

    def session_table(self, session_id: int, *, actor: Actor | None = None) -> StrokeTable:
        """The stored session as a validated :class:`StrokeTable` (same values, schema and features as imported;
        its ``fingerprint`` is the session's)."""
        with self._connect() as conn:
            return read_table(conn, self._session(conn, session_id, actor))

    def feature_values(
        self, session_ids: Sequence[int], features: Sequence[str], *, actor: Actor | None = None
    ) -> dict[int, np.ndarray]:
        """Each session's values of ``features`` (original units, shape (n_strokes, len(features))), read in one
        query; a session that lacks one of the features, or that ``actor`` may not see, is left out."""
        wanted = list(features)
        ids = [int(i) for i in session_ids]
        where, access = session_filter(actor)
        out: dict[int, np.ndarray] = {}
        with self._connect() as conn:
            for start in range(0, len(ids), 500):  # SQLite limits the number of bound parameters
                chunk = ids[start : start + 500]
                marks = ",".join("?" * len(chunk))
                names = dict(
                    conn.execute(
                        f"SELECT s.id, s.features_json FROM sessions s WHERE s.id IN ({marks}) "
                        f"AND s.deleted_at IS NULL AND {where}",
                        [*chunk, *access],
                    )
                )
                columns: dict[int, list[int]] = {}
                for sid, text in names.items():
                    stored = json.loads(text)
                    if all(f in stored for f in wanted):
                        columns[sid] = [stored.index(f) for f in wanted]
                rows: dict[int, list[list[float]]] = {sid: [] for sid in columns}
                for sid, values in conn.execute(
                    f"SELECT session_id, values_json FROM strokes WHERE session_id IN "
                    f"({marks}) ORDER BY session_id, position",
                    chunk,
                ):
                    if sid in rows:
                        rows[sid].append(json.loads(values))
                for sid, values in rows.items():
                    array = np.array(values, dtype=np.float64).reshape(len(values), -1)
                    out[sid] = array[:, columns[sid]]
        return out

    # -- feedback runs ----------------------------------------------------------------------------------------

    def save_run(
        self, session_id: int, run: FeedbackRun, *, model_hash: str | None = None, actor: Actor | None = None
    ) -> int:
        """Store a feedback run for a stored session; returns the run's id.

        ``model_hash``: the stored model (:meth:`store_model`) the run was made with; it is recorded on the run
        and becomes the session's model (:meth:`session_model`).
        """
        settings = jsonable(run.settings)
        results = [result_record(r) for r in run.results]
        with self._write() as conn:
            info = self._session(conn, session_id, actor)
            if model_hash is not None:
                require_model(conn, self.path, model_hash, actor)
                conn.execute("UPDATE sessions SET model_hash = ? WHERE id = ?", (model_hash, info.id))
            cursor = conn.execute(
                "INSERT INTO feedback_runs (session_id, methods_json, settings_json, method_params_json, model_id, "
                "nnfb_version, seed, results_json, warnings_json, created_at, model_hash) "
                "VALUES (?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?)",
                (
                    info.id,
                    json.dumps(list(settings.get("methods", sorted({r.method for r in run.results})))),
                    canonical(settings),
                    canonical(settings.get("method_params", {})),
                    str(settings.get("model_id", "")),
                    str(settings.get("nnfb_version", "")),
                    None if settings.get("random_state") is None else int(settings["random_state"]),
                    json.dumps(results, allow_nan=True),
                    json.dumps(list(run.warnings)),
                    self._now(),
                    model_hash,
                ),
            )
            return inserted_id(cursor)

    def runs(self, session_id: int, *, actor: Actor | None = None) -> list[StoredRun]:
        """The session's stored runs, oldest first."""
        with self._connect() as conn:
            info = self._session(conn, session_id, actor)
            rows = conn.execute(
                "SELECT id, session_id, methods_json, model_id, nnfb_version, seed, created_at, results_json, "
                "settings_json, model_hash FROM feedback_runs WHERE session_id = ? ORDER BY id",
                (info.id,),
            ).fetchall()
        return [stored_run(r) for r in rows]

    def find_run(self, session_id: int, settings: dict[str, Any], *, actor: Actor | None = None) -> int | None:
        """The newest stored run of the session whose ``FeedbackRun.settings`` agree with ``settings``.

        Every key given must match; ``method_params`` matches when each given method's given parameters match
        (a run stores all its parameters, defaults included, so the caller need not know the defaults).
        """
        wanted = jsonable(settings)
        with self._connect() as conn:
            info = self._session(conn, session_id, actor)
            rows = conn.execute(
                "SELECT id, settings_json FROM feedback_runs WHERE session_id = ? ORDER BY id DESC", (info.id,)
            ).fetchall()
        for run_id, text in rows:
            if settings_match(json.loads(text), wanted):
                return int(run_id)
        return None

    def load_run(self, run_id: int, *, actor: Actor | None = None) -> FeedbackRun:
        """The stored run ``run_id`` as the :class:`FeedbackRun` that was saved (equal results and settings)."""
        where, params = session_filter(actor)
        with self._connect() as conn:
            row = conn.execute(
                "SELECT r.settings_json, r.results_json, r.warnings_json FROM feedback_runs r JOIN sessions s ON "
                f"s.id = r.session_id WHERE r.id = ? AND s.deleted_at IS NULL AND {where}",
                [int(run_id), *params],
            ).fetchone()
        if row is None:
            raise InputError(f"There is no stored feedback run {run_id} in {quote(str(self.path))}.")
        results = tuple(result_from_record(r) for r in json.loads(row[1]))
        return FeedbackRun(results, json.loads(row[0]), tuple(json.loads(row[2])))
