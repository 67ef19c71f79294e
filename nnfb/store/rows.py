"""Stroke tables to the library's rows and back: one stored session per (participant, session) pair.

Strokes keep every feature in original units (a JSON array per stroke, the feature names on the session, so any
feature set fits), the id columns and the label; :func:`read_table` rebuilds the table with the same values.

A stored session's ``fingerprint`` is :attr:`~nnfb.data.StrokeTable.fingerprint` of the table :func:`read_table`
gives back; :func:`group_fingerprints` computes the same value at import, without a round trip through the
database, so a re-import of the same strokes is recognised whatever the file's line endings, quoting or spacing.
"""

from __future__ import annotations

import json
import re
import sqlite3
from collections.abc import Sequence
from dataclasses import dataclass
from datetime import UTC, datetime
from datetime import date as Date
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from nnfb.data import EXPERT, LABEL_COLUMN, NOVICE, StrokeTable, validate_frame
from nnfb.errors import InputError
from nnfb.schema import Schema
from nnfb.store.connection import inserted_id, named_rows
from nnfb.store.records import StoredSession
from nnfb.text import quote

_DATE_IN_NAME = re.compile(r"(?<!\d)(\d{4})-(\d{2})-(\d{2})(?!\d)")

# -- names, dates and order -----------------------------------------------------------------------------------


def now() -> str:
    return datetime.now(UTC).isoformat(timespec="milliseconds")


def natural_key(text: str) -> tuple[Any, ...]:
    """Sort "S2" before "S10"."""
    return tuple(int(part) if part.isdigit() else part.lower() for part in re.split(r"(\d+)", text))


def date_from_name(name: str) -> str | None:
    """An ISO date (YYYY-MM-DD) found in a file name, if it is a real date; else ``None``."""
    for match in _DATE_IN_NAME.finditer(name):
        try:
            return Date(int(match[1]), int(match[2]), int(match[3])).isoformat()
        except ValueError:
            continue
    return None


def check_date(text: str | None) -> str | None:
    if text is None or not str(text).strip():
        return None
    try:
        return Date.fromisoformat(str(text).strip()).isoformat()
    except ValueError:
        raise InputError(f"Date {quote(text)} is not a date; write it as YYYY-MM-DD, e.g. 2024-03-01.") from None


def time_order(s: StoredSession) -> tuple[Any, ...]:
    return (
        s.trainee is None,
        natural_key(s.trainee or ""),
        s.date is None,
        s.date or "",
        natural_key(s.session),
        s.imported_at,
        s.id,
    )


# -- writing --------------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class Rows:
    """A table's columns as Python lists, made once per import (slicing per stored session is then cheap)."""

    X: np.ndarray
    strokes: list[str | None]
    times: list[float | None]
    labels: list[int | None]

    @classmethod
    def of(cls, table: StrokeTable) -> Rows:
        frame, n = table.frame, len(table)
        return cls(
            X=table.X,
            strokes=[str(v) for v in frame["stroke"].tolist()] if "stroke" in frame.columns else [None] * n,
            times=[float(v) for v in frame["time"].tolist()] if "time" in frame.columns else [None] * n,
            labels=[None] * n if table.labels is None else [int(v) for v in table.labels.tolist()],
        )


def split_sessions(
    table: StrokeTable, source_name: str, default_trainee: str | None
) -> list[tuple[str | None, str, np.ndarray]]:
    """(trainee, session name, row positions) per (participant, session) pair, in order of first appearance."""
    stem = Path(source_name).stem or source_name
    participants = table.column_or_none("participant")
    sessions = table.column_or_none("session")
    keys = [
        ((p.strip() or None) if p is not None else default_trainee, (s.strip() or stem) if s is not None else stem)
        for p, s in zip(participants, sessions, strict=True)
    ]
    order: dict[tuple[str | None, str], list[int]] = {}
    for i, key in enumerate(keys):
        order.setdefault(key, []).append(i)
    return [(trainee, session, np.asarray(rows)) for (trainee, session), rows in order.items()]


def group_fingerprints(table: StrokeTable, groups: Sequence[tuple[str | None, str, np.ndarray]]) -> list[str]:
    """The fingerprint each group of :func:`split_sessions` will have once stored (that of :func:`read_table`).

    A stored session names its trainee and session as :func:`split_sessions` does (a blank session id becomes the
    file's stem), so the table is given those values first; a group is then a plain subset of it.
    """
    frame = table.frame.copy()
    if "participant" in frame.columns or "session" in frame.columns:
        trainee = np.empty(len(frame), dtype=object)
        session = np.empty(len(frame), dtype=object)
        for code, name, rows in groups:
            trainee[rows] = code or ""
            session[rows] = name
        if "participant" in frame.columns:
            frame["participant"] = trainee.tolist()
        if "session" in frame.columns:
            frame["session"] = session.tolist()
    stored = StrokeTable(frame, table.feature_names, table.labels, table.name)
    return [stored.subset(rows).fingerprint for _, _, rows in groups]


