"""The same strokes under two schemas are two training tables: the library kept a table once by its strokes'
fingerprint, so an educator who uploaded ``train.csv`` with schema A, then the same ``train.csv`` with a corrected
schema B (other units, a metric frozen), got back schema A (and A's file name) from the library after a restart.
A table is now named by its strokes and its schema (:func:`nnfb.store.table_key`)."""

from __future__ import annotations

from dataclasses import replace

import pytest

from nnfb import FeatureSpec, InputError, Schema
from nnfb.bundle import train_bundle
from nnfb.store import Actor, SessionStore, table_key

ALICE = Actor("alice", "educator")
BOB = Actor("bob", "educator")


def under_schema(table, **changes):
    """``table``'s strokes under a schema of its own (``changes`` per feature name: FeatureSpec fields)."""
    specs = [FeatureSpec(n, **changes.get(n, {})) for n in table.feature_names]
    return replace(table, schema=Schema(tuple(specs)))


@pytest.fixture(scope="module")
def pair(small_table):
    """The same strokes under schema A (stroke length in mm) and schema B (in cm, drill force frozen)."""
    strokes = small_table.subset(list(range(400)), name="train.csv")
    a = under_schema(strokes, stroke_length={"unit": "mm"})
    b = under_schema(strokes, stroke_length={"unit": "cm"}, drill_force={"mutable": False})
    assert a.fingerprint == b.fingerprint and a.schema != b.schema
    return a, b


def tiny_bundle(table):
    return train_bundle(table, kinds=("nn",), params={"nn": {"hidden_size": 8, "max_epochs": 5}}, random_state=0)


def test_the_same_strokes_under_two_schemas_are_two_tables_each_with_its_schema(db, pair):
    a, b = pair
    store = SessionStore(db)
    kept_a = store.store_training_table(a, name="train.csv", schema_name="a.schema.json")
    kept_b = store.store_training_table(b, name="train.csv", schema_name="b.schema.json")
    assert kept_a.fingerprint == kept_b.fingerprint and kept_a.key != kept_b.key
    assert (kept_a.key, kept_b.key) == (table_key(a), table_key(b))
    assert kept_b.schema_name == "b.schema.json"  # not A's, kept before
    listed = {t.key: t for t in store.training_tables()}
    assert {k: t.schema_name for k, t in listed.items()} == {kept_a.key: "a.schema.json", kept_b.key: "b.schema.json"}
    assert store.training_table(kept_a.key).schema == a.schema
    assert store.training_table(kept_b.key).schema == b.schema  # the library kept A's for both
    assert table_key(store.training_table(kept_b.key)) == kept_b.key  # read back, it names itself the same
    assert store.training_table_entry(table_key(b)).schema_name == "b.schema.json"
    # Stored again (the same strokes and schema): kept once.
    store.store_training_table(b, name="train.csv", schema_name="b.schema.json")
    assert len(store.training_tables()) == 2
    # After a restart (a new store object on the same file) nothing of A leaks into B.
    again = SessionStore(db)
    assert again.training_table(kept_b.key).schema == b.schema
    assert again.training_table_entry(kept_b.key).participants == kept_a.participants


def test_a_fingerprint_names_the_one_table_with_those_strokes_only(db, pair, small_table):
    a, b = pair
    store = SessionStore(db)
    store.store_training_table(a, schema_name="a.schema.json")
    assert store.training_table(a.fingerprint).schema == a.schema  # as before: the fingerprint of the one table
    assert store.training_table_entry(a.fingerprint).schema_name == "a.schema.json"
    store.store_training_table(b, schema_name="b.schema.json")
    assert store.training_table_entry(a.fingerprint) is None  # two tables: a fingerprint no longer says which
    with pytest.raises(InputError, match="2 training tables"):
        store.training_table(a.fingerprint)
    assert [t.schema_name for t in store.training_tables(fingerprint=a.fingerprint)] == [
        "b.schema.json",
        "a.schema.json",
    ]
    assert store.training_tables(fingerprint=small_table.fingerprint) == []


def test_a_table_without_a_schema_is_another_table_than_with_one(db, pair):
    a, _ = pair
    plain = replace(a, schema=None)
    store = SessionStore(db)
    store.store_training_table(plain, schema_name="ignored.json")
    store.store_training_table(a, schema_name="a.schema.json")
    assert store.training_table(table_key(plain)).schema is None
    assert store.training_table_entry(table_key(plain)).schema_name is None
    assert store.training_table(table_key(a)).schema == a.schema


def test_the_key_names_the_schema_as_the_model_cache_does(pair):
    """The library's key of a training table (which the dashboard's caches use too) names its schema by the
    hash the model cache names it by (nnfb.model_cache.schema_key): one table, one name."""
    from nnfb.model_cache import schema_key

    a, b = pair
    for table in (a, b, replace(a, schema=None)):
        assert table_key(table) == f"{table.fingerprint}:{schema_key(table)}"
    assert table_key(a) != table_key(b)


