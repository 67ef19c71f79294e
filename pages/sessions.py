"""Sessions: every session kept in the library — search, sort, open one for review with the model it was reviewed
with, add files, delete (restorable for the library's retention period)."""

from __future__ import annotations

import streamlit as st

from nnfb import BundleError, InputError
from ui import library
from ui.context import session_source
from ui.frame import page_context
from ui.keys import Keys
from ui.nav import go_to
from ui.state import pin_model, set_session
from ui.uploads import library_uploader
from ui.widgets import inline_text, show_table

CHOSEN = "sessions.chosen"
CONFIRM = "sessions.confirm_delete"
PROBLEM = "sessions.open_problem"  # (session id, message) of the last "Open for review" that could not open

ctx = page_context()
st.title("Sessions")
st.caption(
    f"The session library in `{library.db_path()}` keeps every stored session with its strokes, the model and "
    "training table it was reviewed with, the feedback runs and your decisions. Set NNFB_DB (or `nnfb_db` in "
    "Streamlit's secrets) to use another file."
)

# -- adding sessions ------------------------------------------------------------------------------------------
left, right = st.columns([1, 2])
if left.button(
    "Import the sample sessions",
    key="sessions.import_samples",
    icon=":material/download:",
    help="Stores the CSV files of sample_data/sessions; files already stored are recognised.",
):
    try:
        results = library.import_samples()
    except InputError as err:
        st.error(f"Not imported — {inline_text(err)}")
    else:
        added = sum(len(r.created_ids) for r in results)
        again = sum(not r.created for r in results)
        st.success(f"Imported {added} new session(s); {again} file(s) were stored already.")
library_uploader(right, ctx.bundle)


def _recently_deleted() -> None:
    """The bin: sessions deleted within the retention period, and the control that restores one (shown also when
    every session of the library is in it)."""
    binned = library.deleted_sessions()
    if binned:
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


# -- the list -------------------------------------------------------------------------------------------------
try:
    sessions = library.list_sessions()
except InputError as err:
    st.error(str(err))
    st.stop()
if not sessions:
    st.info(
        "The library is empty: import the sample sessions above, upload session files, or run "
        "`python -m nnfb sessions import FILE.csv`."
    )
    _recently_deleted()
    st.stop()

with st.spinner("Rating the stored sessions with the current model…"):
    ratings = library.model_ratings(sessions, ctx.bundle)
reasons = {
    s.id: "other metrics (missing: " + ", ".join(library.missing_features(s, ctx.bundle)) + ")"
    for s in sessions
    if s.id not in ratings and library.missing_features(s, ctx.bundle)
}
frame = library.sessions_frame(sessions, ratings, reasons)
search = st.text_input(
    "Search",
    key="sessions.search",
    placeholder="trainee, session, date or file name",
    help="Every word must occur; click a column header to sort.",
)
shown = library.filter_frame(frame, search)
a, b, c = st.columns(3)
a.metric("Stored sessions", f"{len(sessions):,}")
b.metric("Trainees", f"{len({s.trainee for s in sessions if s.trainee}):,}")
c.metric("Strokes", f"{sum(s.n_strokes for s in sessions):,}")
if shown.empty:
    st.info("No stored session matches the search; clear it to see them all.")
    st.stop()


def _pick_row() -> None:
    rows = st.session_state["sessions.table"].selection.rows
    if rows:
        st.session_state[CHOSEN] = int(shown.iloc[rows[0]]["id"])
        st.session_state[CONFIRM] = False


show_table(
    shown,
    on_select=_pick_row,
    selection_mode="single-row",
    key="sessions.table",
    column_config=library.sessions_columns(),
)
st.caption(
    '**novice share**: from the session\'s labels when it has them ("from" says which), else the share the '
    "current model rates novice. A session recorded with other metrics cannot be rated by this model; open it "
    "for review and it is reviewed with the model it was reviewed with before. Click a row to choose a session."
)

# -- one session ----------------------------------------------------------------------------------------------
by_id = {s.id: s for s in sessions}
ids = [int(i) for i in shown["id"]]
if st.session_state.get(CHOSEN) not in ids:
    st.session_state[CHOSEN] = ids[0]
st.selectbox(
    "Session",
    ids,
    key=CHOSEN,
    format_func=lambda i: f"#{i} · {by_id[i].trainee or '–'} · {by_id[i].session} · {by_id[i].n_strokes:,} strokes",
)
chosen = by_id[int(st.session_state[CHOSEN])]


def _open(with_current: bool = False) -> str | None:
    """Review ``chosen``: with the model it was reviewed with when the library still holds it, else (or with
    ``with_current``) with the current model; the reason when neither can be used."""
    model = library.session_model(chosen.id)
    if model.status == "stored" and not with_current:
        try:
            bundle, _ = library.load_model(model.model_hash)
        except (InputError, BundleError) as err:
            return f"The model this session was reviewed with cannot be loaded ({err}); retrain it or choose another."
        try:
            table = library.table_for_model(chosen, bundle)
        except InputError as err:
            return str(err)
        label = library.session_label(chosen)
        if model.model_hash != (ctx.model_source.stored or library.bundle_digest(ctx.bundle)):
            pin_model(model.model_hash, f"{label} ({model.model_id or model.model_hash[:12]})")
    else:
        if model.status == "gone" and not with_current:
            return model.message
        try:
            table = library.table_for_model(chosen, ctx.bundle)
        except InputError as err:
            return str(err)
        library.link_sessions([chosen.id], ctx.bundle, ctx.training)
    set_session(
        table, library.session_label(chosen), chosen.id, session_source(chosen.source_name, chosen.content_sha256)
    )
    return None


one, two, three = st.columns(3)
if one.button(
    "Open for review",
    key="sessions.open",
    type="primary",
    icon=":material/timeline:",
    help="Reviews this session on the Session, Stroke and Report pages with the model it was reviewed with (kept "
    "in the library), or the current model if none is recorded.",
):
    problem = _open()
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
        if _open(with_current=True) is None:
            st.session_state.pop(PROBLEM, None)
            go_to("pages/session.py")

if st.session_state.get(CONFIRM):
    st.warning(
        f"Delete session #{chosen.id} ({inline_text(chosen.session)} of {inline_text(chosen.trainee or 'no trainee')}, "
        f"{chosen.n_strokes:,} strokes) with its {chosen.n_runs} feedback run(s) and decisions? It moves to the "
        f"bin, where it can be restored for {library.retention_days()} days."
    )
    yes, no = st.columns(2)
    if yes.button("Yes, delete it", key="sessions.delete_yes", type="primary"):
        library.delete_session(chosen.id)
        st.session_state[CONFIRM] = False
        st.session_state.pop(CHOSEN, None)
        st.toast(f"Deleted session #{chosen.id}; restore it below within {library.retention_days()} days.")
        st.rerun()
    if no.button("Cancel", key="sessions.delete_no"):
        st.session_state[CONFIRM] = False
        st.rerun()

library.session_details(chosen)

_recently_deleted()
