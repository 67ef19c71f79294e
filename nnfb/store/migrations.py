"""The library's on-disk schema: ``PRAGMA user_version`` is its version, :data:`MIGRATIONS` the steps up to it.

A database is upgraded one version at a time, from an empty file (version 0) upward, each step in its own
transaction (foreign keys are switched off on the migrating connection, as SQLite requires for rebuilding a table,
and checked before each step commits). ``PRAGMA application_id`` marks the file as ours, so another program's database is never migrated; a
file of a newer version, or an SQLite file with tables of its own, is refused with an :class:`InputError`.
"""

from __future__ import annotations

import sqlite3
from collections.abc import Callable
from pathlib import Path

from nnfb.errors import InputError
from nnfb.store.connection import transaction
from nnfb.text import quote

SCHEMA_VERSION = 6
# PRAGMA application_id marks the file as ours ("nnfb" in ASCII), so another program's database is never migrated.
APPLICATION_ID = 0x6E6E6662


def _run_script(conn: sqlite3.Connection, script: str) -> None:
    """Run ``;``-separated statements inside the caller's transaction (``executescript`` would commit first)."""
    for statement in script.split(";"):
        if statement.strip():
            conn.execute(statement)


def _migrate_to_1(conn: sqlite3.Connection) -> None:
    """Version 1, the first layout: trainees, sessions, strokes (features as a JSON array), feedback runs."""
    _run_script(
        conn,
        """
        CREATE TABLE trainees (
            id INTEGER PRIMARY KEY,
            code TEXT NOT NULL UNIQUE,
            created_at TEXT NOT NULL
        );
        CREATE TABLE sessions (
            id INTEGER PRIMARY KEY,
            trainee_id INTEGER REFERENCES trainees(id) ON DELETE SET NULL,
            session_code TEXT NOT NULL,
            session_date TEXT,
            source_name TEXT NOT NULL,
            content_sha256 TEXT NOT NULL,
            imported_at TEXT NOT NULL,
            columns_json TEXT NOT NULL,
            features_json TEXT NOT NULL,
            UNIQUE (content_sha256, session_code, trainee_id)
        );
        CREATE INDEX sessions_by_hash ON sessions (content_sha256);
        CREATE TABLE strokes (
            session_id INTEGER NOT NULL REFERENCES sessions(id) ON DELETE CASCADE,
            position INTEGER NOT NULL,
            stroke TEXT,
            time REAL,
            label INTEGER,
            values_json TEXT NOT NULL,
            PRIMARY KEY (session_id, position)
        ) WITHOUT ROWID;
        CREATE TABLE feedback_runs (
            id INTEGER PRIMARY KEY,
            session_id INTEGER NOT NULL REFERENCES sessions(id) ON DELETE CASCADE,
            methods_json TEXT NOT NULL,
            settings_json TEXT NOT NULL,
            method_params_json TEXT NOT NULL,
            model_id TEXT NOT NULL,
            nnfb_version TEXT NOT NULL,
            seed INTEGER,
            results_json TEXT NOT NULL,
            warnings_json TEXT NOT NULL,
            created_at TEXT NOT NULL
        );
        """,
    )


def _migrate_to_2(conn: sqlite3.Connection) -> None:
    """Version 2: per-session stroke and label counts (listing 1,000 sessions must not read their strokes), the
    table's feature schema (units, bounds) and indexes for listing by trainee and runs by session."""
    _run_script(
        conn,
        """
        ALTER TABLE sessions ADD COLUMN n_strokes INTEGER NOT NULL DEFAULT 0;
        ALTER TABLE sessions ADD COLUMN n_labelled INTEGER NOT NULL DEFAULT 0;
        ALTER TABLE sessions ADD COLUMN n_novice INTEGER NOT NULL DEFAULT 0;
        ALTER TABLE sessions ADD COLUMN schema_json TEXT;
        UPDATE sessions SET
            n_strokes = (SELECT COUNT(*) FROM strokes WHERE strokes.session_id = sessions.id),
            n_labelled = (SELECT COUNT(label) FROM strokes WHERE strokes.session_id = sessions.id),
            n_novice = (SELECT COUNT(*) FROM strokes WHERE strokes.session_id = sessions.id AND label = 0);
        CREATE INDEX sessions_by_trainee ON sessions (trainee_id);
        CREATE INDEX runs_by_session ON feedback_runs (session_id);
        """,
    )


