"""The library's schema: created at the current version in WAL mode, foreign and newer files refused, and a
version-1 library migrated without losing data."""

from __future__ import annotations

import json
import sqlite3

import pytest

import nnfb.store as store_module
from nnfb import InputError
from nnfb.store import MIGRATIONS, SCHEMA_VERSION, SessionStore
from tests.nnfb.store.conftest import session_csv


def test_migrations_step_one_version_at_a_time_up_to_the_current_one():
    assert [version for version, _ in MIGRATIONS] == list(range(1, SCHEMA_VERSION + 1))


def test_created_on_first_use_in_wal_mode_at_the_current_version(db):
    assert not db.exists()
    store = SessionStore(db)
    assert store.list_sessions() == []
    assert db.is_file() and store.schema_version() == SCHEMA_VERSION
    with sqlite3.connect(db) as conn:
        assert conn.execute("PRAGMA journal_mode").fetchone()[0] == "wal"
        assert conn.execute("PRAGMA application_id").fetchone()[0] == store_module.APPLICATION_ID


def test_refuses_foreign_newer_and_non_databases(tmp_path):
    foreign = tmp_path / "foreign.db"
    with sqlite3.connect(foreign) as conn:
        conn.execute("CREATE TABLE customers (id INTEGER)")
    with pytest.raises(InputError, match="tables of its own"):
        SessionStore(foreign).list_sessions()
    newer = tmp_path / "newer.db"
    SessionStore(newer).list_sessions()
    with sqlite3.connect(newer) as conn:
        conn.execute(f"PRAGMA user_version = {SCHEMA_VERSION + 1}")
    with pytest.raises(InputError, match="newer than this nnfb"):
        SessionStore(newer).list_sessions()
    text = tmp_path / "notes.db"
    text.write_text("hello, this is not a database at all " * 50)
    with pytest.raises(InputError, match="not an SQLite database"):
        SessionStore(text).list_sessions()
    with pytest.raises(InputError, match="is a folder"):
        SessionStore(tmp_path).list_sessions()


# A frozen copy of the first schema (version 1), written by hand: the migration must keep data made with it.
V1_SCHEMA = """
CREATE TABLE trainees (id INTEGER PRIMARY KEY, code TEXT NOT NULL UNIQUE, created_at TEXT NOT NULL);
CREATE TABLE sessions (id INTEGER PRIMARY KEY, trainee_id INTEGER REFERENCES trainees(id) ON DELETE SET NULL,
  session_code TEXT NOT NULL, session_date TEXT, source_name TEXT NOT NULL, content_sha256 TEXT NOT NULL,
  imported_at TEXT NOT NULL, columns_json TEXT NOT NULL, features_json TEXT NOT NULL,
  UNIQUE (content_sha256, session_code, trainee_id));
CREATE INDEX sessions_by_hash ON sessions (content_sha256);
CREATE TABLE strokes (session_id INTEGER NOT NULL REFERENCES sessions(id) ON DELETE CASCADE,
  position INTEGER NOT NULL, stroke TEXT, time REAL, label INTEGER, values_json TEXT NOT NULL,
  PRIMARY KEY (session_id, position)) WITHOUT ROWID;
CREATE TABLE feedback_runs (id INTEGER PRIMARY KEY, session_id INTEGER NOT NULL REFERENCES sessions(id)
  ON DELETE CASCADE, methods_json TEXT NOT NULL, settings_json TEXT NOT NULL, method_params_json TEXT NOT NULL,
  model_id TEXT NOT NULL, nnfb_version TEXT NOT NULL, seed INTEGER, results_json TEXT NOT NULL,
  warnings_json TEXT NOT NULL, created_at TEXT NOT NULL);
PRAGMA user_version = 1;
"""


