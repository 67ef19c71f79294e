"""Uploads: the sidebar's training and session uploaders, and the Sessions page's files for the library.

One path per upload: a session file is read once, by :func:`nnfb.load_strokes` against the model's features and
schema (:func:`read_session`); the table that gives is what the review uses and what the session library stores
(:meth:`SessionStore.import_table`). A rejected file is reported right under its uploader, and the data under
review stays as it was. Each file is handled once (by its upload id); reruns show the first outcome again.
"""

from __future__ import annotations

import json
from collections.abc import Sequence
from typing import TYPE_CHECKING, Any

import streamlit as st

from nnfb import (
    ImportResult,
    InputError,
    ModelBundle,
    Schema,
    StrokeTable,
    check_training_table,
    load_strokes,
    table_sessions,
)
from ui import library, library_models
from ui.keys import Keys
from ui.state import storing_uploads
from ui.widgets import inline_text, strokes_text

if TYPE_CHECKING:
    from ui.model_source import ResolvedModel

SCHEMA_HELP = (
    "Units, valid ranges and which metrics may change. List every metric the model should learn from: a metric "
    "the schema leaves out is not used. Example: "
    '{"version": 2, "features": {"stroke_length": {"unit": "mm"}, "drill_speed": {"unit": "mm/s"}, '
    '"acceleration": {"unit": "mm/s²"}, "duration": {"unit": "s"}, "straightness": {}, '
    '"drill_force": {"unit": "N", "lower": 0, "upper": 1.5, "mutable": false}}}'
)
Status = tuple[str, str, tuple[str, ...]]  # (kind "success" | "error", message, the file's warnings)
OUTCOMES = "sessions.upload_outcomes"  # {upload id: (stored, message, the loader's warnings)}, Sessions page


def read_session(upload: Any, bundle: ModelBundle) -> StrokeTable:
    """An uploaded session file validated against the model's features and schema; raises :class:`InputError`."""
    return load_strokes(upload.getvalue(), name=upload.name, features=list(bundle.feature_names), schema=bundle.schema)


def keep_in_library(table: StrokeTable, name: str) -> ImportResult | None:
    """Keep an accepted session in the library. Never raises for a library that cannot be used (a toast says so
    and the review goes on without storing)."""
    try:
        return library.import_table(table, name)
    except InputError as err:
        st.toast(f"Not stored in the session library: {inline_text(err)}", icon=":material/warning:")
        return None


def stored_words(result: ImportResult) -> str:
    """What storing a file did, in a sentence: ``Stored in the session library as sessions 7, 8 and 9.``"""
    ids = [str(s.id) for s in result.sessions]
    listed = ids[0] if len(ids) == 1 else ", ".join(ids[:-1]) + " and " + ids[-1]
    word = "session" if len(ids) == 1 else "sessions"
    if not result.created:
        return f"Already in the session library as {word} {listed}."
    return f"Stored in the session library as {word} {listed}."


def library_uploader(container: Any, bundle: ModelBundle) -> None:
    """The Sessions page's uploader: each file added is stored (read against the model) and its outcome shown."""
    uploads = container.file_uploader(
        "Add session files (CSV) to the library",
        type=["csv", "txt"],
        accept_multiple_files=True,
        key="sessions.upload",
        help="One file may hold several trainees and sessions: each (participant, session) pair is stored as its "
        "own session. Files are read against the current model.",
    )
    # Each file is read and stored once; reruns show its first answer ("Stored as session 7"), not "already stored".
    for ok, message, warnings in store_uploads(uploads or [], bundle):
        (container.caption if ok else container.error)(inline_text(message))  # it names the file: text, not Markdown
        if warnings:  # ignored columns, values out of range: as `sessions import` prints them; they quote the file
            container.warning("Read with warnings:", icon=":material/warning:")
            container.text("\n".join(warnings))


def store_uploads(uploads: Sequence[Any], bundle: ModelBundle) -> list[tuple[bool, str, tuple[str, ...]]]:
    """Store each uploaded file in the library (read as :func:`read_session` reads it): (stored, message, the
    loader's warnings) per file."""
    outcomes: dict[str, tuple[bool, str, tuple[str, ...]]] = st.session_state.setdefault(OUTCOMES, {})
    for upload in uploads:
        if upload.file_id not in outcomes:
            try:
                table = read_session(upload, bundle)
                result = library.import_table(table, upload.name)
            except InputError as err:
                outcomes[upload.file_id] = (False, f"Not stored — {err}", ())
            else:
                warnings = tuple(dict.fromkeys((*result.warnings, *table.warnings)))
                outcomes[upload.file_id] = (True, result.message, warnings)
    return [outcomes[upload.file_id] for upload in uploads]


# -- the sidebar's uploaders --------------------------------------------------------------------------------------


