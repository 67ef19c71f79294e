"""A training table remembers the file name of the schema it was uploaded with (``schema_name``), so that a
report's printed command can name ``--schema FILE`` after a restart: kept with a schema only, never overwritten,
filled in for a table stored before without it, and carried over when a trainee's strokes are erased from it."""

from __future__ import annotations

from dataclasses import replace

import pytest

from nnfb.schema import Schema
from nnfb.store import SessionStore, table_key


@pytest.fixture
def with_schema(small_table):
    return replace(small_table, schema=Schema.infer(small_table.feature_names))


def test_the_schema_name_is_kept_with_a_table_that_has_a_schema(db, with_schema, small_table):
    store = SessionStore(db)
    stored = store.store_training_table(with_schema, name="train.csv", schema_name="units.json")
    assert stored.schema_name == "units.json"
    assert store.training_table_entry(with_schema.fingerprint).schema_name == "units.json"
    assert [t.schema_name for t in store.training_tables()] == ["units.json"]
    assert store.training_table_entry("no-such-table") is None
    # Stored again under another schema name: the first one stays (the stored schema is the first one's).
    store.store_training_table(with_schema, schema_name="other.json")
    assert store.training_table_entry(with_schema.fingerprint).schema_name == "units.json"


def test_a_table_without_a_schema_has_no_schema_name(db, small_table):
    store = SessionStore(db)
    assert store.store_training_table(small_table, schema_name="units.json").schema_name is None


def test_a_table_stored_without_the_name_gets_it_from_the_same_table_and_schema_only(db, with_schema, small_table):
    store = SessionStore(db)
    store.store_training_table(small_table)  # the strokes without a schema: a schema name would not fit
    store.store_training_table(with_schema, schema_name="units.json")  # another table (another schema)
    assert store.training_table_entry(table_key(small_table)).schema_name is None
    assert store.training_table_entry(table_key(with_schema)).schema_name == "units.json"
    other = SessionStore(db.with_name("other.db"))
    other.store_training_table(with_schema)
    other.store_training_table(with_schema, schema_name="units.json")
    assert other.training_table_entry(with_schema.fingerprint).schema_name == "units.json"


def test_erasing_a_trainee_keeps_the_rewritten_table_s_schema_name(db, with_schema):
    store = SessionStore(db)
    store.store_training_table(with_schema, name="train.csv", schema_name="units.json")
    participant = next(p for p in with_schema.column_or_none("participant") if p)
    store.erase_trainee(participant)
    (rewritten,) = store.training_tables()
    assert rewritten.fingerprint != with_schema.fingerprint and rewritten.schema_name == "units.json"
