"""Educator decisions: accept / reject / edit the suggestion for one stroke, with a note, who and when; history
kept, the latest is current; an edit is the educator's own advice; CSV and JSON for reports and exports."""

from __future__ import annotations

import json
import sqlite3

import pandas as pd
import pytest

import nnfb.store.decisions as decisions_module
from nnfb import InputError
from nnfb.export import restore_cell
from nnfb.results import Change
from nnfb.store import Actor, SessionStore, decisions_csv
from tests.nnfb.store.conftest import Clock, rows_of, session_csv

ALICE = Actor("alice")


@pytest.fixture
def session(db):
    clock = Clock()
    store = SessionStore(db, clock=clock)
    (s,) = store.import_bytes(session_csv(4, n=10), "s.csv", actor=ALICE).sessions
    return store, s, clock


def test_the_latest_decision_per_stroke_is_current_and_history_is_kept(session):
    store, s, clock = session
    store.record_decision(s.id, 2, "accept", method="nnfb", note="  good advice  ", actor=ALICE)
    clock.advance(minutes=1)
    store.record_decision(s.id, 5, "reject", method="sv", actor=ALICE)
    clock.advance(minutes=1)
    edit = store.record_decision(
        s.id,
        2,
        "edit",
        method="nnfb",
        changes=[Change("drill_force", 0.3, 0.45)],
        note="a smaller step first",
        actor=ALICE,
    )
    current = store.decisions(s.id, actor=ALICE)
    assert [(d.position, d.action) for d in current] == [(2, "edit"), (5, "reject")]
    assert current[0] == edit and edit.stroke == "3"  # position 2 is the file's stroke 3
    assert (edit.suggested_by, edit.method, edit.educator) == ("educator", "nnfb", "alice")
    assert [c.to_dict() for c in edit.changes] == [{"feature": "drill_force", "from": 0.3, "to": 0.45}]
    history = store.decisions(s.id, history=True, actor=ALICE)
    assert [(d.position, d.action, d.note) for d in history] == [
        (2, "accept", "good advice"),
        (5, "reject", None),
        (2, "edit", "a smaller step first"),
    ]
    assert history[0].suggested_by == "nnfb" and history[0].created_at < history[2].created_at
    local = store.record_decision(s.id, 0, "accept", method="nnfb")  # by the local install
    assert local.educator is None


@pytest.mark.parametrize(
    "kwargs, match",
    [
        ({"position": 2, "action": "maybe", "method": "nnfb"}, "not one of"),
        ({"position": 2, "action": "accept"}, "which method"),
        ({"position": 10, "action": "accept", "method": "nnfb"}, "strokes 0 to 9"),
        ({"position": -1, "action": "accept", "method": "nnfb"}, "strokes 0 to 9"),
        ({"position": 2.5, "action": "accept", "method": "nnfb"}, "whole number"),
        ({"position": 2, "action": "edit"}, "at least one"),
        ({"position": 2, "action": "edit", "changes": [("pressure", 1, 2)]}, "not one of the session's features"),
        ({"position": 2, "action": "edit", "changes": [("drill_force", 1, float("nan"))]}, "finite"),
        ({"position": 2, "action": "edit", "changes": [("drill_force", 1, 2), ("drill_force", 1, 3)]}, "once"),
        ({"position": 2, "action": "accept", "method": "nnfb", "changes": [("drill_force", 1, 2)]}, "Only an edit"),
        ({"position": 2, "action": "accept", "method": "<b>x</b>"}, "method name"),
        ({"position": 2, "action": "accept", "method": "nnfb", "note": "x" * 4001}, "at most 4,000"),
    ],
)
def test_bad_decisions_are_refused_and_store_nothing(session, db, kwargs, match):
    store, s, _ = session
    before = rows_of(db, "audit")
    with pytest.raises(InputError, match=match):
        store.record_decision(s.id, actor=ALICE, **kwargs)
    assert rows_of(db, "decisions") == 0 and rows_of(db, "audit") == before


def test_a_decision_and_its_audit_row_are_one_transaction(session, db, monkeypatch):
    store, s, _ = session
    before = rows_of(db, "audit")

    def broken(conn, session_id, history):
        raise RuntimeError("crash after the insert")

    monkeypatch.setattr(decisions_module, "select_decisions", broken)
    with pytest.raises(RuntimeError, match="crash"):
        store.record_decision(s.id, 1, "accept", method="nnfb", actor=ALICE)
    assert rows_of(db, "decisions") == 0 and rows_of(db, "audit") == before
    monkeypatch.undo()
    store.record_decision(s.id, 1, "accept", method="nnfb", actor=ALICE)
    with sqlite3.connect(db) as conn:
        action, obj, detail = conn.execute("SELECT action, object, detail_json FROM audit ORDER BY id DESC").fetchone()
    assert (action, obj, json.loads(detail)["action"]) == ("decision", f"session:{s.id}", "accept")


def test_decisions_export_as_csv_and_json(session):
    store, s, _ = session
    store.record_decision(
        s.id,
        1,
        "edit",
        changes=[{"feature": "duration", "from": 0.5, "to": 0.25}],
        note="=cmd|' /C calc'!A0",
        actor=ALICE,
    )
    store.record_decision(s.id, 3, "reject", method="nnfb", actor=ALICE)
    found = store.decisions(s.id, actor=ALICE)
    frame = pd.read_csv(pd.io.common.StringIO(decisions_csv(found)), dtype=str, keep_default_na=False)
    assert list(frame["action"]) == ["edit", "reject"] and list(frame["suggested_by"]) == ["educator", "nnfb"]
    assert frame["changes"][0] == "duration: 0.5 -> 0.25"
    assert frame["note"][0].startswith("'=") and restore_cell(frame["note"][0]) == "=cmd|' /C calc'!A0"
    columns = "id,session_id,position,stroke,action,suggested_by,method,changes,note,educator,created_at"
    assert ",".join(frame.columns) == columns  # the CSV's header
    records = json.loads(json.dumps([d.to_dict() for d in found]))
    assert records[0]["changes"] == [{"feature": "duration", "from": 0.5, "to": 0.25}]
    assert ",".join(records[0]) == columns  # the JSON's keys: the same, in the same order


def test_purging_a_session_removes_its_decisions(session, db):
    store, s, _ = session
    store.record_decision(s.id, 1, "accept", method="nnfb", actor=ALICE)
    store.delete_session(s.id, actor=ALICE)
    assert rows_of(db, "decisions") == 1
    store.purge_sessions([s.id])
    assert rows_of(db, "decisions") == 0
