"""The dashboard's side of the session library (:class:`nnfb.SessionStore`): the one place where the dashboard calls
the store, and the per-session numbers the Sessions and Progress pages show. Uploads reach the library through
:mod:`ui.uploads`, which calls the functions here.

Every call passes ``actor=`` :func:`current_actor` (:mod:`ui.auth`) — ``None`` for the single-user install on this
machine, else the signed-in educator: every call here then sees and changes only what that educator may (their own
sessions; an administrator all), and the library's audit records who imported, deleted, restored or decided.

What the library keeps for a review (issue 14): the sessions, the training tables and models they were reviewed
with (stored by content when a session is linked to a model: :func:`ui.library_models.link_sessions`, the
models' and training tables' side, in its own module), the educators' decisions
and the feedback runs. A stored model is loaded back checked (:meth:`SessionStore.load_model`), so "Open for
review" works after a server restart.

The database file is, in this order: the environment variable ``NNFB_DB``; ``nnfb_db`` in Streamlit's secrets
(``.streamlit/secrets.toml``); ``~/.local/share/nnfb/sessions.db``.
"""

from __future__ import annotations

import os
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any, TypeVar

import numpy as np
import streamlit as st

from nnfb import (
    DB_ENV,
    Decision,
    FeatureSpec,
    FeedbackRun,
    FeedbackSettings,
    ImportResult,
    InputError,
    ModelBundle,
    SessionStore,
    StoredRun,
    StoredSession,
    StrokeTable,
    decisions_csv,
    generate_feedback,
    resolve_db_path,
    validate_frame,
)
from ui.auth import current_actor
from ui.cache import session_ratings
from ui.config import SESSIONS_DIR

SECRET_KEY = "nnfb_db"
LOCAL = "local"  # how the single-user install (no login) is named as the educator of a decision
T = TypeVar("T")


def educator_name(name: str | None) -> str:
    """How a decision's educator is shown: the username, or ``local`` for the single-user install."""
    return name or LOCAL


def db_path() -> Path:
    """The library's file: ``$NNFB_DB``, else the ``nnfb_db`` secret, else the default location."""
    if os.environ.get(DB_ENV, "").strip():
        return resolve_db_path()
    try:
        secret = st.secrets.get(SECRET_KEY)
    except (FileNotFoundError, st.errors.StreamlitSecretNotFoundError):  # no secrets file: not an error
        secret = None
    return resolve_db_path(str(secret) if secret else None)


_PURGED: set[Path] = set()  # libraries whose bin this server process has emptied of expired sessions


def get_store() -> SessionStore:
    """The session library of this run (a new light object each time: the path may change between runs).

    The first time a server process opens a library, the sessions deleted longer ago than the retention period
    are removed for good (``purge_expired``, audited): the bin's promise holds without a daily job."""
    path = db_path()
    store = SessionStore(path)
    if path not in _PURGED:
        store.purge_expired()
        _PURGED.add(path)
    return store


# -- sessions -----------------------------------------------------------------------------------------------------


def stored_or_stop(read: Callable[[], list[T]], empty: str, *, also: Callable[[], None] | None = None) -> list[T]:
    """What ``read()`` finds in the library, for a page that has nothing to show without it. The page stops when the
    library cannot be opened (its InputError shown as an error) or holds nothing (``empty`` shown, then what ``also``
    draws)."""
    try:
        found = read()
    except InputError as err:
        st.error(str(err))
        st.stop()
    if not found:
        st.info(empty)
        if also is not None:
            also()
        st.stop()
    return found


def list_sessions(trainee: str | None = None) -> list[StoredSession]:
    return get_store().list_sessions(trainee=trainee, actor=current_actor())


def trainees() -> list[str]:
    return get_store().trainees(actor=current_actor())


def get_session(session_id: int) -> StoredSession:
    return get_store().get_session(int(session_id), actor=current_actor())


def import_table(table: StrokeTable, name: str) -> ImportResult:
    """Store a validated table, one session per (participant, session) pair (already stored ones are found)."""
    return get_store().import_table(table, name, actor=current_actor())


def import_samples() -> list[ImportResult]:
    """Store every sample session of ``sample_data/sessions`` (already stored ones are recognised)."""
    store = get_store()
    return [store.import_file(path, actor=current_actor()) for path in sorted(SESSIONS_DIR.glob("*.csv"))]


def delete_session(session_id: int) -> StoredSession:
    """Move a session to the bin (restorable within the library's retention period)."""
    return get_store().delete_session(int(session_id), actor=current_actor())


def restore_session(session_id: int) -> StoredSession:
    return get_store().restore_session(int(session_id), actor=current_actor())


def deleted_sessions() -> list[StoredSession]:
    return get_store().deleted_sessions(actor=current_actor())


def retention_days() -> int:
    return get_store().retention.days


def session_runs(session_id: int) -> list[StoredRun]:
    return get_store().runs(int(session_id), actor=current_actor())