def test_migration_from_version_1_keeps_the_data(tmp_path):
    db = tmp_path / "v1.db"
    with sqlite3.connect(db) as conn:
        conn.executescript(V1_SCHEMA)
        conn.execute("INSERT INTO trainees VALUES (1, 'N07', '2024-01-01T00:00:00')")
        columns = ["participant", "session", "stroke", "time", "label", "drill_force", "duration"]
        conn.execute(
            "INSERT INTO sessions VALUES (1, 1, 'N07-S1', '2024-01-02', 'n07.csv', 'abc', '2024-01-02T10:00:00', ?, ?)",
            (json.dumps(columns), json.dumps(["drill_force", "duration"])),
        )
        conn.execute(
            "INSERT INTO sessions VALUES (2, NULL, 'lab', NULL, 'lab.csv', 'def', '2024-01-03T10:00:00', ?, ?)",
            (json.dumps(["stroke", "drill_force", "duration"]), json.dumps(["drill_force", "duration"])),
        )
        for i, (label, force) in enumerate([(0, 0.25), (1, 0.5), (0, 0.125)]):
            conn.execute(
                "INSERT INTO strokes VALUES (1, ?, ?, ?, ?, ?)",
                (i, str(i + 1), i * 1.5, label, json.dumps([force, 0.3 + i])),
            )
        conn.execute("INSERT INTO strokes VALUES (2, 0, '7', NULL, NULL, ?)", (json.dumps([0.9, 0.1]),))
        conn.execute(
            "INSERT INTO feedback_runs VALUES (1, 1, '[\"nnfb\"]', '{}', '{}', 'm1', '0.1.0', 3, '[]', "
            "'[]', '2024-01-02T11:00:00')"
        )
    store = SessionStore(db)
    assert store.schema_version() == SCHEMA_VERSION
    sessions = {s.id: s for s in store.list_sessions()}
    first = sessions[1]
    assert (first.trainee, first.session, first.date, first.source_name) == ("N07", "N07-S1", "2024-01-02", "n07.csv")
    assert (first.n_strokes, first.n_labelled, first.n_novice, first.n_runs) == (3, 3, 2, 1)
    assert first.novice_share == pytest.approx(2 / 3)
    assert (sessions[2].trainee, sessions[2].n_strokes, sessions[2].novice_share) == (None, 1, None)
    table = store.session_table(1)
    assert table.frame["drill_force"].tolist() == [0.25, 0.5, 0.125]
    assert table.frame["time"].tolist() == [0.0, 1.5, 3.0]
    assert table.labels.tolist() == [0, 1, 0]
    assert store.runs(1)[0].model_id == "m1"
    # The migrated database takes new imports like a fresh one.
    assert store.import_bytes(session_csv(1), "new.csv").created


# -- version 2 -> 3 ------------------------------------------------------------------------------------------------


def make_v2_library(db, raw: bytes, name: str = "course.csv", broken_session: bool = False) -> dict:
    """A version-2 library built with this code's migrations 1 and 2, holding ``raw`` the way version 2 stored it
    (one session per participant, strokes as JSON arrays) plus one feedback run; returns what was written."""
    import hashlib

    from nnfb.data import load_strokes
    from nnfb.store.migrations import MIGRATIONS

    table = load_strokes(raw, name=name)
    conn = sqlite3.connect(db, isolation_level=None)
    conn.execute("BEGIN")
    for _, step in MIGRATIONS[:2]:
        step(conn)
    conn.execute("PRAGMA user_version = 2")
    conn.execute(f"PRAGMA application_id = {store_module.APPLICATION_ID}")
    conn.execute("COMMIT")
    digest = hashlib.sha256(raw).hexdigest()
    written = {"sessions": [], "strokes": 0}
    features = list(table.feature_names)
    for code in dict.fromkeys(table.frame["participant"]):
        conn.execute("INSERT OR IGNORE INTO trainees (code, created_at) VALUES (?, '2024-01-01T00:00:00')", (code,))
        trainee_id = conn.execute("SELECT id FROM trainees WHERE code = ?", (code,)).fetchone()[0]
        part = table.frame[table.frame["participant"] == code]
        labels = table.labels[part.index.to_numpy()]
        session = part["session"].iloc[0]
        cursor = conn.execute(
            "INSERT INTO sessions (trainee_id, session_code, session_date, source_name, content_sha256, imported_at, "
            "columns_json, features_json, n_strokes, n_labelled, n_novice, schema_json) "
            "VALUES (?, ?, NULL, ?, ?, '2024-01-02T10:00:00.000+00:00', ?, ?, ?, ?, ?, NULL)",
            (
                trainee_id,
                session,
                name,
                digest,
                json.dumps(list(table.frame.columns)),
                json.dumps(features),
                len(part),
                len(part),
                int((labels == 0).sum()),
            ),
        )
        sid = cursor.lastrowid
        for i, (_, row) in enumerate(part.iterrows()):
            conn.execute(
                "INSERT INTO strokes VALUES (?, ?, ?, ?, ?, ?)",
                (
                    sid,
                    i,
                    row["stroke"],
                    float(row["time"]),
                    int(labels[i]),
                    json.dumps([float(row[f]) for f in features]),
                ),
            )
        written["sessions"].append((sid, code, session, len(part)))
        written["strokes"] += len(part)
    conn.execute(
        "INSERT INTO feedback_runs (session_id, methods_json, settings_json, method_params_json, model_id, "
        "nnfb_version, seed, results_json, warnings_json, created_at) VALUES (1, '[\"nnfb\"]', '{}', '{}', "
        "'m2', '0.1.0', 7, '[]', '[]', '2024-01-02T11:00:00')"
    )
    if broken_session:  # a row version 2 accepted but today's loader does not: a NaN feature value
        conn.execute(
            "INSERT INTO sessions (trainee_id, session_code, source_name, content_sha256, imported_at, "
            "columns_json, features_json, n_strokes) VALUES (NULL, 'odd', 'odd.csv', 'x', "
            "'2024-01-03T00:00:00', ?, ?, 1)",
            (json.dumps(["drill_force"]), json.dumps(["drill_force"])),
        )
        odd = conn.execute("SELECT MAX(id) FROM sessions").fetchone()[0]
        conn.execute("INSERT INTO strokes VALUES (?, 0, NULL, NULL, NULL, '[NaN]')", (odd,))
    conn.close()
    return written


