"""Stored models and training tables: bundles kept by content and checked file by file when read back, training
tables given back equal, and the model each session was reviewed with (or the message when it is gone)."""

from __future__ import annotations

import hashlib
import os
import shutil
import sqlite3

import numpy as np
import pandas as pd
import pytest

from nnfb import BundleError, InputError, ModelBundle
from nnfb.store import Actor, ModelNotStoredError, SessionStore, bundle_hash
from tests.nnfb.store.conftest import Clock, session_csv
from tests.nnfb.store.helpers import nnfb_run

ALICE, BOB = Actor("alice"), Actor("bob")


@pytest.fixture
def bundle_dir(saved_bundle, tmp_path):
    copy = tmp_path / "model"
    shutil.copytree(saved_bundle, copy)
    return copy


def test_a_bundle_is_stored_by_content_and_loaded_back_checked(db, bundle_dir, small_bundle, small_table):
    store = SessionStore(db)
    stored = store.store_model(bundle_dir, training_fingerprint=small_table.fingerprint, actor=ALICE)
    files = {p.name: p.read_bytes() for p in bundle_dir.iterdir()}
    assert stored.hash == bundle_hash(files) and stored.model_id == small_bundle.model_id
    assert {(n, h) for n, h, _ in stored.files} == {(n, hashlib.sha256(c).hexdigest()) for n, c in files.items()}
    assert store.model_files(stored.hash, actor=ALICE) == files
    loaded = store.load_model(stored.hash, actor=ALICE)
    X = small_table.X[:20]
    np.testing.assert_allclose(loaded.expert_probability(X), small_bundle.expert_probability(X))
    out = store.extract_model(stored.hash, db.parent / "extracted", actor=ALICE)
    assert {p.name: p.read_bytes() for p in out.iterdir()} == files
    with pytest.raises(InputError, match="exists already"):
        store.extract_model(stored.hash, out, actor=ALICE)
    assert [m.hash for m in store.list_models(actor=ALICE)] == [stored.hash]
    assert store.find_model(small_bundle.model_id, actor=ALICE).hash == stored.hash
    assert store.find_model("no-such-id", actor=ALICE) is None
    assert store.list_models(actor=BOB) == [] and store.find_model(small_bundle.model_id, actor=BOB) is None
    with pytest.raises(ModelNotStoredError, match="no stored model"):
        store.load_model(stored.hash, actor=BOB)


def test_the_same_content_stored_by_two_educators_is_kept_once_and_usable_by_both(db, bundle_dir, small_table):
    clock = Clock()
    store = SessionStore(db, clock=clock)
    first = store.store_model(bundle_dir, actor=ALICE)
    alices_table = store.store_training_table(small_table, actor=ALICE)
    clock.advance(hours=1)
    second = store.store_model(bundle_dir, actor=BOB)
    bobs_table = store.store_training_table(small_table, actor=BOB)
    # Bob is not told that, or when, Alice stored the same content: he sees himself as its owner, at his time.
    assert first.hash == second.hash and (second.owner, second.created_at) == (
        "bob",
        clock.now.isoformat(timespec="milliseconds"),
    )
    assert (bobs_table.owner, bobs_table.created_at) == ("bob", second.created_at)
    assert first.created_at == alices_table.created_at < second.created_at
    assert store.get_model(first.hash, actor=Actor("root", "admin")).owner == "alice"
    assert store.training_table(bobs_table.fingerprint, actor=BOB).fingerprint == small_table.fingerprint
    with sqlite3.connect(db) as conn:
        assert conn.execute("SELECT COUNT(*) FROM models").fetchone()[0] == 1
    assert store.load_model(first.hash, actor=BOB).model_id == first.model_id


def test_a_stored_bundle_loads_on_another_installation_the_library_being_its_trust_root(
    db, bundle_dir, small_table, monkeypatch, tmp_path
):
    store = SessionStore(db)
    stored = store.store_model(bundle_dir)
    monkeypatch.setenv("NNFB_SECRET_FILE", str(tmp_path / "another-installation.key"))
    with pytest.raises(BundleError, match="saved by another nnfb installation"):
        ModelBundle.load(bundle_dir)  # the folder itself needs trust-model here
    loaded = SessionStore(db).load_model(stored.hash)  # the library checked every file against its own hashes
    assert loaded.model_id == stored.model_id and len(loaded.expert_probability(small_table.X[:5])) == 5


def test_a_changed_stored_file_is_a_clear_bundle_error(db, bundle_dir):
    store = SessionStore(db)
    stored = store.store_model(bundle_dir)
    with sqlite3.connect(db) as conn:
        conn.execute(
            "UPDATE model_files SET content = ? WHERE model_hash = ? AND name = 'metadata.json'",
            (b'{"format": "edited"}', stored.hash),
        )
    with pytest.raises(BundleError, match="corrupt: 'metadata.json' does not match the hash"):
        store.load_model(stored.hash)


