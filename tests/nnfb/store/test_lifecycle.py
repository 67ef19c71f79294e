"""Recoverable delete, restore within the retention period, purge, and erasing a trainee completely."""

from __future__ import annotations

import json
import sqlite3

import pandas as pd
import pytest

from nnfb import InputError, train_bundle, validate_frame
from nnfb.store import Actor, SessionStore
from tests.conftest import make_table
from tests.nnfb.store.conftest import Clock, counts, rows_of, session_csv
from tests.nnfb.store.helpers import nnfb_run

ALICE, BOB, ADMIN = Actor("alice"), Actor("bob"), Actor("root", "admin")


@pytest.fixture
def clocked(db):
    clock = Clock()
    return SessionStore(db, clock=clock), clock


def test_a_deleted_session_is_hidden_everywhere_and_restorable(clocked, db):
    store, clock = clocked
    (s, other) = store.import_bytes(session_csv(1, participants=("T1", "T2"), n=6), "x.csv", actor=ALICE).sessions
    deleted = store.delete_session(s.id, actor=ALICE)
    assert (deleted.deleted_by, deleted.deleted_at) == ("alice", clock.now.isoformat(timespec="milliseconds"))
    assert [x.id for x in store.list_sessions(actor=ALICE)] == [other.id]
    assert store.trainees(actor=ALICE) == ["T2"] and store.trainees() == ["T2"]
    assert store.feature_values([s.id], ["drill_force"], actor=ALICE) == {}
    for call in (store.get_session, store.session_table, store.session_frame, store.runs, store.decisions):
        with pytest.raises(InputError, match="no stored session"):
            call(s.id, actor=ALICE)
    assert counts(db)[1:3] == (2, 12)  # nothing is removed yet
    assert store.purge_date(deleted) == (clock.now + store.retention).isoformat(timespec="milliseconds")
    clock.advance(days=29)
    assert store.purge_expired() == []
    restored = store.restore_session(s.id, actor=ALICE)
    assert restored.deleted_at is None and store.session_table(s.id, actor=ALICE).fingerprint == s.fingerprint


def test_after_the_retention_period_it_cannot_be_restored_and_is_purged(clocked, db, small_bundle):
    store, clock = clocked
    (s,) = store.import_bytes(session_csv(2, n=6), "x.csv").sessions
    store.save_run(s.id, nnfb_run(small_bundle, store, s.id))
    store.record_decision(s.id, 0, "accept", method="nnfb")
    store.delete_session(s.id)
    clock.advance(days=30, seconds=1)
    with pytest.raises(InputError, match="past the retention period"):
        store.restore_session(s.id)
    assert store.purge_expired() == [s.id]
    assert counts(db) == (0, 0, 0, 0) and rows_of(db, "decisions") == 0
    purge = store.audit_log(action="purge")[0]
    assert purge.detail == {"sessions": [s.id], "reason": "past the retention period"}


def test_the_retention_period_comes_from_the_environment(db, monkeypatch):
    monkeypatch.setenv("NNFB_RETENTION_DAYS", "7")
    assert SessionStore(db).retention.days == 7
    monkeypatch.setenv("NNFB_RETENTION_DAYS", "a week")
    with pytest.raises(InputError, match="NNFB_RETENTION_DAYS='a week'"):
        SessionStore(db).retention  # noqa: B018
    monkeypatch.delenv("NNFB_RETENTION_DAYS")
    assert SessionStore(db).retention.days == 30 and SessionStore(db, retention_days=0).retention.days == 0


def test_an_educator_purges_only_their_own_expired_sessions_and_admins_purge_on_demand(clocked):
    store, clock = clocked
    (a,) = store.import_bytes(session_csv(3, n=4), "a.csv", actor=ALICE).sessions
    (b,) = store.import_bytes(session_csv(4, n=4), "b.csv", actor=BOB).sessions
    store.delete_session(a.id, actor=ALICE)
    store.delete_session(b.id, actor=BOB)
    clock.advance(days=31)
    assert store.purge_expired(actor=ALICE) == [a.id]
    assert [s.id for s in store.deleted_sessions(actor=ADMIN)] == [b.id]
    (c,) = store.import_bytes(session_csv(5, n=4), "c.csv", actor=BOB).sessions
    with pytest.raises(InputError, match="no deleted session"):
        store.purge_sessions([c.id], actor=ADMIN)  # only deleted sessions are purged
    store.delete_session(c.id, actor=BOB)
    assert store.purge_sessions([c.id, b.id], actor=ADMIN) == [b.id, c.id]
    assert store.deleted_sessions(actor=ADMIN) == []


def test_restore_is_refused_when_the_strokes_were_imported_again(clocked):
    store, _ = clocked
    raw = session_csv(6, n=4)
    (s,) = store.import_bytes(raw, "a.csv").sessions
    store.delete_session(s.id)
    (again,) = store.import_bytes(raw, "a.csv").sessions
    with pytest.raises(InputError, match=f"session {again.id} holds the same strokes"):
        store.restore_session(s.id)