def test_a_version_2_library_is_upgraded_with_every_row_kept(tmp_path):
    from nnfb.store import Actor
    from tests.nnfb.store.conftest import counts

    db = tmp_path / "v2.db"
    raw = session_csv(21, participants=("A1", "B2"), n=7)
    written = make_v2_library(db, raw)
    before = counts(db)
    with sqlite3.connect(db) as conn:
        old_strokes = conn.execute("SELECT * FROM strokes ORDER BY session_id, position").fetchall()
    store = SessionStore(db)
    assert store.schema_version() == SCHEMA_VERSION
    assert counts(db) == before
    with sqlite3.connect(db) as conn:
        assert conn.execute("SELECT * FROM strokes ORDER BY session_id, position").fetchall() == old_strokes
        assert conn.execute("PRAGMA foreign_key_check").fetchall() == []
    listed = store.list_sessions()
    assert [(s.id, s.trainee, s.session, s.n_strokes) for s in listed] == written["sessions"]
    assert all(s.owner is None and s.deleted_at is None and s.model_hash is None for s in listed)
    for s in listed:  # the fingerprint was filled from the stored strokes
        assert s.fingerprint == store.session_table(s.id).fingerprint
    assert store.runs(1)[0].model_id == "m2" and store.runs(1)[0].model_hash is None
    # The same strokes, saved with other line endings, are recognised as the migrated sessions ...
    crlf = raw.replace(b"\n", b"\r\n") + b"\r\n"
    again = store.import_bytes(crlf, "course again.csv")
    assert not again.created and again.session_ids == tuple(s[0] for s in written["sessions"])
    # ... while an educator's import is theirs: version 1's UNIQUE (file hash, session, trainee) no longer blocks it.
    theirs = store.import_bytes(raw, "course.csv", actor=Actor("alice"))
    assert theirs.created and len(theirs.created_ids) == 2
    # Strokes still point at the rebuilt sessions table: purging a migrated session removes its strokes.
    store.delete_session(1)
    store.purge_sessions([1])
    with sqlite3.connect(db) as conn:
        assert conn.execute("SELECT COUNT(*) FROM strokes WHERE session_id = 1").fetchone()[0] == 0
        assert conn.execute("SELECT COUNT(*) FROM feedback_runs").fetchone()[0] == 0


