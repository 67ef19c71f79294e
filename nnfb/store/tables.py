"""Training tables kept in the library: the validated table as zlib-compressed CSV, its schema and participants.

A stored table is named by its strokes and its schema, :func:`table_key` (``FINGERPRINT:SCHEMA_SHA``): the same
strokes uploaded with another schema (other units, a metric frozen, other advice ranges) are another table, each
read back with its own schema and schema file name. Reading a table back parses the CSV with the one loader
(:func:`~nnfb.data.load_strokes`) and checks that the fingerprint is the same, so what comes back equals what was
stored (values are written as the shortest text that reads back to the same float). ``training_participants``
lists who is in each table, so that a trainee's strokes can be found and removed (:meth:`SessionStore.erase_trainee`).
A stored model names its table by fingerprint only (``models.training_fingerprint``): :func:`pick_model_table`
finds, among the tables with those strokes, the one whose schema the model was trained with (from the schemas
alone, without reading the strokes back).
"""

from __future__ import annotations

import csv
import hashlib
import io
import json
import sqlite3
import zlib
from collections.abc import Mapping, Sequence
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
    "t.table_key AS table_key, t.fingerprint AS fingerprint, t.schema_sha AS schema_sha, t.name AS name, "
    "t.owner AS owner, t.created_at AS created_at, t.n_strokes AS n_strokes, t.schema_name AS schema_name"
)
_PARTICIPANTS = "SELECT participant FROM training_participants WHERE table_key = ? ORDER BY participant"


def schema_sha(schema_json: str | None) -> str:
    """The SHA-256 of a stored schema's canonical JSON (sorted keys; the empty text for a table without a schema):
    with the fingerprint, what names a stored table (:func:`table_key`). The same value as
    :func:`nnfb.model_cache.schema_key` of the table, so the library and the dashboard's caches name a training
    table alike."""
    canonical = "" if schema_json is None else json.dumps(json.loads(schema_json), sort_keys=True)
    return hashlib.sha256(canonical.encode()).hexdigest()


def _schema_json(table: StrokeTable) -> str | None:
    return json.dumps(table.schema.to_dict()) if table.schema is not None else None


def table_key(table: StrokeTable) -> str:
    """The library's name of ``table`` as a training table: its strokes and its schema, ``FINGERPRINT:SCHEMA_SHA``
    (:attr:`StoredTrainingTable.key` once stored)."""
    return f"{table.fingerprint}:{schema_sha(_schema_json(table))}"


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
    schema = Schema.from_dict(json.loads(schema_json), stored=True) if schema_json else None
    return load_strokes(raw, name=name, schema=schema, features=features, max_bytes=len(raw) + 1)


