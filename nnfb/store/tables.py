"""Training tables kept in the library: the validated table as zlib-compressed CSV, its schema and participants.

A stored table is keyed by its :attr:`~nnfb.data.StrokeTable.fingerprint`; reading it back parses the CSV with
the one loader (:func:`~nnfb.data.load_strokes`) and checks that the fingerprint is the same, so what comes back
equals what was stored (values are written as the shortest text that reads back to the same float).
``training_participants`` lists who is in each table, so that a trainee's strokes can be found and removed
(:meth:`SessionStore.erase_trainee`).
"""

from __future__ import annotations

import csv
import io
import json
import sqlite3
import zlib
from collections.abc import Sequence
from typing import Any

from nnfb.data import ID_COLUMNS, LABEL_COLUMN, StrokeTable, load_strokes
from nnfb.errors import InputError
from nnfb.schema import Schema
from nnfb.store.access import Actor, owner_of, select_owned
from nnfb.store.base import StoreBase
from nnfb.store.connection import first_column
from nnfb.store.records import StoredTrainingTable
from nnfb.text import quote

# Level 3: the 60K-stroke sample table's 3.8 MB of CSV becomes 1.38 MB in 0.08 s (level 6: 1.25 MB in 0.27 s).
ZLIB_LEVEL = 3
_TABLE_COLUMNS = (
    "t.fingerprint AS fingerprint, t.name AS name, t.owner AS owner, t.created_at AS created_at, "
    "t.n_strokes AS n_strokes, t.schema_name AS schema_name"
)
_PARTICIPANTS = "SELECT participant FROM training_participants WHERE fingerprint = ? ORDER BY participant"


def table_csv(table: StrokeTable) -> bytes:
    """The table's frame as plain CSV (pandas writes each float as its shortest round-tripping text)."""
    buffer = io.StringIO()
    table.frame.to_csv(buffer, index=False, lineterminator="\n")
    return buffer.getvalue().encode("utf-8")


def participants_of(table: StrokeTable) -> list[str]:
    return sorted({p for p in table.column_or_none("participant") if p})


def decode_table(csv_zlib: bytes, name: str, schema_json: str | None) -> StrokeTable:
    """The stored table from its compressed CSV and schema, read by the one loader."""
    raw = zlib.decompress(csv_zlib)
    header = next(csv.reader([raw.split(b"\n", 1)[0].decode("utf-8")]))
    features = [c for c in header if c not in ID_COLUMNS and c != LABEL_COLUMN]
    schema = Schema.from_dict(json.loads(schema_json)) if schema_json else None
    return load_strokes(raw, name=name, schema=schema, features=features, max_bytes=len(raw) + 1)


def insert_table(
    conn: sqlite3.Connection,
    table: StrokeTable,
    name: str,
    owner: str | None,
    created_at: str,
    schema_name: str | None = None,
) -> bool:
    """Store ``table`` under its fingerprint unless it is there already; whether it was added.

    ``schema_name`` is the file name of the schema the table was read with (kept only when the table has a
    schema). A table stored before without that name (an older library, or stored where the name was not known)
    gets it now, when its stored schema is this table's."""
    fingerprint = table.fingerprint
    schema_json = json.dumps(table.schema.to_dict()) if table.schema is not None else None
    schema_name = str(schema_name) if schema_name and schema_json is not None else None
    if conn.execute("SELECT 1 FROM training_tables WHERE fingerprint = ?", (fingerprint,)).fetchone():
        if schema_name is not None:
            conn.execute(
                "UPDATE training_tables SET schema_name = ? "
                "WHERE fingerprint = ? AND schema_name IS NULL AND schema_json = ?",
                (schema_name, fingerprint, schema_json),
            )
        return False
    conn.execute(
        "INSERT INTO training_tables (fingerprint, name, owner, created_at, n_strokes, csv_zlib, schema_json, "
        "schema_name) VALUES (?, ?, ?, ?, ?, ?, ?, ?)",
        (
            fingerprint,
            name,
            owner,
            created_at,
            len(table),
            zlib.compress(table_csv(table), ZLIB_LEVEL),
            schema_json,
            schema_name,
        ),
    )
    conn.executemany(
        "INSERT INTO training_participants (fingerprint, participant) VALUES (?, ?)",
        [(fingerprint, p) for p in participants_of(table)],
    )
    return True