def test_a_failing_upgrade_leaves_the_version_2_file_as_it_was(tmp_path, monkeypatch):
    import nnfb.store.rows as rows_module
    from tests.nnfb.store.conftest import counts

    db = tmp_path / "v2.db"
    make_v2_library(db, session_csv(22, participants=("A1", "B2"), n=5))
    before = counts(db)
    calls = []

    def fail_on_second(conn, info):
        calls.append(info.id)
        if len(calls) == 2:
            raise RuntimeError("power cut during the upgrade")
        return real(conn, info)

    real = rows_module.read_table
    monkeypatch.setattr(rows_module, "read_table", fail_on_second)
    with pytest.raises(RuntimeError, match="power cut"):
        SessionStore(db).list_sessions()
    with sqlite3.connect(db) as conn:
        assert conn.execute("PRAGMA user_version").fetchone()[0] == 2
        assert "owner" not in [c[1] for c in conn.execute("PRAGMA table_info(sessions)")]
        assert conn.execute("SELECT name FROM sqlite_master WHERE name = 'audit'").fetchone() is None
    assert counts(db) == before
    monkeypatch.setattr(rows_module, "read_table", real)
    assert SessionStore(db).schema_version() == SCHEMA_VERSION and counts(db) == before


def test_a_version_2_row_the_loader_no_longer_accepts_is_kept_without_a_fingerprint(tmp_path):
    db = tmp_path / "v2.db"
    make_v2_library(db, session_csv(23, n=4), broken_session=True)
    store = SessionStore(db)
    sessions = {s.session: s for s in store.list_sessions()}
    assert sessions["odd"].fingerprint is None and sessions["S1"].fingerprint is not None


def test_a_version_3_library_is_upgraded_to_4_with_every_row_kept(tmp_path):
    from nnfb.store import Actor

    db = tmp_path / "v3.db"
    make_v2_library(db, session_csv(31, participants=("A1", "B2"), n=6))
    conn = sqlite3.connect(db, isolation_level=None)
    conn.execute("BEGIN")
    MIGRATIONS[2][1](conn)
    conn.execute("PRAGMA user_version = 3")
    conn.execute(
        "INSERT INTO educators (username, display_name, role, password_hash, created_at) "
        "VALUES ('alice', 'Alice', 'admin', NULL, '2025-01-01T00:00:00')"
    )
    conn.execute(
        "INSERT INTO audit (at, educator, action, object, detail_json) "
        "VALUES ('2025-01-01T00:00:00', 'alice', 'login', 'account:alice', '{\"ok\": true}')"
    )
    conn.execute("COMMIT")
    tables = [r[0] for r in conn.execute("SELECT name FROM sqlite_master WHERE type = 'table' ORDER BY name")]
    before = {t: sorted(map(repr, conn.execute(f"SELECT * FROM {t}"))) for t in tables}
    conn.close()
    store = SessionStore(db)
    assert store.schema_version() == SCHEMA_VERSION  # through 4 (and on)
    with sqlite3.connect(db) as conn:
        after = {t: sorted(map(repr, conn.execute(f"SELECT * FROM {t}"))) for t in tables}
        assert conn.execute("SELECT COUNT(*) FROM login_tokens").fetchone()[0] == 0
    assert after == before and sum(map(len, before.values())) >= 20
    assert store.account("alice").role == "admin" and len(store.list_sessions()) == 2
    assert store.actor_for_token("0" * 32 + ".1." + "0" * 64) is None
    token = store.issue_login_token(Actor("alice", "admin"))
    assert store.actor_for_token(token) == Actor("alice", "admin")


# -- versions 4 -> 5 -> 6: training tables ---------------------------------------------------------------------------

# Version 5's training tables, as migrations 3 and 5 made them: one table per fingerprint, participants by it.
V5_TABLES = """
DROP INDEX training_tables_by_fingerprint;
DROP INDEX training_participants_by_table;
DROP INDEX training_participants_by_code;
CREATE TABLE training_tables_v5 (fingerprint TEXT PRIMARY KEY, name TEXT, owner TEXT, created_at TEXT,
  n_strokes INTEGER, csv_zlib BLOB, schema_json TEXT, schema_name TEXT);
INSERT INTO training_tables_v5 SELECT fingerprint, name, owner, created_at, n_strokes, csv_zlib, schema_json,
  schema_name FROM training_tables;
CREATE TABLE training_participants_v5 (fingerprint TEXT, participant TEXT);
INSERT INTO training_participants_v5 SELECT t.fingerprint, p.participant FROM training_participants p
  JOIN training_tables t ON t.table_key = p.table_key;
UPDATE audit SET object = 'table:' || substr(object, 7, instr(substr(object, 7), ':') - 1)
  WHERE action = 'store_table';
DROP TABLE training_participants;
DROP TABLE training_tables;
ALTER TABLE training_tables_v5 RENAME TO training_tables;
ALTER TABLE training_participants_v5 RENAME TO training_participants;
CREATE INDEX training_participants_by_table ON training_participants (fingerprint);
CREATE INDEX training_participants_by_code ON training_participants (participant);
PRAGMA user_version = 5
"""


