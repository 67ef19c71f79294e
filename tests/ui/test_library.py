"""ui.library: the dashboard's side of the session library."""

from __future__ import annotations

from types import SimpleNamespace

import pytest

from nnfb import InputError, SessionStore
from tests.conftest import make_table


def test_the_first_open_of_a_library_empties_the_bin_of_expired_sessions(tmp_path, monkeypatch):
    import ui.library

    path = tmp_path / "lib.db"
    monkeypatch.setenv("NNFB_DB", str(path))
    store = SessionStore(path)
    deleted = store.import_table(make_table(40, seed=1, n_participants=1), "s1.csv").session_ids[0]
    store.delete_session(deleted)
    monkeypatch.setattr(ui.library, "_PURGED", set())
    ui.library.get_store()  # deleted just now: within the default 30 days, so it stays restorable
    assert [s.id for s in SessionStore(path).deleted_sessions()] == [deleted]
    monkeypatch.setenv("NNFB_RETENTION_DAYS", "0")
    ui.library.get_store()  # this process has already emptied this library's bin once: not again
    assert [s.id for s in SessionStore(path).deleted_sessions()] == [deleted]
    monkeypatch.setattr(ui.library, "_PURGED", set())  # a new server process
    ui.library.get_store()
    assert SessionStore(path).deleted_sessions() == []
    assert SessionStore(path).audit_log(action="purge")


class _Stopped(Exception):
    pass


@pytest.fixture
def shown(monkeypatch) -> list[tuple[str, str]]:
    """What ``ui.library`` draws (error, info) and whether it stops the page, on a stand-in for Streamlit."""
    import ui.library

    drawn: list[tuple[str, str]] = []

    def stop() -> None:
        drawn.append(("stop", ""))
        raise _Stopped

    draw = SimpleNamespace(
        error=lambda text: drawn.append(("error", text)), info=lambda text: drawn.append(("info", text)), stop=stop
    )
    monkeypatch.setattr(ui.library, "st", draw)
    return drawn


def test_stored_or_stop_returns_what_the_library_holds(shown):
    from ui.library import stored_or_stop

    assert stored_or_stop(lambda: ["N01", "N02"], "empty") == ["N01", "N02"]
    assert shown == []


def test_stored_or_stop_says_the_library_is_empty_draws_the_rest_and_stops(shown):
    from ui.library import stored_or_stop

    with pytest.raises(_Stopped):
        stored_or_stop(list, "Nothing stored yet.", also=lambda: shown.append(("also", "")))
    assert shown == [("info", "Nothing stored yet."), ("also", ""), ("stop", "")]


def test_stored_or_stop_shows_why_the_library_cannot_be_opened_and_stops(shown):
    from ui.library import stored_or_stop

    def unreadable() -> list[str]:
        raise InputError("'lib.db' is not a session library")

    with pytest.raises(_Stopped):
        stored_or_stop(unreadable, "never shown", also=lambda: shown.append(("also", "")))
    assert shown == [("error", "'lib.db' is not a session library"), ("stop", "")]


def test_missing_metrics_are_said_by_their_labels(small_bundle):
    # Progress listed "N13-S1 (#2): missing path_length_mm, mean_velocity_mm_s, jerk_mm_s3, ..." (column names)
    from ui.library import missing_metrics

    names = list(small_bundle.feature_names)
    some = SimpleNamespace(feature_names=tuple(names[1:]))
    none = SimpleNamespace(feature_names=("something_else",))
    everything = SimpleNamespace(feature_names=tuple(names))
    assert missing_metrics(some, small_bundle) == small_bundle.schema[names[0]].label != names[0]
    assert missing_metrics(none, small_bundle) == "every metric of this model"
    assert missing_metrics(everything, small_bundle) == ""


@pytest.fixture
def keeping_library(tmp_path, monkeypatch):
    """A new session library and a fresh session and server (no cached models), with the sidebar's "keep uploads"
    switch on; the session state is emptied again afterwards."""
    import streamlit as st

    from ui.keys import Keys

    monkeypatch.setenv("NNFB_DB", str(tmp_path / "lib.db"))
    st.session_state.clear()
    st.session_state[Keys.STORE_UPLOADS] = True
    st.cache_resource.clear()
    yield
    st.session_state.clear()