def insert_table(
    conn: sqlite3.Connection,
    table: StrokeTable,
    name: str,
    owner: str | None,
    created_at: str,
    schema_name: str | None = None,
) -> bool:
    """Store ``table`` under its :func:`table_key` (strokes and schema) unless it is there already; whether it was
    added.

    ``schema_name`` is the file name of the schema the table was read with (kept only when the table has a
    schema). A table stored before without that name (an older library, or stored where the name was not known)
    gets it now."""
    schema_json = _schema_json(table)
    sha = schema_sha(schema_json)
    key = f"{table.fingerprint}:{sha}"
    schema_name = str(schema_name) if schema_name and schema_json is not None else None
    if conn.execute("SELECT 1 FROM training_tables WHERE table_key = ?", (key,)).fetchone():
        if schema_name is not None:
            conn.execute(
                "UPDATE training_tables SET schema_name = ? WHERE table_key = ? AND schema_name IS NULL",
                (schema_name, key),
            )
        return False
    conn.execute(
        "INSERT INTO training_tables (table_key, fingerprint, schema_sha, name, owner, created_at, n_strokes, "
        "csv_zlib, schema_json, schema_name) VALUES (?, ?, ?, ?, ?, ?, ?, ?, ?, ?)",
        (
            key,
            table.fingerprint,
            sha,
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
        "INSERT INTO training_participants (table_key, participant) VALUES (?, ?)",
        [(key, p) for p in participants_of(table)],
    )
    return True


def delete_table(conn: sqlite3.Connection, key: str) -> None:
    """Remove the stored table ``key`` (its :func:`table_key`) and its participants."""
    conn.execute("DELETE FROM training_participants WHERE table_key = ?", (key,))
    conn.execute("DELETE FROM training_tables WHERE table_key = ?", (key,))


def select_tables(
    conn: sqlite3.Connection, actor: Actor | None, where: str = "", params: Sequence[Any] = ()
) -> list[StoredTrainingTable]:
    """Training tables ``actor`` may use matching ``where`` (SQL on ``training_tables t``, starting with AND)."""
    out = []
    for row in select_owned(conn, actor, "table", _TABLE_COLUMNS, where, params):
        key = row.pop("table_key")
        out.append(StoredTrainingTable(**row, participants=tuple(first_column(conn, _PARTICIPANTS, (key,)))))
    return out


def _by_key(key: str) -> tuple[str, list[str]]:
    """The condition that finds the table(s) ``key`` names: a table's :func:`table_key`, or a fingerprint (every
    table with those strokes)."""
    return ("AND t.table_key = ?", [key]) if ":" in key else ("AND t.fingerprint = ?", [key])


def trained_under(schema_json: str | None, metadata: Mapping[str, Any]) -> bool:
    """Whether the model whose ``metadata.json`` is ``metadata`` was trained under the schema ``schema_json`` (a
    stored table's, of the model's training strokes; ``None``: no schema), read without the table's strokes.

    Training records the table's schema (else the one its column names give) restricted to its features, with
    the valid bounds it leaves open filled from the data (:func:`nnfb.bundle.training.effective_schema`); the
    model's schema gives those data bounds, so the schema training under ``schema_json`` gives is computed here
    and compared with the model's (:func:`nnfb.bundle.training.stored_schema_identity`)."""
    from nnfb.bundle.training import schema_identity, stored_schema_identity, valid_bounds_from_data

    try:
        trained = Schema.from_dict(metadata.get("schema"), stored=True)
        names = trained.names
        declared = (
            Schema.from_dict(json.loads(schema_json), stored=True) if schema_json else Schema.infer(names)
        ).restricted_to(names)
        lower = [spec.lower if spec.lower is not None else float("nan") for spec in trained.features]
        upper = [spec.upper if spec.upper is not None else float("nan") for spec in trained.features]
        expected = schema_identity(declared.with_data_bounds(lower, upper), valid_bounds_from_data(declared))
    except (InputError, TypeError, ValueError):  # a model or table schema this code cannot read: not this one
        return False
    return expected == stored_schema_identity(metadata)


def trained_on(table: StrokeTable, fingerprint: str | None, metadata: Mapping[str, Any]) -> bool:
    """Whether a model trained on the strokes ``fingerprint`` (its record's ``training_fingerprint``; metadata
    ``metadata``) was trained on ``table``: the same strokes, under ``table``'s schema (:func:`trained_under`)."""
    return table.fingerprint == fingerprint and trained_under(_schema_json(table), metadata)


def pick_model_table(
    candidates: Sequence[StoredTrainingTable], metadata: Mapping[str, Any], schemas: Mapping[str, str | None]
) -> StoredTrainingTable | None:
    """The table a stored model (``metadata``: its ``metadata.json``) was trained on, among ``candidates`` (the
    stored tables with its training fingerprint, ``schemas`` their schema JSON by key): the only one, else the
    one with the model's schema (:func:`trained_under`), else ``None``."""
    if len(candidates) == 1:
        return candidates[0]
    return next((c for c in candidates if trained_under(schemas.get(c.key), metadata)), None)


def _several(path: str, fingerprint: str, count: int) -> InputError:
    return InputError(
        f"{quote(path)} keeps {count} training tables with the strokes {fingerprint[:12]}, each under another "
        "schema; name one by its key (fingerprint:schema hash)."
    )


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

        Content already stored (the same strokes under the same schema: :func:`table_key`) is kept once; the
        actor may then use it. The same strokes under another schema are another table. Writes one
        ``store_table`` audit row (object ``table:KEY``).
        """
        if table.labels is None:
            raise InputError(f"{quote(table.name)} has no label column; a training table needs expert/novice labels.")
        label = str(name or table.name)
        key = table_key(table)
        with self._write() as conn:
            insert_table(conn, table, label, owner_of(actor), self._now(), schema_name)
            self._audit(
                conn,
                actor,
                "store_table",
                f"table:{key}",
                {"name": label, "strokes": len(table), "participants": len(participants_of(table))},
            )
            return select_tables(conn, actor, "AND t.table_key = ?", [key])[0]

    def training_tables(
        self, *, fingerprint: str | None = None, actor: Actor | None = None
    ) -> list[StoredTrainingTable]:
        """The stored training tables ``actor`` may use (only those of these strokes, with ``fingerprint``),
        newest first."""
        where, params = ("", []) if fingerprint is None else ("AND t.fingerprint = ?", [str(fingerprint)])
        with self._connect() as conn:
            return select_tables(conn, actor, where, params)

    def training_table_entry(self, key: str, *, actor: Actor | None = None) -> StoredTrainingTable | None:
        """The library's record of the stored training table ``key`` (name, schema file name, ...): ``key`` is its
        :attr:`~StoredTrainingTable.key` (:func:`table_key`), or a fingerprint when ``actor`` has one table of
        those strokes. ``None`` when ``actor`` has none by that key (or several with that fingerprint)."""
        with self._connect() as conn:
            found = select_tables(conn, actor, *_by_key(str(key)))
        return found[0] if len(found) == 1 else None

    def training_table(self, key: str, *, actor: Actor | None = None) -> StrokeTable:
        """The stored training table ``key`` (see :meth:`training_table_entry`), equal to the one stored (same
        fingerprint, checked)."""
        key = str(key)
        with self._connect() as conn:
            found = select_tables(conn, actor, *_by_key(key))
            if not found:
                raise InputError(
                    f"There is no stored training table {quote(key)} in "
                    f"{quote(str(self.path))}; store it first, or train from a file."
                )
            if len(found) > 1:
                raise _several(str(self.path), key, len(found))
            csv_zlib, schema_json = conn.execute(
                "SELECT csv_zlib, schema_json FROM training_tables WHERE table_key = ?", (found[0].key,)
            ).fetchone()
        fingerprint = found[0].fingerprint
        try:
            table = decode_table(csv_zlib, found[0].name, schema_json)
        except (zlib.error, UnicodeDecodeError, InputError) as err:
            raise InputError(
                f"The stored training table {fingerprint[:12]} in {quote(str(self.path))} is corrupt "
                f"({err}); store it again."
            ) from err
        if table.fingerprint != fingerprint:
            raise InputError(
                f"The stored training table {fingerprint[:12]} in {quote(str(self.path))} is corrupt "
                "(its content does not match its fingerprint); store it again."
            )
        return table