def layout(conn: sqlite3.Connection) -> dict[str, list]:
    """Every table's columns and every index's columns: what a version's migrations made of an empty file."""
    names = [r[0] for r in conn.execute("SELECT name FROM sqlite_master WHERE type = 'table' ORDER BY name")]
    indexes = conn.execute("SELECT name, tbl_name FROM sqlite_master WHERE type = 'index' AND sql IS NOT NULL")
    out = {t: [c[1:] for c in conn.execute(f"PRAGMA table_info({t})")] for t in names}
    out.update({f"index {n} on {t}": [c[2] for c in conn.execute(f"PRAGMA index_info({n})")] for n, t in indexes})
    return out


def as_version_5(db) -> None:
    """Rewrite the current library ``db`` as version 5 stored it (checked against migrations 1 to 5's layout)."""
    with sqlite3.connect(db, isolation_level=None) as conn:
        for statement in V5_TABLES.split(";"):
            conn.execute(statement)
        made = sqlite3.connect(":memory:", isolation_level=None)
        made.execute("BEGIN")
        for _, step in MIGRATIONS[:5]:
            step(made)
        assert layout(conn) == layout(made)
    conn.close()


def rows(db, *tables: str) -> dict[str, list[str]]:
    with sqlite3.connect(db) as conn:
        names = tables or [r[0] for r in conn.execute("SELECT name FROM sqlite_master WHERE type = 'table'")]
        out = {t: sorted(map(repr, conn.execute(f"SELECT * FROM {t}"))) for t in names}
    conn.close()
    return out


def test_a_version_4_library_is_upgraded_to_5_with_its_tables_and_models_kept(tmp_path, small_table, small_bundle):
    """Version 5 adds the schema file name of a training table (``schema_name``): an old library keeps every
    row, its training tables read back the same and its models load, and a table's schema name is unknown
    (``None``) until the table is stored again with its schema."""
    from dataclasses import replace

    from nnfb.schema import Schema

    db = tmp_path / "v4.db"
    table = replace(small_table, schema=Schema.infer(small_table.feature_names))
    store = SessionStore(db)
    kept = store.store_training_table(table, name="train.csv")
    model = store.store_model(small_bundle.save(tmp_path / "model"), training_fingerprint=table.fingerprint)
    assert store.import_bytes(session_csv(41), "s41.csv").created
    as_version_5(db)
    with sqlite3.connect(db) as conn:  # the same file as version 4 wrote it: no schema_name column
        conn.execute("ALTER TABLE training_tables DROP COLUMN schema_name")
        conn.execute("PRAGMA user_version = 4")
    conn.close()
    before = rows(db)
    conn = sqlite3.connect(db, isolation_level=None)  # migration 5 alone (the store goes on to the current one)
    conn.execute("BEGIN")
    MIGRATIONS[4][1](conn)
    conn.execute("PRAGMA user_version = 5")
    conn.execute("COMMIT")
    columns = [c[1] for c in conn.execute("PRAGMA table_info(training_tables)")]
    assert columns[-1] == "schema_name"
    old_columns = f"SELECT {', '.join(columns[:-1])} FROM training_tables"
    assert sorted(map(repr, conn.execute(old_columns))) == before["training_tables"]
    assert conn.execute("SELECT schema_name FROM training_tables").fetchall() == [(None,)]
    conn.close()
    after = rows(db)
    assert {t: r for t, r in after.items() if t != "training_tables"} == {
        t: r for t, r in before.items() if t != "training_tables"
    }
    assert sum(map(len, before.values())) >= 10
    store = SessionStore(db)
    assert store.schema_version() == SCHEMA_VERSION  # through 6 (and on)
    (listed,) = store.training_tables()
    assert (listed.key, listed.name, listed.schema_name) == (kept.key, "train.csv", None)
    back = store.training_table(kept.fingerprint)
    assert back.fingerprint == table.fingerprint and back.schema == table.schema
    assert [m.hash for m in store.list_models()] == [model.hash]
    assert store.load_model(model.hash).model_id == small_bundle.model_id
    # Stored again with its schema's file name (the educator uploads it again), the table remembers it.
    store.store_training_table(table, name="train.csv", schema_name="units.json")
    assert store.training_table_entry(kept.fingerprint).schema_name == "units.json"