def _under_schema(table, **changes):
    """``table``'s strokes under a schema of its own (``changes`` per feature name: FeatureSpec fields)."""
    from dataclasses import replace

    from nnfb import FeatureSpec, Schema

    specs = [FeatureSpec(n, **changes.get(n, {})) for n in table.feature_names]
    return replace(table, schema=Schema(tuple(specs)))


def test_a_stored_model_is_opened_only_for_the_schema_it_was_trained_with(small_table, keeping_library):
    """The library matched a stored model by the training table's fingerprint alone: the same strokes uploaded with
    another schema file (other units, a metric marked not changeable) opened the model stored for the first
    schema, in the same server and after a restart."""
    import streamlit as st

    from ui.model_source import _table_model

    strokes = small_table.subset(list(range(300)), name="schema-test.csv")
    first = _under_schema(strokes, stroke_length={"unit": "mm"})
    second = _under_schema(strokes, stroke_length={"unit": "cm"}, drill_force={"mutable": False})
    assert first.fingerprint == second.fingerprint  # the same strokes

    a = _table_model(first, "upload", "Uploaded: first")
    assert a.source.stored is not None and a.bundle.schema["stroke_length"].unit == "mm"
    b = _table_model(second, "upload", "Uploaded: second")  # the same server
    assert b.bundle.schema["stroke_length"].unit == "cm" and not b.bundle.schema["drill_force"].mutable
    assert b.source.stored not in (None, a.source.stored)

    st.cache_resource.clear()  # a server restart: only the library remembers
    again = _table_model(second, "upload", "Uploaded: second")
    assert again.source.stored == b.source.stored  # the model stored for this schema, not the first one's
    assert again.bundle.schema["stroke_length"].unit == "cm" and not again.bundle.schema["drill_force"].mutable
    assert _table_model(first, "upload", "Uploaded: first").source.stored == a.source.stored


def test_the_same_strokes_kept_under_two_schemas_are_two_library_tables_each_with_its_model(
    small_table, keeping_library
):
    """The library kept a training table once by its strokes: the same table kept with schema A, then with a
    corrected schema B, came back with A's schema and A's file name, for the sidebar's choice and for B's stored
    model opened with a session. After a restart, each is its own choice, trains or loads the model of its own
    schema, and names its own schema file."""
    import streamlit as st

    from nnfb.store import table_key
    from ui import library_models
    from ui.config import PINNED, TABLE
    from ui.keys import Keys
    from ui.model_source import _table_model, resolve_model
    from ui.sidebar import _known_training, _training_options

    strokes = small_table.subset(list(range(300)), name="train.csv")
    first = _under_schema(strokes, stroke_length={"unit": "mm"})
    second = _under_schema(strokes, stroke_length={"unit": "cm"}, drill_force={"mutable": False})
    digests = {}
    for table, schema in ((first, "a.schema.json"), (second, "b.schema.json")):  # uploaded, kept, its model stored
        library_models.keep_training_table(table, "train.csv", schema)
        digests[schema] = _table_model(table, "upload", "Uploaded: train.csv", schema).source.stored
    assert None not in digests.values() and len(set(digests.values())) == 2

    st.cache_resource.clear()  # a server restart: only the library remembers
    options = _training_options()
    library = {value: label for value, label in options.items() if value.startswith(TABLE)}
    assert library == {
        f"{TABLE}{table_key(first)}": "Library: train.csv (300 strokes, schema a.schema.json)",
        f"{TABLE}{table_key(second)}": "Library: train.csv (300 strokes, schema b.schema.json)",
    }
    for value, schema, unit in ((table_key(first), "a.schema.json", "mm"), (table_key(second), "b.schema.json", "cm")):
        st.session_state[Keys.TRAINING] = f"{TABLE}{value}"
        resolved = resolve_model()
        assert (resolved.source.kind, resolved.source.schema) == ("library", schema)
        assert resolved.label == f"Library: train.csv (schema {schema})"  # the sidebar's summary tells them apart
        assert resolved.source.stored == digests[schema] and resolved.training.schema["stroke_length"].unit == unit
        assert resolved.bundle.schema["stroke_length"].unit == unit
    # The stored model of each schema, opened with a session: trained on the table of its own schema.
    for schema, unit in (("b.schema.json", "cm"), ("a.schema.json", "mm")):
        st.cache_resource.clear()
        st.session_state[Keys.TRAINING] = PINNED
        st.session_state[Keys.PINNED_MODEL] = (digests[schema], "Library #1")
        resolved = resolve_model()
        assert (resolved.source.kind, resolved.source.stored, resolved.source.schema) == (
            "stored",
            digests[schema],
            schema,
        )
        assert resolved.training.schema["stroke_length"].unit == unit == resolved.bundle.schema["stroke_length"].unit
        assert resolved.label == f"Library: train.csv (schema {schema})"
    # A choice made by fingerprint alone (a session from before) is no choice now that two tables share it.
    assert _known_training(f"{TABLE}{strokes.fingerprint}", options) == f"{TABLE}{strokes.fingerprint}"


