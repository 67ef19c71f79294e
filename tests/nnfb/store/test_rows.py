"""Tables to rows: dates in file names, and the content id of a table imported without one."""

from __future__ import annotations

import sqlite3
from dataclasses import fields

import pandas as pd

from nnfb.data import validate_frame
from nnfb.store import Decision, SessionStore, StoredSession, date_from_name, decisions, rows
from nnfb.store.connection import named_rows
from tests.nnfb.store.conftest import session_csv


def test_dates_found_in_file_names():
    assert date_from_name("n13_2024-03-01.csv") == "2024-03-01"
    assert date_from_name("n13_2024-13-01.csv") is None
    assert date_from_name("novice13_session1.csv") is None


def test_a_table_without_a_source_hash_is_recorded_and_recognised_by_its_fingerprint(db):
    # Schema version 3 replaced the old frame hash: a table handed over without file bytes is identified by
    # StrokeTable.fingerprint, like every other import.
    frame = pd.DataFrame(
        {
            "participant": ["P1", "P1"],
            "stroke": [1, 2],
            "label": ["expert", "novice"],
            "drill_force": [0.25, 0.5],
            "duration": [0.3, 0.4],
        }
    )
    table = validate_frame(frame, name="t.csv")
    assert not table.content_hash
    store = SessionStore(db)
    first = store.import_table(table, "t.csv")
    assert first.content_sha256 == table.fingerprint
    assert first.sessions[0].fingerprint == store.session_table(first.session_ids[0]).fingerprint
    again = store.import_table(table, "again.csv")
    assert not again.created and again.session_ids == first.session_ids


def test_named_rows_gives_each_value_under_its_column_name():
    with sqlite3.connect(":memory:") as conn:
        rows = named_rows(conn, "SELECT 1 AS one, 'x' AS two UNION ALL SELECT ?, ?", (2, None))
        assert rows == [{"one": 1, "two": "x"}, {"one": 2, "two": None}]
        assert [list(r) for r in rows] == [["one", "two"], ["one", "two"]]
        assert named_rows(conn, "SELECT 1 AS one WHERE 0") == []


def test_the_session_and_decision_queries_name_every_field_of_their_records(db):
    # A field the query forgot would silently take its default; a misspelt one would not be a field.
    store = SessionStore(db)
    s = store.import_bytes(session_csv(3), "n3.csv").sessions[0]
    store.record_decision(s.id, 1, "edit", changes=[("drill_force", 0.2, 0.3)], note="firmer")
    with sqlite3.connect(db) as conn:
        session_row = named_rows(
            conn, f"SELECT {rows._SESSION_COLUMNS} FROM sessions s LEFT JOIN trainees t ON t.id = s.trainee_id"
        )[0]
        decision_row = named_rows(
            conn, f"SELECT {decisions._COLUMNS} FROM decisions d LEFT JOIN strokes st ON st.session_id = d.session_id"
        )[0]
    assert list(session_row) == [f.name for f in fields(StoredSession)]
    assert list(decision_row) == [f.name for f in fields(Decision)]
    assert store.get_session(s.id) == s and store.decisions(s.id)[0].changes[0].to_value == 0.3