def test_only_a_valid_flat_bundle_is_stored(db, bundle_dir, tmp_path):
    store = SessionStore(db)
    broken = tmp_path / "broken"
    shutil.copytree(bundle_dir, broken)
    weights = next(p for p in sorted(broken.iterdir()) if p.suffix in (".pt", ".npz"))
    weights.write_bytes(weights.read_bytes()[:-1] + b"!")  # the loader's hash check refuses it
    with pytest.raises(BundleError):
        store.store_model(broken)
    linked = tmp_path / "linked"
    shutil.copytree(bundle_dir, linked)
    os.symlink("/etc/passwd", linked / "extra.txt")
    with pytest.raises(BundleError, match="a link or a folder"):
        store.store_model(linked)
    with pytest.raises(BundleError, match="no metadata.json"):
        store.store_model(tmp_path)
    assert store.list_models() == []
    with sqlite3.connect(db) as conn:
        assert conn.execute("SELECT COUNT(*) FROM model_files").fetchone()[0] == 0


def test_a_training_table_comes_back_equal(db, small_table):
    store = SessionStore(db)
    stored = store.store_training_table(small_table, name="train.csv", actor=ALICE)
    assert (stored.fingerprint, stored.n_strokes, stored.name) == (
        small_table.fingerprint,
        len(small_table),
        "train.csv",
    )
    assert stored.participants == tuple(sorted(set(small_table.frame["participant"])))
    back = store.training_table(stored.fingerprint, actor=ALICE)
    assert back.fingerprint == small_table.fingerprint
    pd.testing.assert_frame_equal(back.frame, small_table.frame)
    np.testing.assert_array_equal(back.labels, small_table.labels)
    assert back.feature_names == small_table.feature_names
    assert [t.fingerprint for t in store.training_tables(actor=ALICE)] == [stored.fingerprint]
    assert store.training_tables(actor=BOB) == []
    with pytest.raises(InputError, match="no stored training table"):
        store.training_table(stored.fingerprint, actor=BOB)
    with sqlite3.connect(db) as conn:
        conn.execute("UPDATE training_tables SET csv_zlib = ?", (b"not zlib",))
    with pytest.raises(InputError, match="is corrupt"):
        store.training_table(stored.fingerprint, actor=ALICE)


def test_the_sample_schema_survives_a_stored_training_table(db):
    from nnfb import load_strokes
    from tests.conftest import SAMPLE

    table = load_strokes(SAMPLE / "sessions" / "expert03_session7.csv", schema=SAMPLE / "schema.json")
    store = SessionStore(db)
    back = store.training_table(store.store_training_table(table).fingerprint)
    assert back.fingerprint == table.fingerprint and back.schema == table.schema


def test_a_session_remembers_its_model_and_says_when_it_is_gone(db, bundle_dir, small_bundle, small_table):
    store = SessionStore(db)
    (s,) = store.import_bytes(session_csv(3, n=10), "s.csv", actor=ALICE).sessions
    none = store.session_model(s.id, actor=ALICE)
    assert none.status == "none" and "No model is recorded" in none.message
    with pytest.raises(ModelNotStoredError):
        store.set_session_model(s.id, "0" * 64, actor=ALICE)
    table = store.store_training_table(small_table, name="train.csv", actor=ALICE)
    model = store.store_model(bundle_dir, training_fingerprint=table.fingerprint, actor=ALICE)
    run = nnfb_run(small_bundle, store, s.id, actor=ALICE)
    store.save_run(s.id, run, model_hash=model.hash, actor=ALICE)  # the run records its model, and so does the session
    assert store.runs(s.id, actor=ALICE)[0].model_hash == model.hash
    linked = store.session_model(s.id, actor=ALICE)
    assert (linked.status, linked.model.hash, linked.training_table.name, linked.message) == (
        "stored",
        model.hash,
        "train.csv",
        None,
    )
    assert store.load_model(linked.model_hash, actor=ALICE).model_id == small_bundle.model_id
    with sqlite3.connect(db) as conn:  # the model is removed (e.g. by an erasure)
        conn.execute("PRAGMA foreign_keys = ON")
        conn.execute("DELETE FROM models")
    gone = store.session_model(s.id, actor=ALICE)
    assert gone.status == "gone" and gone.model_id == small_bundle.model_id
    assert gone.message == (
        f"The model this session was reviewed with ({small_bundle.model_id}) is no longer "
        "stored; retrain from its training data or choose another model."
    )
    with pytest.raises(ModelNotStoredError, match="choose another model"):
        store.load_model(gone.model_hash, actor=ALICE)
    store.set_session_model(s.id, None, actor=ALICE)
    assert store.session_model(s.id, actor=ALICE).status == "none"