def test_library_choices_tell_tables_apart_only_when_their_strokes_are_the_same():
    from ui.config import TABLE
    from ui.sidebar import _known_training, _library_options

    def kept(fingerprint, sha, schema_name, name="train.csv", at="2026-12-25T07:00:00"):
        from nnfb import StoredTrainingTable

        return StoredTrainingTable(fingerprint, name, None, at, 1200, (), schema_name, sha)

    no_schema = __import__("hashlib").sha256(b"").hexdigest()
    tables = [
        kept("f1", "s1", "units.json"),
        kept("f1", "s2", "units.json", at="2026-12-25T08:30:00"),  # the same file name, corrected content
        kept("f1", no_schema, None),
        kept("f1", "s3", None),  # kept before the library recorded schema file names
        kept("f2", "s1", "units.json", name="other.csv"),
    ]
    assert list(_library_options(tables).values()) == [
        "Library: train.csv (1,200 strokes, schema units.json, kept 2026-12-25 07:00)",
        "Library: train.csv (1,200 strokes, schema units.json, kept 2026-12-25 08:30)",
        "Library: train.csv (1,200 strokes, no schema)",
        "Library: train.csv (1,200 strokes, schema not recorded)",
        "Library: other.csv (1,200 strokes)",
    ]
    options = _library_options(tables)
    assert _known_training(f"{TABLE}f2", options) == f"{TABLE}f2:s1"  # an older session's choice: the one table
    assert _known_training(f"{TABLE}f1", options) == f"{TABLE}f1"  # several: not guessed
    assert _known_training("sample.csv", options) == "sample.csv"


def test_a_stored_model_of_the_samples_strokes_under_another_schema_is_opened_with_its_own_table(
    small_table, keeping_library, monkeypatch
):
    """A stored model was matched to a sample table by its strokes alone: the sample's strokes uploaded with
    another schema file, their model opened with a session, came back as the sample (its path, its schema, no
    --schema), so the report's command trained another model. Only a model trained under the sample's schema is
    the sample's."""
    import streamlit as st

    import ui.model_source
    from ui import library_models
    from ui.config import PINNED
    from ui.keys import Keys
    from ui.model_source import _table_model, resolve_model

    strokes = small_table.subset(list(range(300)), name="train.csv")
    sample = _under_schema(strokes, stroke_length={"unit": "mm"})  # the sample as it ships, with its schema
    mine = _under_schema(strokes, stroke_length={"unit": "cm"}, drill_force={"mutable": False})
    monkeypatch.setattr(ui.model_source, "SAMPLE_TRAINING", {"mastoidectomy.csv": "Mastoidectomy (sample)"})
    monkeypatch.setattr(ui.model_source, "sample_table", lambda name: sample)
    digests = {}
    for table, schema in ((sample, None), (mine, "b.schema.json")):
        library_models.keep_training_table(table, "train.csv", schema)
        digests[schema] = _table_model(table, "upload", "Uploaded: train.csv", schema).source.stored

    for schema, training_name, unit in (
        (None, "sample_data/mastoidectomy.csv", "mm"),
        ("b.schema.json", "train.csv", "cm"),
    ):
        st.cache_resource.clear()
        st.session_state[Keys.TRAINING] = PINNED
        st.session_state[Keys.PINNED_MODEL] = (digests[schema], "Library #1")
        resolved = resolve_model()
        assert (resolved.source.kind, resolved.source.stored) == ("stored", digests[schema])
        assert (resolved.source.training_name, resolved.source.schema) == (training_name, schema)
        assert resolved.training.schema["stroke_length"].unit == unit == resolved.bundle.schema["stroke_length"].unit
    assert resolved.label == "Library: train.csv (schema b.schema.json)"