def _migrate_to_3(conn: sqlite3.Connection) -> None:
    """Version 3 (docs: /work/coord/FORMATS.md "Session library, schema version 3"): owners and accounts,
    content-level idempotency, stored models and training tables, educator decisions, the audit, soft delete.

    ``sessions`` is rebuilt, because version 1's ``UNIQUE (content_sha256, session_code, trainee_id)`` would stop
    two educators (or one, after a delete) from storing the same file, and with ``AUTOINCREMENT``, so that the id
    of a purged session is never given to another one (audit rows and links name sessions by id); decisions'
    ids are never reused either. Every row and id is kept, the owner of
    every existing session is ``NULL`` (local), and ``fingerprint`` is filled from its stored strokes (left
    ``NULL`` for a row the loader no longer accepts, so that an old library never fails to open).
    """
    _run_script(
        conn,
        """
        CREATE TABLE sessions_v3 (
            id INTEGER PRIMARY KEY AUTOINCREMENT,
            trainee_id INTEGER REFERENCES trainees(id) ON DELETE SET NULL,
            session_code TEXT NOT NULL,
            session_date TEXT,
            source_name TEXT NOT NULL,
            content_sha256 TEXT NOT NULL,
            imported_at TEXT NOT NULL,
            columns_json TEXT NOT NULL,
            features_json TEXT NOT NULL,
            n_strokes INTEGER NOT NULL DEFAULT 0,
            n_labelled INTEGER NOT NULL DEFAULT 0,
            n_novice INTEGER NOT NULL DEFAULT 0,
            schema_json TEXT,
            owner TEXT,
            fingerprint TEXT,
            model_hash TEXT,
            deleted_at TEXT,
            deleted_by TEXT
        );
        INSERT INTO sessions_v3 (id, trainee_id, session_code, session_date, source_name, content_sha256,
            imported_at, columns_json, features_json, n_strokes, n_labelled, n_novice, schema_json)
            SELECT id, trainee_id, session_code, session_date, source_name, content_sha256, imported_at,
            columns_json, features_json, n_strokes, n_labelled, n_novice, schema_json FROM sessions;
        DROP TABLE sessions;
        ALTER TABLE sessions_v3 RENAME TO sessions;
        CREATE INDEX sessions_by_hash ON sessions (content_sha256);
        CREATE INDEX sessions_by_trainee ON sessions (trainee_id);
        CREATE INDEX sessions_by_owner_fingerprint ON sessions (owner, fingerprint);
        ALTER TABLE feedback_runs ADD COLUMN model_hash TEXT;
        CREATE TABLE educators (
            id INTEGER PRIMARY KEY,
            username TEXT UNIQUE NOT NULL,
            display_name TEXT,
            role TEXT NOT NULL CHECK (role IN ('educator', 'admin')),
            password_hash TEXT,
            created_at TEXT
        );
        CREATE TABLE models (
            hash TEXT PRIMARY KEY,
            model_id TEXT,
            owner TEXT,
            created_at TEXT,
            training_fingerprint TEXT,
            metadata_json TEXT
        );
        CREATE INDEX models_by_id ON models (model_id);
        CREATE TABLE model_files (
            model_hash TEXT REFERENCES models(hash) ON DELETE CASCADE,
            name TEXT,
            content BLOB,
            sha256 TEXT,
            PRIMARY KEY (model_hash, name)
        );
        CREATE TABLE training_tables (
            fingerprint TEXT PRIMARY KEY,
            name TEXT,
            owner TEXT,
            created_at TEXT,
            n_strokes INTEGER,
            csv_zlib BLOB,
            schema_json TEXT
        );
        CREATE TABLE training_participants (
            fingerprint TEXT,
            participant TEXT
        );
        CREATE INDEX training_participants_by_table ON training_participants (fingerprint);
        CREATE INDEX training_participants_by_code ON training_participants (participant);
        CREATE TABLE decisions (
            id INTEGER PRIMARY KEY AUTOINCREMENT,
            session_id INTEGER REFERENCES sessions(id) ON DELETE CASCADE,
            position INTEGER,
            method TEXT,
            action TEXT CHECK (action IN ('accept', 'reject', 'edit')),
            changes_json TEXT,
            note TEXT,
            educator TEXT,
            created_at TEXT
        );
        CREATE INDEX decisions_by_stroke ON decisions (session_id, position);
        CREATE TABLE audit (
            id INTEGER PRIMARY KEY,
            at TEXT,
            educator TEXT,
            action TEXT,
            object TEXT,
            detail_json TEXT
        );
        CREATE INDEX audit_by_educator ON audit (educator);
        CREATE INDEX audit_by_object ON audit (object)
        """,
    )
    from nnfb.store.rows import read_table, select_sessions  # rows imports the loader (pandas): only needed here

    for info in select_sessions(conn, "", []):
        try:
            fingerprint: str | None = read_table(conn, info).fingerprint
        except InputError:
            fingerprint = None
        conn.execute("UPDATE sessions SET fingerprint = ? WHERE id = ?", (fingerprint, info.id))