def find_session_id(table: StrokeTable) -> int | None:
    """The stored session holding exactly ``table``'s strokes (same fingerprint), if the library has one."""
    fingerprint = table.fingerprint
    try:
        found = [s.id for s in list_sessions() if s.fingerprint == fingerprint]
    except InputError:
        return None
    return found[-1] if found else None


def missing_features(session: StoredSession, bundle: ModelBundle) -> list[str]:
    """The model's metrics that the stored session does not have (empty when it fits)."""
    return [f for f in bundle.feature_names if f not in session.feature_names]


def missing_metrics(session: StoredSession, bundle: ModelBundle) -> str:
    """:func:`missing_features` as the pages say it: the metrics' labels (``"path length (mm), jerk (mm/s³)"``), or
    ``"every metric of this model"`` when the session has none of them ("" when it fits)."""
    missing = missing_features(session, bundle)
    if missing and len(missing) == len(bundle.feature_names):
        return "every metric of this model"
    return ", ".join(bundle.schema[f].label for f in missing)


def table_for_model(session: StoredSession, bundle: ModelBundle) -> StrokeTable:
    """A stored session restricted to the model's features and schema, ready for the review pages.

    Raises :class:`InputError` saying which of the model's metrics the session lacks (the fix is another model,
    never renaming a column of a stored session).
    """
    missing = missing_features(session, bundle)
    if missing:
        theirs = ", ".join(FeatureSpec(name).label for name in session.feature_names)
        ours = ", ".join(bundle.schema[name].label for name in bundle.feature_names)
        raise InputError(
            f"Session #{session.id} was recorded with other metrics ({theirs}) than this model's ({ours}; missing: "
            f"{missing_metrics(session, bundle)}); review it with the model it was made for: choose that training "
            "data in the sidebar."
        )
    return validate_frame(
        get_store().session_frame(session.id, actor=current_actor()),
        name=f"{session.session} ({session.source_name})",
        features=list(bundle.feature_names),
        schema=bundle.schema,
        content_hash=session.content_sha256,
    )


def session_label(session: StoredSession) -> str:
    """How an opened stored session is named in the sidebar and page captions."""
    who = f"{session.trainee} · " if session.trainee else ""
    return f"Library #{session.id}: {who}{session.session}"


# -- decisions ----------------------------------------------------------------------------------------------------


def record_decision(
    session_id: int,
    position: int,
    action: str,
    *,
    method: str | None,
    changes: Sequence[Any] = (),
    note: str | None = None,
) -> Decision:
    """Store an educator's decision on the suggestion for stroke ``position`` of a stored session (one
    transaction, with who and when)."""
    return get_store().record_decision(
        int(session_id),
        int(position),
        action,
        method=method,
        changes=list(changes) or None,
        note=note,
        actor=current_actor(),
    )


def decisions(session_id: int, history: bool = False) -> list[Decision]:
    """A stored session's current decisions (latest per stroke), or every one with ``history``."""
    return get_store().decisions(int(session_id), history=history, actor=current_actor())


def decisions_files(items: Sequence[Decision]) -> dict[str, str]:
    """The decisions as CSV (formula-safe) and JSON text, for downloads."""
    import json

    return {"csv": decisions_csv(items), "json": json.dumps([d.to_dict() for d in items], indent=2)}


# -- ratings and runs ---------------------------------------------------------------------------------------------


def _feature_values(session_ids: Sequence[int], features: Sequence[str]) -> dict[int, np.ndarray]:
    return get_store().feature_values(session_ids, features, actor=current_actor())


def model_ratings(sessions: Sequence[StoredSession], bundle: ModelBundle) -> dict[int, tuple[float, float]]:
    """Per session id: (share of strokes the network rates novice, mean confidence that a stroke is expert-like);
    cached per model and session content. Sessions without the model's metrics are left out (see
    :func:`missing_features` for why)."""
    return session_ratings(str(db_path()), [(s.id, s.content_sha256) for s in sessions], bundle, _feature_values)


def nnfb_run(
    session: StoredSession,
    table: StrokeTable,
    bundle: ModelBundle,
    settings: FeedbackSettings,
    params: dict[str, Any],
    seed: int,
) -> FeedbackRun:
    """NNFB's feedback for a stored session with these settings: read from the library when it was computed
    before with the same model, settings, parameters and seed; else computed now and stored (so the report of
    that session can be rebuilt later exactly). The run does not change the model the session is reviewed with."""
    store, actor = get_store(), current_actor()
    wanted = {
        "methods": ["nnfb"],
        "model_id": bundle.model_id,
        "random_state": int(seed),
        "method_params": {"nnfb": dict(params)},
        **settings.to_dict(),
    }
    found = store.find_run(session.id, wanted, actor=actor)
    if found is not None:
        return store.load_run(found, actor=actor)
    run = generate_feedback(
        bundle, table, methods=["nnfb"], settings=settings, method_params={"nnfb": params}, random_state=seed
    )
    store.save_run(session.id, run, actor=actor)
    return run