def training_uploader(bar: Any) -> None:
    """The training table (and optional schema) uploaders; an accepted table replaces the training data."""
    upload = bar.file_uploader(
        "Training table CSV (with a 'label' column)",
        type=["csv", "txt"],
        key=Keys.TRAINING_UPLOAD,
        help="One row per stroke, numeric metric columns, and label = expert or novice (or 1/0).",
    )
    schema_file = bar.file_uploader(
        "Feature units and ranges (schema JSON, optional)",
        type=["json"],
        key=Keys.SCHEMA_UPLOAD,
        # The example lists every metric of the sample table: a metric a schema leaves out is not learnt from, so
        # an example of one metric, copied, trained a model of that metric alone.
        help=SCHEMA_HELP,
    )
    message, notes = bar.empty(), bar.empty()
    if upload is None:
        if st.session_state.get(Keys.UPLOADED_TRAINING) is None:
            message.info("Upload a labelled table; until then the sample model stays in use.")
        return
    seen = (upload.file_id, None if schema_file is None else schema_file.file_id)
    if st.session_state.get(Keys.TRAINING_SEEN) != seen:
        st.session_state[Keys.TRAINING_SEEN] = seen
        try:
            schema = None if schema_file is None else _read_schema(schema_file)
            table = load_strokes(upload.getvalue(), name=upload.name, schema=schema, require_labels=True)
            check_training_table(table)
        except InputError as err:
            st.session_state[Keys.TRAINING_STATUS] = ("error", f"Not loaded — {err}", ())
        else:
            st.session_state[Keys.UPLOADED_TRAINING] = table
            schema_name = None if schema_file is None else schema_file.name
            st.session_state[Keys.UPLOADED_SCHEMA] = schema_name
            kept = ""
            if storing_uploads():
                try:
                    library_models.keep_training_table(table, upload.name, schema_name)
                    kept = " Kept in the session library (choose it there after a restart)."
                except InputError as err:
                    kept = f" Not kept in the session library: {err}"
            st.session_state[Keys.TRAINING_STATUS] = (
                "success",
                f"Loaded {len(table):,} strokes from {upload.name}.{kept}",
                table.warnings,
            )
    show_status(st.session_state.get(Keys.TRAINING_STATUS), message, notes)


def _read_schema(schema_file: Any) -> Schema:
    try:
        document = json.loads(schema_file.getvalue().decode("utf-8-sig"))
    except (UnicodeDecodeError, ValueError, RecursionError) as err:  # ValueError: JSON syntax, huge ints
        raise InputError(
            f"{schema_file.name!r} cannot be read as JSON ({str(err)[:120]}); fix the file's syntax."
        ) from err
    return Schema.from_dict(document, source=f"schema {schema_file.name!r}")


def session_uploader(bar: Any) -> tuple[Any, Any, Any]:
    """The session uploader, and the two places under it for its outcome and the file's warnings."""
    upload = bar.file_uploader(
        "Session CSV",
        type=["csv", "txt"],
        key=Keys.SESSION_UPLOAD,
        help="Columns: participant, session, stroke, time (all optional) and the metric columns.",
    )
    return upload, bar.empty(), bar.empty()


def accept_session(upload: Any, model: ResolvedModel, message: Any, notes: Any) -> None:
    """Read an uploaded session against the model once; an accepted one is reviewed and, with the sidebar's switch
    on, kept in the library (one stored session per (participant, session) pair), linked to the model.

    The outcome (loaded, where it is kept, the file's warnings, or the reason it was refused) stays under the
    uploader for as long as the file is in it. A new model with other metrics reads the file again, against that
    model.
    """
    if upload is None:
        return
    bundle = model.bundle
    seen = (upload.file_id, bundle.feature_names)
    if st.session_state.get(Keys.SESSION_SEEN) != seen:
        st.session_state[Keys.SESSION_SEEN] = seen
        try:
            table = read_session(upload, bundle)
        except InputError as err:
            st.session_state[Keys.SESSION_STATUS] = ("error", f"Not loaded — {err}", ())
        else:
            st.session_state[Keys.UPLOADED_SESSION] = (table, upload.name)
            groups = table_sessions(table)
            several = f" It holds {len(groups)} sessions: pick one on each page." if len(groups) > 1 else ""
            kept = " Not stored in the session library (the switch above is off)."
            if storing_uploads():
                result = keep_in_library(table, upload.name)
                if result is not None:
                    ids = dict(st.session_state.get(Keys.UPLOADED_IDS, {}))
                    ids.update({s.fingerprint: s.id for s in result.sessions if s.fingerprint})
                    st.session_state[Keys.UPLOADED_IDS] = ids
                    library_models.link_sessions(result.session_ids, bundle, model.training)
                    kept = " " + stored_words(result)
            st.session_state[Keys.SESSION_STATUS] = (
                "success",
                f"Loaded {strokes_text(len(table))} from {upload.name}.{several}{kept}",
                table.warnings,
            )
    show_status(st.session_state.get(Keys.SESSION_STATUS), message, notes)


def show_status(status: Status | None, message: Any, notes: Any) -> None:
    """Draw an upload's outcome in ``message`` and the file's warnings in ``notes``."""
    if not status:
        return
    kind, text, warnings = status
    # Both name the user's file and columns: shown as written, never as Markdown (a column "**note**" is not bold).
    (message.error if kind == "error" else message.success)(inline_text(text))
    if warnings:
        notes.warning("\n\n".join(inline_text(w) for w in warnings))