def _migrate_to_4(conn: sqlite3.Connection) -> None:
    """Version 4: sign-in tokens, so that a local-accounts sign-in survives a page reload (:mod:`nnfb.accounts`).

    ``login_tokens`` keeps only the sha256 of each token's random id (a copy of the library cannot sign anyone
    in), who it signs in, when it was issued, when it expires and when it was revoked (sign-out, a new password).
    No existing table or row changes.
    """
    _run_script(
        conn,
        """
        CREATE TABLE login_tokens (
            id_sha256 TEXT PRIMARY KEY,
            username TEXT NOT NULL,
            created_at TEXT NOT NULL,
            expires_at TEXT NOT NULL,
            revoked_at TEXT
        );
        CREATE INDEX login_tokens_by_username ON login_tokens (username)
        """,
    )


def _migrate_to_5(conn: sqlite3.Connection) -> None:
    """Version 5: a training table remembers the file name of the schema it was uploaded with
    (``training_tables.schema_name``), so that a report's printed command names ``--schema FILE`` for a table
    chosen from the library after a restart (without it, the command would train a schemaless model: another id,
    other units). ``NULL`` for every existing table (its schema's file name was never recorded) and for a table
    without a schema. No existing row changes.
    """
    _run_script(conn, "ALTER TABLE training_tables ADD COLUMN schema_name TEXT")


def _migrate_to_6(conn: sqlite3.Connection) -> None:
    """Version 6: a training table is named by its strokes *and* its schema, so that the same strokes uploaded
    with another schema (other units, a metric frozen, other advice ranges) are another table, not the first
    one's schema silently kept. ``training_tables`` is rebuilt keyed by ``table_key`` (``fingerprint:schema_sha``,
    :func:`nnfb.store.tables.table_key`; ``schema_sha`` is the SHA-256 of the schema's canonical JSON, of the
    empty text for a table without one), ``fingerprint`` indexed for look-ups by a model's training fingerprint;
    ``training_participants`` names its table by ``table_key`` too; and the ``store_table`` audit rows'
    objects become ``table:KEY`` (what the access rules match: ``table:FINGERPRINT`` would let an educator who
    stored the strokes under one schema use everyone's table of them under any schema). Every table keeps its
    row (name, owner, time, strokes, schema, schema name) and its participants; no other table changes.
    """
    from nnfb.store.tables import schema_sha  # the one definition of a table's key

    _run_script(
        conn,
        """
        CREATE TABLE training_tables_v6 (
            table_key TEXT PRIMARY KEY,
            fingerprint TEXT NOT NULL,
            schema_sha TEXT NOT NULL,
            name TEXT,
            owner TEXT,
            created_at TEXT,
            n_strokes INTEGER,
            csv_zlib BLOB,
            schema_json TEXT,
            schema_name TEXT,
            CHECK (table_key = fingerprint || ':' || schema_sha)
        );
        CREATE TABLE training_participants_v6 (
            table_key TEXT,
            participant TEXT
        )
        """,
    )
    rows = conn.execute("SELECT fingerprint, schema_json FROM training_tables").fetchall()
    keys = {fingerprint: f"{fingerprint}:{schema_sha(schema_json)}" for fingerprint, schema_json in rows}
    conn.executemany(
        "INSERT INTO training_tables_v6 (table_key, fingerprint, schema_sha, name, owner, created_at, n_strokes, "
        "csv_zlib, schema_json, schema_name) SELECT ?, fingerprint, ?, name, owner, created_at, n_strokes, "
        "csv_zlib, schema_json, schema_name FROM training_tables WHERE fingerprint = ?",
        [(key, key.split(":", 1)[1], fingerprint) for fingerprint, key in keys.items()],
    )
    conn.executemany(
        "INSERT INTO training_participants_v6 (table_key, participant) "
        "SELECT ?, participant FROM training_participants WHERE fingerprint = ?",
        [(key, fingerprint) for fingerprint, key in keys.items()],
    )
    conn.executemany(
        "UPDATE audit SET object = ? WHERE action = 'store_table' AND object = ?",
        [(f"table:{key}", f"table:{fingerprint}") for fingerprint, key in keys.items()],
    )
    _run_script(
        conn,
        """
        DROP TABLE training_participants;
        DROP TABLE training_tables;
        ALTER TABLE training_tables_v6 RENAME TO training_tables;
        ALTER TABLE training_participants_v6 RENAME TO training_participants;
        CREATE INDEX training_tables_by_fingerprint ON training_tables (fingerprint);
        CREATE INDEX training_participants_by_table ON training_participants (table_key);
        CREATE INDEX training_participants_by_code ON training_participants (participant)
        """,
    )


