"""The Sessions page's parts: the table of stored sessions (one row each, searchable), a session's details, the
bin of recently deleted sessions, opening a session for review with the model it was reviewed with, and the
delete/restore controls. Every call to the library goes through :mod:`ui.library`; user strings are shown as text.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np
import pandas as pd
import streamlit as st

from nnfb import BundleError, InputError, StoredRun, StoredSession
from ui import library, library_models
from ui.context import AppContext, session_source
from ui.keys import Keys
from ui.nav import go_to
from ui.state import pin_model, set_session
from ui.widgets import count_text, inline_text, strokes_text

CHOSEN = "sessions.chosen"
CONFIRM = "sessions.confirm_delete"
PROBLEM = "sessions.open_problem"  # (session id, message) of the last "Open for review" that could not open


# -- the table ----------------------------------------------------------------------------------------------------


def sessions_frame(
    sessions: Sequence[StoredSession], ratings: dict[int, tuple[float, float]], reasons: dict[int, str] | None = None
) -> pd.DataFrame:
    """The Sessions page's table: one row per stored session. "novice share" comes from the labels when the
    session has them, else from the model; the model's own rating is shown beside it, and in "current model" why
    it cannot rate a session (``reasons``: session id → words). Missing numbers are blank cells (the table's
    placeholder), never "None"."""
    reasons = reasons or {}
    rows = []
    for s in sessions:
        rated = ratings.get(s.id)
        share = s.novice_share if s.novice_share is not None else (rated[0] if rated else np.nan)
        source = "labels" if s.novice_share is not None else ("model" if rated else "")
        rows.append(
            {
                "id": s.id,
                "trainee": s.trainee or "",
                "session": s.session,
                "date": s.date or "",
                "strokes": s.n_strokes,
                "novice share": share,
                "from": source,
                "rated novice (model)": np.nan if rated is None else rated[0],
                "confidence (model)": np.nan if rated is None else rated[1],
                "runs": s.n_runs,
                "source file": s.source_name,
                "imported (UTC)": s.imported_at[:19].replace("T", " "),
                "current model": "" if rated else reasons.get(s.id, "cannot rate it"),
            }
        )
    columns = [
        "id",
        "trainee",
        "session",
        "date",
        "strokes",
        "novice share",
        "from",
        "rated novice (model)",
        "confidence (model)",
        "runs",
        "source file",
        "imported (UTC)",
        "current model",
    ]
    return pd.DataFrame(rows, columns=columns)


def sessions_columns() -> dict[str, Any]:
    """Column formats of :func:`sessions_frame` in ``st.dataframe``."""
    return {
        "id": st.column_config.NumberColumn("id", format="%d", width="small"),
        "novice share": st.column_config.ProgressColumn("novice share", min_value=0.0, max_value=1.0, format="percent"),
        "rated novice (model)": st.column_config.NumberColumn(format="percent"),
        "confidence (model)": st.column_config.NumberColumn(
            format="%.2f", help="Mean confidence that a stroke is expert-like, by the current model (0–1)."
        ),
    }


def runs_frame(runs: Sequence[StoredRun]) -> pd.DataFrame:
    """The feedback runs stored for a session, one row each, newest last."""
    rows = [
        {
            "run": r.id,
            "methods": ", ".join(r.methods),
            "model": r.model_id or "",
            "seed": r.seed,
            "results": r.n_results,
            "created (UTC)": r.created_at[:19].replace("T", " "),
        }
        for r in runs
    ]
    return pd.DataFrame(rows, columns=["run", "methods", "model", "seed", "results", "created (UTC)"])


def session_details(session: StoredSession) -> None:
    """An expander with a stored session's file, hash, features, model and feedback runs (user strings as text)."""
    runs = library.session_runs(session.id)
    model = library_models.session_model(session.id)
    decisions = library.decisions(session.id)
    with st.expander(
        f"Details: {count_text(len(runs), 'stored feedback run')}, {count_text(len(decisions), 'decision')}"
    ):
        st.text(
            f"File: {session.source_name}\nContent SHA-256: {session.content_sha256}\nImported: {session.imported_at}\n"
            f"Metrics: {', '.join(session.feature_names)}\n"
            + (
                "Model: " + (model.model_id or model.model_hash or "")
                if model.status == "stored"
                else f"Model: {model.message}"
            )
        )
        if runs:
            st.dataframe(runs_frame(runs), hide_index=True, placeholder="")


def filter_frame(frame: pd.DataFrame, text: str) -> pd.DataFrame:
    """Rows where every word of ``text`` occurs (case-insensitive) in the trainee, session, date or file name."""
    words = text.lower().split()
    if not words or frame.empty:
        return frame
    haystack = (
        frame["trainee"].astype(str)
        + " "
        + frame["session"].astype(str)
        + " "
        + frame["date"].astype(str)
        + " "
        + frame["source file"].astype(str)
        + " #"
        + frame["id"].astype(str)
    ).str.lower()
    keep = np.ones(len(frame), dtype=bool)
    for word in words:
        keep &= haystack.str.contains(word, regex=False).to_numpy()
    return frame[keep].reset_index(drop=True)


# -- the page's controls ------------------------------------------------------------------------------------------


def import_samples_button(container: Any) -> None:
    """Store the sample sessions (files already stored are recognised) and say what happened."""
    if not container.button(
        "Import the sample sessions",
        key="sessions.import_samples",
        icon=":material/download:",
        help="Stores the CSV files of sample_data/sessions; files already stored are recognised.",
    ):
        return
    try:
        results = library.import_samples()
    except InputError as err:
        st.error(f"Not imported — {inline_text(err)}")
    else:
        added = sum(len(r.created_ids) for r in results)
        again = sum(not r.created for r in results)
        if not added:  # nothing happened: not a success to celebrate
            files = "the sample file is" if again == 1 else f"all {again:,} sample files are"
            st.info(f"Nothing new to import: {files} stored already.")
        else:
            stored = f"; {count_text(again, 'file')} {'was' if again == 1 else 'were'} stored already" if again else ""
            st.success(f"Imported {count_text(added, 'new session')}{stored}.")