def test_a_version_5_library_is_upgraded_to_6_with_every_table_and_model_kept(tmp_path, small_table, small_bundle):
    """Version 6 names a training table by its strokes and its schema (``table_key``): a version-5 library keeps
    every row of every table (its training tables' and participants' under the new key, the ``store_table``
    audit rows naming the table by it), each table reads back with its schema, each educator still uses the
    tables it stored, its models load and find their table, and the same strokes stored under another schema
    are then a second table."""
    from dataclasses import replace

    from nnfb.schema import Schema
    from nnfb.store import Actor, table_key

    alice, bob = Actor("alice"), Actor("bob")
    db = tmp_path / "v5.db"
    with_schema = replace(small_table, schema=Schema.infer(small_table.feature_names))
    plain = small_table.subset(list(range(600)), name="half.csv")  # other strokes, no schema
    store = SessionStore(db)
    kept = store.store_training_table(with_schema, name="train.csv", schema_name="units.json", actor=alice)
    store.store_training_table(with_schema, name="train.csv", actor=bob)  # the same content: kept once
    half = store.store_training_table(plain, actor=bob)
    model = store.store_model(small_bundle.save(tmp_path / "model"), training_fingerprint=kept.fingerprint)
    assert store.import_bytes(session_csv(51, participants=("P1", "P2")), "s51.csv", actor=alice).created
    as_version_5(db)
    before = rows(db)
    assert len(before["training_tables"]) == 2 and len(before["training_participants"]) == 8 + 8

    store = SessionStore(db)
    assert store.schema_version() == SCHEMA_VERSION == 6
    after = rows(db)
    changed = ("training_tables", "training_participants", "audit")
    assert {t: r for t, r in after.items() if t not in changed} == {t: r for t, r in before.items() if t not in changed}
    with sqlite3.connect(db) as conn:
        v5_columns = "fingerprint, name, owner, created_at, n_strokes, csv_zlib, schema_json, schema_name"
        assert sorted(map(repr, conn.execute(f"SELECT {v5_columns} FROM training_tables"))) == before["training_tables"]
        keys = dict(conn.execute("SELECT fingerprint, table_key FROM training_tables").fetchall())
        assert keys == {with_schema.fingerprint: table_key(with_schema), plain.fingerprint: table_key(plain)}
        participants = conn.execute(
            "SELECT t.fingerprint, p.participant FROM training_participants p JOIN training_tables t "
            "ON t.table_key = p.table_key"
        ).fetchall()
        assert sorted(map(repr, participants)) == before["training_participants"]
        audit = sorted(map(repr, conn.execute("SELECT * FROM audit WHERE action != 'store_table'")))
        objects = [r[0] for r in conn.execute("SELECT object FROM audit WHERE action = 'store_table' ORDER BY id")]
    conn.close()
    assert len(audit) == len(before["audit"]) - 3
    assert objects == [f"table:{kept.key}", f"table:{kept.key}", f"table:{half.key}"]
    assert store.training_table(kept.key).schema == with_schema.schema
    assert store.training_table(half.key).schema is None
    assert {t.key for t in store.training_tables(actor=bob)} == {kept.key, half.key}  # Bob's, as before
    assert [t.key for t in store.training_tables(actor=alice)] == [kept.key]
    assert store.training_table_entry(kept.key, actor=alice).schema_name == "units.json"
    assert store.load_model(model.hash).model_id == small_bundle.model_id
    assert store.model_training_table(model.hash).key == kept.key
    # The same strokes under another schema: a second table, the first one unchanged.
    first, *rest = with_schema.schema.features
    other = replace(with_schema, schema=Schema((replace(first, unit="cm"), *rest)))
    store.store_training_table(other, name="train.csv", schema_name="cm.json", actor=alice)
    assert {t.schema_name for t in store.training_tables(actor=alice)} == {"units.json", "cm.json"}
    assert store.training_table(kept.key).schema == with_schema.schema