def insert_session(
    conn: sqlite3.Connection,
    table: StrokeTable,
    data: Rows,
    rows: np.ndarray,
    trainee: str | None,
    session_code: str,
    source_name: str,
    digest: str,
    when: str | None,
    imported_at: str,
    owner: str | None,
    fingerprint: str,
) -> int:
    trainee_id = None
    if trainee is not None:
        conn.execute("INSERT OR IGNORE INTO trainees (code, created_at) VALUES (?, ?)", (trainee, imported_at))
        trainee_id = conn.execute("SELECT id FROM trainees WHERE code = ?", (trainee,)).fetchone()[0]
    labels = None if table.labels is None else table.labels[rows]
    columns = list(table.frame.columns)
    schema_json = json.dumps(table.schema.to_dict()) if table.schema is not None else None
    cursor = conn.execute(
        "INSERT INTO sessions (trainee_id, session_code, session_date, source_name, content_sha256, imported_at, "
        "columns_json, features_json, n_strokes, n_labelled, n_novice, schema_json, owner, fingerprint) "
        "VALUES (?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?)",
        (
            trainee_id,
            session_code,
            when,
            source_name,
            digest,
            imported_at,
            json.dumps(columns),
            json.dumps(list(table.feature_names)),
            len(rows),
            0 if labels is None else len(rows),
            0 if labels is None else int((labels == NOVICE).sum()),
            schema_json,
            owner,
            fingerprint,
        ),
    )
    session_id = inserted_id(cursor)
    insert_strokes(conn, session_id, data, rows)
    return session_id


def insert_strokes(conn: sqlite3.Connection, session_id: int, data: Rows, rows: np.ndarray) -> None:
    # json.dumps writes repr(float): the shortest text that reads back to the same float64, so values are exact.
    conn.executemany(
        "INSERT INTO strokes (session_id, position, stroke, time, label, values_json) VALUES (?, ?, ?, ?, ?, ?)",
        [
            (session_id, i, data.strokes[r], data.times[r], data.labels[r], json.dumps(data.X[r].tolist()))
            for i, r in enumerate(rows.tolist())
        ],
    )


# -- reading --------------------------------------------------------------------------------------------------

_SESSION_COLUMNS = (
    "s.id AS id, t.code AS trainee, s.session_code AS session, s.session_date AS date, s.source_name AS source_name, "
    "s.content_sha256 AS content_sha256, s.imported_at AS imported_at, s.n_strokes AS n_strokes, "
    "s.n_labelled AS n_labelled, s.n_novice AS n_novice, "
    "(SELECT COUNT(*) FROM feedback_runs r WHERE r.session_id = s.id) AS n_runs, s.features_json AS feature_names, "
    "s.owner AS owner, s.fingerprint AS fingerprint, s.model_hash AS model_hash, s.deleted_at AS deleted_at, "
    "s.deleted_by AS deleted_by"
)


def select_sessions(conn: sqlite3.Connection, where: str, params: Sequence[Any]) -> list[StoredSession]:
    """Sessions matching ``where`` (an SQL clause on ``sessions s`` and ``trainees t``, starting with WHERE)."""
    rows = named_rows(
        conn,
        f"SELECT {_SESSION_COLUMNS} FROM sessions s LEFT JOIN trainees t ON t.id = s.trainee_id {where} ORDER BY s.id",
        list(params),
    )
    return [StoredSession(**{**r, "feature_names": tuple(json.loads(r["feature_names"]))}) for r in rows]


def read_table(conn: sqlite3.Connection, info: StoredSession) -> StrokeTable:
    """The stored session as a validated :class:`StrokeTable` (same values, schema and features as imported)."""
    columns_json, schema_json = conn.execute(
        "SELECT columns_json, schema_json FROM sessions WHERE id = ?", (info.id,)
    ).fetchone()
    rows = conn.execute(
        "SELECT stroke, time, label, values_json FROM strokes WHERE session_id = ? ORDER BY position", (info.id,)
    ).fetchall()
    schema = Schema.from_dict(json.loads(schema_json), stored=True) if schema_json else None
    frame = frame_from_rows(info, json.loads(columns_json), rows)
    return validate_frame(
        frame,
        name=f"{info.session} ({info.source_name})",
        schema=schema,
        features=list(info.feature_names),
        content_hash=info.content_sha256,
    )


def frame_from_rows(info: StoredSession, columns: Sequence[str], rows: Sequence[Sequence[Any]]) -> pd.DataFrame:
    """The stored session's stroke table from its ``(stroke, time, label, values_json)`` rows, in its columns."""
    values = np.array([json.loads(r[3]) for r in rows], dtype=np.float64).reshape(len(rows), -1)
    data: dict[str, Any] = {}
    for column in columns:
        if column == "participant":  # a blank participant is stored as no trainee and comes back blank
            data[column] = [info.trainee or ""] * len(rows)
        elif column == "session":
            data[column] = [info.session] * len(rows)
        elif column == "stroke":
            data[column] = [r[0] for r in rows]
        elif column == "time":
            data[column] = np.array([r[1] for r in rows], dtype=np.float64)
        elif column == LABEL_COLUMN:
            data[column] = ["expert" if r[2] == EXPERT else "novice" for r in rows]
        else:
            data[column] = values[:, info.feature_names.index(column)]
    return pd.DataFrame(data, columns=list(columns))