def recently_deleted() -> None:
    """The bin: sessions deleted within the retention period, and the control that restores one (shown also when
    every session of the library is in it)."""
    binned = library.deleted_sessions()
    if not binned:
        return
    with st.expander(f"Recently deleted ({len(binned)})"):
        pick = st.selectbox(
            "Deleted session",
            [s.id for s in binned],
            format_func=lambda i: next(
                f"#{s.id} · {s.trainee or '–'} · {s.session} · deleted "
                f"{(s.deleted_at or '')[:16].replace('T', ' ')} UTC"
                for s in binned
                if s.id == i
            ),
            key="sessions.binned",
        )
        if st.button("Restore it", key="sessions.restore", icon=":material/restore_from_trash:"):
            try:
                library.restore_session(pick)
            except InputError as err:
                st.error("Not restored:", icon=":material/error:")
                st.text(str(err))
            else:
                st.toast(f"Restored session #{pick}.")
                st.rerun()


def open_session(ctx: AppContext, chosen: StoredSession, with_current: bool = False) -> str | None:
    """Review ``chosen``: with the model it was reviewed with when the library still holds it, else (or with
    ``with_current``) with the current model; the reason when neither can be used."""
    model = library_models.session_model(chosen.id)
    digest = library_models.stored_hash(model)
    if digest is not None and not with_current:
        try:
            bundle, _ = library_models.load_model(digest)
        except (InputError, BundleError) as err:
            return f"The model this session was reviewed with cannot be loaded ({err}); retrain it or choose another."
        try:
            table = library.table_for_model(chosen, bundle)
        except InputError as err:
            return str(err)
        label = library.session_label(chosen)
        if digest != (ctx.model_source.stored or library_models.bundle_digest(ctx.bundle)):
            pin_model(digest, f"{label} ({model.model_id or digest[:12]})")
    else:
        if model.status == "gone" and not with_current:
            return model.message
        try:
            table = library.table_for_model(chosen, ctx.bundle)
        except InputError as err:
            return str(err)
        library_models.link_sessions([chosen.id], ctx.bundle, ctx.training)
    set_session(
        table, library.session_label(chosen), chosen.id, session_source(chosen.source_name, chosen.content_sha256)
    )
    return None


def session_actions(ctx: AppContext, chosen: StoredSession) -> None:
    """Open for review (and, when that fails, why and the way out), the trainee's progress, delete with a
    confirmation."""
    one, two, three = st.columns(3)
    if one.button(
        "Open for review",
        key="sessions.open",
        type="primary",
        icon=":material/timeline:",
        help="Reviews this session on the Session, Stroke and Report pages with the model it was reviewed with "
        "(kept in the library), or the current model if none is recorded.",
    ):
        problem = open_session(ctx, chosen)
        if problem is None:
            go_to("pages/session.py")
        st.session_state[PROBLEM] = (chosen.id, problem)
    if chosen.trainee and two.button(
        f"Progress of {inline_text(chosen.trainee)}", key="sessions.progress", icon=":material/trending_up:"
    ):
        st.session_state[Keys.PROGRESS_TRAINEE] = chosen.trainee
        go_to("pages/progress.py")
    if three.button("Delete…", key="sessions.delete", icon=":material/delete:"):
        st.session_state[CONFIRM] = True

    problem = st.session_state.get(PROBLEM)
    if problem is not None and problem[0] == chosen.id:
        st.error("This session cannot be opened as it was:", icon=":material/error:")
        st.text(problem[1])  # may name ids and metrics from the data: text
        if not library.missing_features(chosen, ctx.bundle) and st.button(
            "Open it with the current model instead",
            key="sessions.open_current",
            help="Reviews it with the model in the sidebar, which has this session's metrics.",
        ):
            if open_session(ctx, chosen, with_current=True) is None:
                st.session_state.pop(PROBLEM, None)
                go_to("pages/session.py")
    if st.session_state.get(CONFIRM):
        _confirm_delete(chosen)


def _confirm_delete(chosen: StoredSession) -> None:
    st.warning(
        f"Delete session #{chosen.id} ({inline_text(chosen.session)} of {inline_text(chosen.trainee or 'no trainee')}, "
        f"{strokes_text(chosen.n_strokes)}) with its {count_text(chosen.n_runs, 'feedback run')} and decisions? It "
        f"moves to the bin, where it can be restored for {library.retention_days()} days."
    )
    yes, no = st.columns(2)
    if yes.button("Yes, delete it", key="sessions.delete_yes", type="primary"):
        library.delete_session(chosen.id)
        st.session_state[CONFIRM] = False
        st.session_state.pop(CHOSEN, None)
        note = ""
        opened = st.session_state.get(Keys.OPENED_SESSION)
        if opened is not None and opened[2] == chosen.id:
            # A deleted session is not to be shown any more: the pages go back to a sample session.
            st.session_state.pop(Keys.OPENED_SESSION)
            note = " It is no longer under review; the pages show a sample session."
        st.toast(f"Deleted session #{chosen.id}; restore it below within {library.retention_days()} days.{note}")
        st.rerun()
    if no.button("Cancel", key="sessions.delete_no"):
        st.session_state[CONFIRM] = False
        st.rerun()