def test_an_educator_sees_only_the_schema_it_stored_the_strokes_with(db, pair):
    a, b = pair
    store = SessionStore(db)
    kept_a = store.store_training_table(a, actor=ALICE)
    kept_b = store.store_training_table(b, actor=BOB)  # the same strokes, another schema: Bob's own table
    assert [t.key for t in store.training_tables(actor=ALICE)] == [kept_a.key]
    assert [t.key for t in store.training_tables(actor=BOB)] == [kept_b.key]
    assert store.training_table_entry(kept_a.key, actor=BOB) is None
    assert store.training_table_entry(a.fingerprint, actor=BOB).key == kept_b.key  # the one Bob may use
    store.store_training_table(a, actor=BOB)  # Bob stores A's too: kept once, and now his to use
    assert {t.key for t in store.training_tables(actor=BOB)} == {kept_a.key, kept_b.key}
    assert {t.owner for t in store.training_tables(actor=BOB)} == {"bob"}


def test_erasing_a_trainee_rewrites_each_table_under_its_own_schema(db, pair, tmp_path):
    a, b = pair
    store = SessionStore(db)
    store.store_training_table(a, name="train.csv", schema_name="a.schema.json")
    store.store_training_table(b, name="train.csv", schema_name="b.schema.json")
    model = store.store_model(tiny_bundle(b).save(tmp_path / "b"), training_fingerprint=b.fingerprint)
    participant = next(p for p in a.column_or_none("participant") if p)
    report = store.erase_trainee(participant)
    assert (report.tables_rewritten, report.tables_removed, report.models_deleted) == (2, 0, 1)
    rewritten = store.training_tables()
    assert len({t.fingerprint for t in rewritten}) == 1 and rewritten[0].fingerprint != a.fingerprint
    assert {t.schema_name for t in rewritten} == {"a.schema.json", "b.schema.json"}
    schemas = {t.schema_name: store.training_table(t.key).schema for t in rewritten}
    assert schemas == {"a.schema.json": a.schema, "b.schema.json": b.schema}
    assert all(participant not in t.participants for t in rewritten)
    assert [m.hash for m in store.list_models()] == [] and model.hash


def test_a_stored_model_s_table_is_the_one_with_its_schema(db, pair, tmp_path):
    a, b = pair
    store = SessionStore(db)
    store.store_training_table(a, schema_name="a.schema.json")
    model_a = store.store_model(tiny_bundle(a).save(tmp_path / "a"), training_fingerprint=a.fingerprint)
    assert store.model_training_table(model_a.hash).schema_name == "a.schema.json"  # the only one
    store.store_training_table(b, schema_name="b.schema.json")
    model_b = store.store_model(tiny_bundle(b).save(tmp_path / "b"), training_fingerprint=b.fingerprint)
    assert store.model_training_table(model_b.hash).schema_name == "b.schema.json"
    assert store.model_training_table(model_a.hash).schema_name == "a.schema.json"
    session = store.import_bytes(a.frame.head(30).to_csv(index=False).encode(), "s.csv").sessions[0]
    store.set_session_model(session.id, model_b.hash)
    assert store.session_model(session.id).training_table.schema_name == "b.schema.json"


def test_a_model_s_schema_is_told_from_the_table_s_schema_alone_as_training_would_make_it(pair, tmp_path):
    """:func:`trained_under` reads no strokes (a 60K-stroke table takes a second to read back): it must say what
    comparing the schema training on the table gives (``trained_schema``) with the model's says, for a table
    without a schema, with set valid bounds and advice ranges, and for a model of a seeded subset."""
    import json

    from nnfb.bundle.training import stored_schema_identity
    from nnfb.model_cache import load_or_train, trained_schema
    from nnfb.store.tables import trained_under

    a, b = pair
    c = replace(a, schema=None)
    d = under_schema(a, stroke_length={"unit": "mm", "lower": 0.0, "upper": 80.0}, duration={"advice_upper": 0.6})
    tables = {"a": a, "b": b, "c": c, "d": d}
    models = {name: (tiny_bundle(t), None) for name, t in tables.items()}
    models["d250"] = (load_or_train(d, None, limit=250, random_state=3), 250)
    for model_name, (bundle, limit) in models.items():
        metadata = json.loads((bundle.save(tmp_path / model_name) / "metadata.json").read_text())
        seed = 3 if limit else 0
        for name, table in tables.items():
            schema_json = None if table.schema is None else json.dumps(table.schema.to_dict())
            by_training = trained_schema(table, limit, seed) == stored_schema_identity(metadata)
            assert trained_under(schema_json, metadata) == by_training == (model_name[0] == name), (model_name, name)
