"""The session library's models and the training tables they were trained on (the dashboard's side of
:class:`nnfb.SessionStore`, with :mod:`ui.library`, whose store and educator every call here uses).

A model a session is reviewed with is stored by content when the session is linked to it (:func:`link_sessions`),
with its training table and the file name of the schema uploaded with that table; :func:`find_model` finds a
stored model for a table, subset, seed, model kinds and schema, and :func:`load_model` loads it back checked, so
"Open for review" and the library's training tables work after a server restart.
"""

from __future__ import annotations

import tempfile
from collections.abc import Iterable, Sequence
from pathlib import Path
from typing import Any

import streamlit as st

from nnfb import (
    InputError,
    ModelBundle,
    ModelNotStoredError,
    SessionModel,
    StoredModel,
    StoredTrainingTable,
    StrokeTable,
)
from nnfb.errors import BundleError
from ui.auth import current_actor
from ui.keys import Keys
from ui.library import get_store


def keep_training_table(
    table: StrokeTable, name: str | None = None, schema_name: str | None = None
) -> StoredTrainingTable:
    """Store a labelled training table (kept once by content), with the file name of the schema uploaded with it
    (what the Report page's command names as ``--schema`` when the table is chosen from the library)."""
    return get_store().store_training_table(table, name=name, schema_name=schema_name, actor=current_actor())


def training_table_schema(table: StrokeTable) -> str | None:
    """The file name of the schema the training table ``table`` (its strokes and its schema) was kept with, or
    ``None`` (no schema, not recorded, not kept, or the library cannot be read)."""
    from nnfb.store import table_key

    try:
        entry = get_store().training_table_entry(table_key(table), actor=current_actor())
    except InputError:
        return None
    return None if entry is None else entry.schema_name


def uploaded_schema_name(table: StrokeTable) -> str | None:
    """The file name of the schema uploaded with ``table`` when it is this session's training upload."""
    if st.session_state.get(Keys.UPLOADED_TRAINING) is not table:
        return None
    name = st.session_state.get(Keys.UPLOADED_SCHEMA)
    return None if name is None else str(name)


def training_tables() -> list[StoredTrainingTable]:
    """The training tables kept in the library, newest first (nothing when the library cannot be read). The same
    strokes kept under two schemas are two tables."""
    try:
        return get_store().training_tables(actor=current_actor())
    except InputError:
        return []


def stored_training_table(key: str) -> StrokeTable:
    """The training table kept in the library under ``key`` (:attr:`StoredTrainingTable.key`: its strokes and its
    schema), read back checked; :class:`InputError` when it is not there."""
    return get_store().training_table(key, actor=current_actor())


def model_training_table(digest: str) -> StoredTrainingTable | None:
    """The training table kept in the library that the stored model ``digest`` was trained on (of the tables with
    its strokes, the one with its schema), or ``None``."""
    return get_store().model_training_table(digest, actor=current_actor())


def bundle_digest(bundle: ModelBundle) -> str:
    """The hash the library stores ``bundle`` under (nothing is stored)."""
    from nnfb.store import bundle_hash

    return bundle_hash(bundle.files())


def model_hash(bundle: ModelBundle, training: StrokeTable) -> str:
    """The library's hash of ``bundle``: the bundle (and ``training``, the table it was trained on) are stored
    first when the library does not hold them yet. Raises :class:`InputError` / :class:`BundleError` when the
    library cannot be written."""
    from nnfb.store import bundle_hash
    from nnfb.store.models import write_bundle_files

    files = bundle.files()
    digest = bundle_hash(files)
    store, actor = get_store(), current_actor()
    try:
        store.get_model(digest, actor=actor)
        return digest
    except ModelNotStoredError:
        pass
    if training.has_labels:
        store.store_training_table(training, schema_name=uploaded_schema_name(training), actor=actor)
    with tempfile.TemporaryDirectory(prefix="nnfb-model-") as folder:
        write_bundle_files(files, Path(folder))
        stored = store.store_model(folder, training_fingerprint=training.fingerprint, actor=actor)
    return stored.hash


def load_model(digest: str) -> tuple[ModelBundle, StoredModel]:
    """A stored model (every file checked against the library's hashes) and its record."""
    store, actor = get_store(), current_actor()
    return store.load_model(digest, actor=actor), store.get_model(digest, actor=actor)


def find_model(training: StrokeTable, limit: int | None, seed: int, kinds: Sequence[str]) -> StoredModel | None:
    """A stored model trained on the table ``training`` (a seeded ``limit`` subset of it, or all of it) under its
    schema, with ``seed`` and these model kinds, newest first; ``None`` when there is none. The same strokes under
    another schema (other units, a metric marked not changeable, other advice ranges) are another model: the stored
    bundle's schema (its metadata's) must be the one training on ``training`` would give."""
    from nnfb.bundle.training import stored_schema_identity
    from nnfb.model_cache import trained_schema

    try:
        models = get_store().list_models(actor=current_actor())
    except InputError:
        return None
    wanted: dict[str, Any] | None = None  # computed for the first model trained on these strokes, if any
    for model in models:
        recorded = model.metadata.get("training", {})
        subset = recorded.get("subset")
        rows = None if not subset else int(subset.get("rows", 0))
        if (
            model.training_fingerprint == training.fingerprint
            and rows == limit
            and int(recorded.get("random_state", -1)) == int(seed)
            and sorted(model.metadata.get("models", {})) == sorted(kinds)
        ):
            wanted = trained_schema(training, limit, seed) if wanted is None else wanted
            if stored_schema_identity(model.metadata) == wanted:
                return model
    return None


def session_model(session_id: int) -> SessionModel:
    """The model the stored session was last reviewed with: stored, gone (with what to do), or none."""
    return get_store().session_model(int(session_id), actor=current_actor())


def stored_hash(model: SessionModel) -> str | None:
    """The hash of a session's model when the library still stores it (``model.status == "stored"``), else
    ``None``."""
    return model.model_hash if model.model is not None else None


def link_sessions(session_ids: Iterable[int], bundle: ModelBundle, training: StrokeTable) -> str | None:
    """Record ``bundle`` (stored now if needed) as the model the sessions are reviewed with; its hash, or ``None``
    with a toast when the library cannot be written."""
    ids = [int(i) for i in session_ids]
    try:
        digest = model_hash(bundle, training)
        store, actor = get_store(), current_actor()
        for session_id in ids:
            store.set_session_model(session_id, digest, actor=actor)
    except (InputError, BundleError) as err:
        from ui.widgets import inline_text

        st.toast(f"The model was not stored in the session library: {inline_text(err)}", icon=":material/warning:")
        return None
    return digest