def erasure_library(db, tmp_path):
    """Two educators' sessions of trainees N01 and N02 (runs, decisions), a training table with both, a model
    trained on it, one trained on another table, and a session reviewed with each model."""
    store = SessionStore(db)
    train = make_table(400, seed=3, n_participants=4)  # participants E00, E01, N02, N03
    frame = train.frame.copy()
    frame.loc[frame["participant"] == "N03", "participant"] = "N01"
    train = validate_frame(frame, name="centre.csv")
    other = make_table(300, seed=4, n_participants=4)
    other = validate_frame(other.frame[other.frame["participant"] != "N02"].reset_index(drop=True), name="o.csv")
    fit = {"nn": {"hidden_size": 8, "max_epochs": 5}}
    models = []
    for table, name in ((train, "with"), (other, "without")):
        bundle = train_bundle(table, params=fit, random_state=0)
        folder = bundle.save(tmp_path / name)
        stored_table = store.store_training_table(table, actor=ALICE)
        models.append((store.store_model(folder, training_fingerprint=stored_table.fingerprint, actor=ALICE), bundle))
    sessions = store.import_bytes(
        session_csv(7, participants=("N01", "N02"), n=5), "n01 course.csv", actor=ALICE
    ).sessions
    (bobs,) = store.import_bytes(
        session_csv(8, participants=("N01",), sessions=("S9",), n=5), "bob.csv", actor=BOB
    ).sessions
    n01, n02 = sessions
    for s, (model, bundle) in ((n01, models[0]), (n02, models[0])):
        store.save_run(s.id, nnfb_run(bundle, store, s.id, actor=ALICE), model_hash=model.hash, actor=ALICE)
        store.record_decision(
            s.id, 1, "edit", changes=[("drill_force", 0.3, 0.5)], note="N01 pressed hard", actor=ALICE
        )
    store.delete_session(bobs.id, actor=BOB)  # in the bin: erased too
    return store, train, models, n01, n02, bobs


def test_erasing_a_trainee_removes_every_trace_of_them(db, tmp_path):
    store, train, models, n01, n02, bobs = erasure_library(db, tmp_path)
    with pytest.raises(InputError, match="Only an administrator"):
        store.erase_trainee("N01", actor=ALICE)
    store.delete_session(n02.id, actor=ALICE)  # audit rows naming another trainee, which must stay as they are
    store.restore_session(n02.id, actor=ALICE)
    report = store.erase_trainee("N01", actor=ADMIN)
    assert report.to_dict() == {
        "sessions": 2,
        "runs": 1,
        "decisions": 1,
        "tables_rewritten": 1,
        "tables_removed": 0,
        "models_deleted": 1,
        "sessions_unlinked": 1,
    }
    # Their sessions (both owners, in the bin too), runs and decisions are gone; N02's remain.
    assert [s.trainee for s in store.list_sessions(actor=ADMIN)] == ["N02"]
    assert store.deleted_sessions(actor=ADMIN) == [] and "N01" not in store.trainees(actor=ADMIN)
    assert rows_of(db, "feedback_runs") == 1 and rows_of(db, "decisions") == 1
    # The training table is rewritten without them, under a new fingerprint, keeping its name and owner.
    tables = store.training_tables(actor=ADMIN)
    rewritten = next(t for t in tables if t.name == "centre.csv")
    assert rewritten.fingerprint != train.fingerprint and "N01" not in rewritten.participants
    kept = store.training_table(rewritten.fingerprint, actor=ALICE)
    expected = train.frame[train.frame["participant"] != "N01"].reset_index(drop=True)
    pd.testing.assert_frame_equal(kept.frame, expected)
    with pytest.raises(InputError, match="no stored training table"):
        store.training_table(train.fingerprint, actor=ADMIN)
    # The model learned from their data is deleted; the other stays. N02's session was reviewed with the deleted one.
    assert [m.hash for m in store.list_models(actor=ADMIN)] == [models[1][0].hash]
    assert rows_of(db, "model_files") == len(models[1][0].files)
    gone = store.session_model(n02.id, actor=ALICE)
    assert gone.status == "gone" and "no longer stored" in gone.message
    # The audit holds no trace of the code, of their file names or of notes; one row records the erasure.
    dump = json.dumps([e.to_dict() for e in store.audit_log(actor=ADMIN)])
    assert "N01" not in dump and "n01 course.csv" not in dump and "pressed hard" not in dump
    erase = store.audit_log(action="erase_trainee", actor=ADMIN)[0]
    assert (erase.educator, erase.object, erase.detail) == ("root", "trainee", report.to_dict())
    assert [e.detail["trainee"] for e in store.audit_log(action="restore", actor=ADMIN)] == ["N02"]
    with sqlite3.connect(db) as conn:
        everything = "\n".join(
            str(r)
            for t in ("sessions", "trainees", "strokes", "decisions", "feedback_runs", "training_participants", "audit")
            for r in conn.execute(f"SELECT * FROM {t}")
        )
    assert "N01" not in everything
    with pytest.raises(InputError, match="Nothing is stored about trainee 'N01'"):
        store.erase_trainee("N01")


def test_erasing_the_only_trainee_of_a_table_removes_the_table_and_models_that_list_them(db, tmp_path):
    store = SessionStore(db)
    frame = make_table(120, seed=5, n_participants=2).frame
    frame["participant"] = "SOLO"
    table = validate_frame(frame, name="solo.csv")
    store.store_training_table(table)
    # A model whose training table was never stored: its metadata lists who it was trained on.
    bundle = train_bundle(table, params={"nn": {"hidden_size": 8, "max_epochs": 5}}, random_state=0)
    store.store_model(bundle.save(tmp_path / "solo_model"))
    report = store.erase_trainee("SOLO")
    assert (report.tables_removed, report.tables_rewritten, report.models_deleted) == (1, 0, 1)
    assert store.training_tables() == [] and store.list_models() == []
    assert rows_of(db, "training_participants") == 0
