"""Sessions: every session kept in the library — search, sort, open one for review with the model it was reviewed
with, add files, delete (restorable for the library's retention period). The parts: :mod:`ui.sessions`."""

from __future__ import annotations

import streamlit as st

from ui import library
from ui.frame import page_context
from ui.sessions import (
    CHOSEN,
    CONFIRM,
    filter_frame,
    import_samples_button,
    recently_deleted,
    session_actions,
    session_details,
    sessions_columns,
    sessions_frame,
)
from ui.uploads import library_uploader
from ui.widgets import show_table, strokes_text

ctx = page_context()
st.title("Sessions")
st.caption(
    "The session library keeps every stored session with its strokes, the model and training table it was "
    "reviewed with, the feedback runs and your decisions."
)
with st.expander("Where the library is kept (for administrators)"):
    st.text(f"File: {library.db_path()}")  # an administrator's path: text, never Markdown
    st.caption("Set NNFB_DB (or nnfb_db in Streamlit's secrets) to use another file.")

# -- adding sessions ------------------------------------------------------------------------------------------
left, right = st.columns([1, 2])
import_samples_button(left)
library_uploader(right, ctx.bundle)

# -- the list -------------------------------------------------------------------------------------------------
sessions = library.stored_or_stop(
    library.list_sessions,
    "The library is empty: import the sample sessions above, upload session files, or run "
    "`python -m nnfb sessions import FILE.csv`.",
    also=recently_deleted,
)

with st.spinner("Rating the stored sessions with the current model…"):
    ratings = library.model_ratings(sessions, ctx.bundle)
reasons = {
    s.id: "other metrics (missing: " + library.missing_metrics(s, ctx.bundle) + ")"
    for s in sessions
    if s.id not in ratings and library.missing_features(s, ctx.bundle)
}
frame = sessions_frame(sessions, ratings, reasons)
search = st.text_input(
    "Search",
    key="sessions.search",
    persist_state="session",  # still there when the educator comes back from the session opened
    placeholder="trainee, session, date or file name",
    help="Every word must occur; click a column header to sort.",
)
shown = filter_frame(frame, search)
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
    shown, on_select=_pick_row, selection_mode="single-row", key="sessions.table", column_config=sessions_columns()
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
    format_func=lambda i: f"#{i} · {by_id[i].trainee or '–'} · {by_id[i].session} · {strokes_text(by_id[i].n_strokes)}",
)
chosen = by_id[int(st.session_state[CHOSEN])]
session_actions(ctx, chosen)
session_details(chosen)
recently_deleted()
