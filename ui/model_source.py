"""Where the run's model comes from, resolved from the sidebar's training choice.

A sample table (trained once, kept in the model cache on disk), a training table kept in the session library or
just uploaded (a model the library holds for it is loaded, else it is trained and, with the sidebar's "keep
uploads" switch on, stored), or a stored model chosen by opening a library session with it
(:func:`ui.state.pin_model`). :func:`resolve_model` answers with the bundle, its training table and a
:class:`ModelSource` that says how the command line would get the same model again; :mod:`ui.context` builds the
run's context on it. Nothing here raises for a user's mistake: what could not be used is in the warnings.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import streamlit as st

from nnfb import BundleError, InputError, ModelBundle, StoredModel, StrokeTable
from nnfb.store import table_key, trained_on
from ui.cache import (
    kept_model,
    library_model_for,
    sample_table,
    stored_model,
    stored_table,
    trained_bundle,
)
from ui.config import (
    DEFAULT_TRAINING,
    PINNED,
    ROOT,
    SAMPLE_DIR,
    SAMPLE_TRAINING,
    TABLE,
    UPLOAD,
    model_kinds,
    train_rows_limit,
)
from ui.keys import Keys
from ui.state import applied_model_options, storing_uploads


@dataclass(frozen=True)
class ModelSource:
    """Where the run's model came from, as the command line would get it again: the training table (a path under
    the repository for the sample data, else the table's file name), the seeded subset (``limit`` strokes, or
    ``None`` for all) and the seed; ``stored`` is the library's hash when the model was loaded from the library;
    ``schema`` the file name of a schema uploaded with the table, as the library remembers it for a kept table or
    its stored model (the sample's sits next to its CSV, where the command line looks by default);
    ``schema_unnamed`` that the table has a schema but the library kept no file name for it (stored before it did)."""

    kind: str  # "sample", "library" (a training table kept in the library), "upload" or "stored"
    training_name: str
    limit: int | None
    seed: int
    stored: str | None = None
    schema: str | None = None
    schema_unnamed: bool = False


@dataclass(frozen=True)
class ResolvedModel:
    bundle: ModelBundle
    training: StrokeTable
    label: str
    source: ModelSource
    warnings: tuple[str, ...] = ()


def _sample_path(name: str) -> str:
    return (SAMPLE_DIR / name).relative_to(ROOT).as_posix()


def _sample_model(choice: str, warnings: tuple[str, ...] = ()) -> ResolvedModel:
    if choice not in SAMPLE_TRAINING or not (SAMPLE_DIR / choice).is_file():
        choice = DEFAULT_TRAINING
    st.session_state[Keys.LAST_TRAINING] = choice
    table = sample_table(choice)
    size, seed = applied_model_options()
    limit = train_rows_limit() if size == "subset" else None
    bundle = trained_bundle(table, limit, seed, persist=True)
    source = ModelSource("sample", _sample_path(choice), _applied_limit(table, limit), seed)
    return ResolvedModel(bundle, table, SAMPLE_TRAINING[choice], source, warnings)


def _applied_limit(table: StrokeTable, limit: int | None) -> int | None:
    return limit if limit is not None and len(table) > limit else None


def _kept_schema(table: StrokeTable) -> tuple[str | None, bool]:
    """The file name of the schema a training table kept in the library was uploaded with (what ``--schema``
    names), and whether it has a schema whose name the library did not record (kept before it did)."""
    from ui import library_models

    name = library_models.training_table_schema(table)
    return name, name is None and table.schema is not None


def _model_table(db: str, model: StoredModel) -> StrokeTable:
    """The training table kept in the library that the stored ``model`` was trained on: of the tables with its
    strokes, the only one, else the one with the model's schema (:meth:`nnfb.SessionStore.model_training_table`),
    read back once per server. :class:`InputError` when there is none."""
    from ui import library_models

    found = library_models.model_training_table(model.hash)
    if found is None:
        raise InputError(
            f"the session library keeps no training table {str(model.training_fingerprint)[:12]} with the "
            "schema it was trained with"
        )
    return stored_table(db, found.key, library_models.stored_training_table)


def _table_model(
    table: StrokeTable, kind: str, label: str, schema: str | None = None, schema_unnamed: bool = False
) -> ResolvedModel:
    """The model for a training table that is not a sample: the one the library holds for it with these options,
    else trained now (and, with the sidebar's "keep uploads" switch on, stored in the library)."""
    from ui import library, library_models

    size, seed = applied_model_options()
    limit = _applied_limit(table, train_rows_limit() if size == "subset" else None)
    kinds = model_kinds()
    source = ModelSource(kind, table.name, limit, seed, schema=schema, schema_unnamed=schema_unnamed)
    db = str(library.db_path())
    digest = library_model_for(db, table_key(table), limit, seed, kinds, table, library_models.find_model)
    if digest is not None:
        try:
            bundle, _ = stored_model(db, digest, library_models.load_model)
            return ResolvedModel(bundle, table, label, replace(source, stored=digest))
        except (InputError, BundleError):
            pass  # a stored copy that no longer loads: train again
    bundle = trained_bundle(table, limit, seed, persist=False)
    if storing_uploads():
        digest = kept_model(db, bundle.cache_key, lambda: library_models.link_sessions((), bundle, table))
        return ResolvedModel(bundle, table, label, replace(source, stored=digest))
    return ResolvedModel(bundle, table, label, source)


def _pinned_model(warnings: list[str]) -> ResolvedModel | None:
    """The stored model opened with a session, and the table it was trained on."""
    from ui import library, library_models

    pinned = st.session_state.get(Keys.PINNED_MODEL)
    if pinned is None:
        return None
    digest, label = pinned
    db = str(library.db_path())
    try:
        bundle, info = stored_model(db, digest, library_models.load_model)
        fingerprint = info.training_fingerprint or ""
        # A sample table only when the model was trained on its strokes under its schema: the same strokes kept
        # with another schema file are a library table of their own (another model, another --schema).
        sample = next(
            (
                f
                for f in SAMPLE_TRAINING
                if (SAMPLE_DIR / f).is_file() and trained_on(sample_table(f), fingerprint, info.metadata)
            ),
            None,
        )
        table = sample_table(sample) if sample else _model_table(db, info)
    except (InputError, BundleError) as err:
        warnings.append(f"The stored model {label} cannot be used ({err}); using the sample model instead.")
        return None
    training = info.metadata.get("training", {})
    subset = training.get("subset") or {}
    schema, unnamed = (None, False) if sample else _kept_schema(table)
    source = ModelSource(
        "stored",
        _sample_path(sample) if sample else table.name,
        int(subset["rows"]) if subset.get("rows") else None,
        int(training.get("random_state", 0)),
        stored=digest,
        # The schema file the table was uploaded with (the sample's sits next to its CSV).
        schema=schema,
        schema_unnamed=unnamed,
    )
    # Named by the table it was trained on, as every other training choice is ("trained on 7,000 strokes of
    # Library: train.csv"), not by the session it was opened with (``label``, the sidebar's "Model of …").
    trained_on_label = SAMPLE_TRAINING[sample] if sample else _library_label(table, schema)
    return ResolvedModel(bundle, table, trained_on_label, source)


def _library_label(table: StrokeTable, schema: str | None) -> str:
    """How a training table kept in the library is named where the model is described: with the schema file it
    was uploaded with, since the same strokes may be kept under two schemas (two tables, two models)."""
    return f"Library: {table.name}" + (f" (schema {schema})" if schema else "")


def resolve_model() -> ResolvedModel:
    """The training table chosen in the sidebar and the model for it (trained on first use, with a spinner)."""
    from ui import library, library_models

    choice = st.session_state.get(Keys.TRAINING, DEFAULT_TRAINING)
    warnings: list[str] = []
    if choice == PINNED:
        resolved = _pinned_model(warnings)
        if resolved is not None:
            return resolved
    elif choice == UPLOAD:
        uploaded: StrokeTable | None = st.session_state.get(Keys.UPLOADED_TRAINING)
        if uploaded is not None:
            schema = st.session_state.get(Keys.UPLOADED_SCHEMA)
            return _table_model(uploaded, "upload", f"Uploaded: {uploaded.name}", schema)
    elif str(choice).startswith(TABLE):
        key = str(choice)[len(TABLE) :]  # its strokes and its schema (a fingerprint alone in an older session)
        try:
            table = stored_table(str(library.db_path()), key, library_models.stored_training_table)
        except InputError as err:
            warnings.append(f"The training table kept in the library cannot be read ({err}); using the sample.")
        else:
            schema, unnamed = _kept_schema(table)
            return _table_model(table, "library", _library_label(table, schema), schema, unnamed)
    else:
        return _sample_model(str(choice))
    return _sample_model(st.session_state.get(Keys.LAST_TRAINING, DEFAULT_TRAINING), tuple(warnings))