def delete_table(conn: sqlite3.Connection, fingerprint: str) -> None:
    conn.execute("DELETE FROM training_participants WHERE fingerprint = ?", (fingerprint,))
    conn.execute("DELETE FROM training_tables WHERE fingerprint = ?", (fingerprint,))


def select_tables(
    conn: sqlite3.Connection, actor: Actor | None, where: str = "", params: Sequence[Any] = ()
) -> list[StoredTrainingTable]:
    """Training tables ``actor`` may use matching ``where`` (SQL on ``training_tables t``, starting with AND)."""
    return [
        StoredTrainingTable(**r, participants=tuple(first_column(conn, _PARTICIPANTS, (r["fingerprint"],))))
        for r in select_owned(conn, actor, "table", _TABLE_COLUMNS, where, params)
    ]


class TablesPart(StoreBase):
    """Storing training tables and reading them back (see :class:`SessionStore`)."""

    def store_training_table(
        self,
        table: StrokeTable,
        *,
        name: str | None = None,
        schema_name: str | None = None,
        actor: Actor | None = None,
    ) -> StoredTrainingTable:
        """Store a labelled, validated training table (``name``: how it is shown, default ``table.name``;
        ``schema_name``: the file name of the schema it was read with, which a report's command names as
        ``--schema``, see :func:`insert_table`).

        Content already stored (same fingerprint) is kept once; the actor may then use it. Writes one
        ``store_table`` audit row.
        """
        if table.labels is None:
            raise InputError(f"{quote(table.name)} has no label column; a training table needs expert/novice labels.")
        label = str(name or table.name)
        with self._write() as conn:
            insert_table(conn, table, label, owner_of(actor), self._now(), schema_name)
            self._audit(
                conn,
                actor,
                "store_table",
                f"table:{table.fingerprint}",
                {"name": label, "strokes": len(table), "participants": len(participants_of(table))},
            )
            return select_tables(conn, actor, "AND t.fingerprint = ?", [table.fingerprint])[0]

    def training_tables(self, *, actor: Actor | None = None) -> list[StoredTrainingTable]:
        """The stored training tables ``actor`` may use, newest first."""
        with self._connect() as conn:
            return select_tables(conn, actor)

    def training_table_entry(self, fingerprint: str, *, actor: Actor | None = None) -> StoredTrainingTable | None:
        """The library's record of the stored training table ``fingerprint`` (name, schema file name, ...), or
        ``None`` when ``actor`` has none by that fingerprint."""
        with self._connect() as conn:
            found = select_tables(conn, actor, "AND t.fingerprint = ?", [str(fingerprint)])
        return found[0] if found else None

    def training_table(self, fingerprint: str, *, actor: Actor | None = None) -> StrokeTable:
        """The stored training table ``fingerprint``, equal to the one stored (same fingerprint, checked)."""
        with self._connect() as conn:
            found = select_tables(conn, actor, "AND t.fingerprint = ?", [str(fingerprint)])
            if not found:
                raise InputError(
                    f"There is no stored training table {quote(fingerprint)} in "
                    f"{quote(str(self.path))}; store it first, or train from a file."
                )
            csv_zlib, schema_json = conn.execute(
                "SELECT csv_zlib, schema_json FROM training_tables WHERE fingerprint = ?", (found[0].fingerprint,)
            ).fetchone()
        try:
            table = decode_table(csv_zlib, found[0].name, schema_json)
        except (zlib.error, UnicodeDecodeError, InputError) as err:
            raise InputError(
                f"The stored training table {fingerprint[:12]} in {quote(str(self.path))} is corrupt "
                f"({err}); store it again."
            ) from err
        if table.fingerprint != found[0].fingerprint:
            raise InputError(
                f"The stored training table {fingerprint[:12]} in {quote(str(self.path))} is corrupt "
                "(its content does not match its fingerprint); store it again."
            )
        return table