# (version reached, step) in order; a database at version v runs every step whose version is above v.
MIGRATIONS: tuple[tuple[int, Callable[[sqlite3.Connection], None]], ...] = (
    (1, _migrate_to_1),
    (2, _migrate_to_2),
    (3, _migrate_to_3),
    (4, _migrate_to_4),
    (5, _migrate_to_5),
    (6, _migrate_to_6),
)


def migrate(conn: sqlite3.Connection, path: Path) -> None:
    """Bring the database at ``path`` (open as ``conn``) to :data:`SCHEMA_VERSION`."""
    if check_version(conn, path) == SCHEMA_VERSION:
        return
    # A rebuilt table is dropped and replaced: with foreign keys on, the DROP would delete every row that points
    # at it (strokes, runs). The pragma only takes effect outside a transaction; each step checks the keys itself.
    conn.execute("PRAGMA foreign_keys = OFF")
    try:
        while check_version(conn, path) != SCHEMA_VERSION:
            # One step per transaction, every check repeated inside it: another thread or process may have
            # created or migrated the file between the look above and our lock.
            with transaction(conn, path):
                version = check_version(conn, path)
                step = next((f for v, f in MIGRATIONS if v == version + 1), None)
                if step is not None:
                    step(conn)
                    broken = conn.execute("PRAGMA foreign_key_check").fetchone()
                    if broken is not None:
                        raise InputError(
                            f"{quote(str(path))} has rows that point at missing rows (table "
                            f"{broken[0]}); it cannot be upgraded. Restore it from a backup."
                        )
                    conn.execute(f"PRAGMA user_version = {version + 1}")
                    conn.execute(f"PRAGMA application_id = {APPLICATION_ID}")
    finally:
        conn.execute("PRAGMA foreign_keys = ON")


def check_version(conn: sqlite3.Connection, path: Path) -> int:
    """The file's schema version; :class:`InputError` for another program's database or a newer version."""
    where = quote(str(path))
    version = conn.execute("PRAGMA user_version").fetchone()[0]
    app_id = conn.execute("PRAGMA application_id").fetchone()[0]
    if app_id not in (0, APPLICATION_ID):
        raise InputError(
            f"{where} is an SQLite database of another program (application id {app_id}); "
            "give an nnfb session library or a new file name."
        )
    if version > SCHEMA_VERSION:
        raise InputError(
            f"{where} has session-library schema version {version}, newer than this nnfb "
            f"reads ({SCHEMA_VERSION}); upgrade nnfb."
        )
    if version == 0 and app_id == 0 and conn.in_transaction:
        # Only trusted inside the write transaction: outside it, a concurrent creator could commit between
        # reading the version and counting the tables.
        tables = conn.execute("SELECT COUNT(*) FROM sqlite_master WHERE type = 'table'").fetchone()[0]
        if tables:
            raise InputError(
                f"{where} is an SQLite database with tables of its own, not an nnfb session "
                "library; give a new file name to create one."
            )
    return int(version)
