"""The audit: every import, delete, restore, purge, decision, stored model or table, account change, login and
erasure writes one row (who, when, what, which object, detail) in the same transaction as the change."""

from __future__ import annotations

import pytest

from nnfb.store import Actor, SessionStore
from nnfb.store.base import StoreBase
from tests.nnfb.store.conftest import Clock, counts, session_csv

ALICE, ADMIN = Actor("alice"), Actor("root", "admin")


def test_every_change_writes_one_audit_row(db, saved_bundle, small_table, fast_hashing):
    clock = Clock()
    store = SessionStore(db, clock=clock)
    (s,) = store.import_bytes(session_csv(1, n=5), "a.csv", actor=ALICE).sessions
    store.record_decision(s.id, 0, "reject", method="nnfb", actor=ALICE)
    store.delete_session(s.id, actor=ALICE)
    store.restore_session(s.id, actor=ALICE)
    store.delete_session(s.id, actor=ALICE)
    store.purge_sessions([s.id], actor=ADMIN)
    model = store.store_model(saved_bundle, actor=ALICE)
    table = store.store_training_table(small_table, actor=ALICE)
    store.create_account("bob", "correct horse", actor=ADMIN)
    store.set_password("bob", "battery staple", actor=ADMIN)
    assert store.verify_login("bob", "wrong password") is None
    assert store.verify_login("bob", "battery staple") == Actor("bob")
    store.remove_account("bob", actor=ADMIN)
    store.import_bytes(session_csv(2, participants=("Z9",), n=4), "z.csv")
    store.erase_trainee("Z9", actor=ADMIN)
    rows = list(reversed(store.audit_log(actor=ADMIN)))
    assert [(e.educator, e.action, e.object) for e in rows] == [
        ("alice", "import", f"sessions:{s.id}"),
        ("alice", "decision", f"session:{s.id}"),
        ("alice", "delete", f"session:{s.id}"),
        ("alice", "restore", f"session:{s.id}"),
        ("alice", "delete", f"session:{s.id}"),
        ("root", "purge", f"sessions:{s.id}"),
        ("alice", "store_model", f"model:{model.hash}"),
        ("alice", "store_table", f"table:{table.key}"),  # strokes and schema: fingerprint:schema sha
        ("root", "account_add", "account:bob"),
        ("root", "account_password", "account:bob"),
        ("bob", "login", "account:bob"),
        ("bob", "login", "account:bob"),
        ("root", "account_remove", "account:bob"),
        (None, "import", f"sessions:{s.id + 1}"),
        ("root", "erase_trainee", "trainee"),
    ]
    assert [e.detail["ok"] for e in rows if e.action == "login"] == [False, True]
    assert rows[0].detail == {"source": "a.csv", "created": [s.id], "existing": [], "strokes": 5}
    assert rows[0].at == clock.now.isoformat(timespec="milliseconds")
    assert store.audit_log(actor=ADMIN, action="delete", limit=1)[0].id == rows[4].id
    details = str([e.detail for e in rows])
    assert "battery" not in details and "horse" not in details and "scrypt" not in details


def test_a_change_whose_audit_row_fails_is_not_made(db, monkeypatch):
    store = SessionStore(db)
    (s,) = store.import_bytes(session_csv(3, n=5), "a.csv").sessions
    before = counts(db)

    def broken(self, *args, **kwargs):
        raise RuntimeError("audit unavailable")

    monkeypatch.setattr(StoreBase, "_audit", broken)
    with pytest.raises(RuntimeError, match="audit unavailable"):
        store.delete_session(s.id)
    with pytest.raises(RuntimeError, match="audit unavailable"):
        store.import_bytes(session_csv(4, n=5), "b.csv")
    monkeypatch.undo()
    assert store.get_session(s.id).deleted_at is None and counts(db) == before
