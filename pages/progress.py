"""Progress: one trainee's stored sessions over time — how many strokes the model rates novice, the mean confidence,
which advice NNFB gives again and again — two sessions side by side, and the cohort of trainees. Every session is
rated by one model, named at the top: the current one. The parts: :mod:`ui.progress_view` (drawing) and
:mod:`ui.progress` (the tables)."""

from __future__ import annotations

import streamlit as st

from ui import library
from ui.config import MODEL_LABELS
from ui.frame import page_context
from ui.keys import Keys
from ui.progress import cohort_frame, default_trainee, distinct_labels, under_review_trainee
from ui.progress_view import SCOPE, advice_per_session, compare_two, headline, recurring, unrated_sessions
from ui.widgets import count_text, plain_caption, show_table

ctx = page_context()
st.title("Progress")
trainees = library.stored_or_stop(
    library.trainees,
    "The session library has no trainee yet: import sessions on the Sessions page (or with "
    "`python -m nnfb sessions import`).",
)
if st.session_state.get(Keys.PROGRESS_TRAINEE) not in trainees:
    st.session_state[Keys.PROGRESS_TRAINEE] = default_trainee(
        trainees, library.list_sessions(), ctx.bundle, under_review_trainee(ctx)
    )
trainee = st.selectbox("Trainee", trainees, key=Keys.PROGRESS_TRAINEE, persist_state=SCOPE)
sessions = library.list_sessions(trainee=trainee)
kinds = " + ".join(MODEL_LABELS.get(k, k) for k in ctx.bundle.models)
plain_caption(
    f"{count_text(len(sessions), 'stored session')} of {trainee}, oldest first (by date when known, else by session "
    "name). "
    f"Every session is rated by one model, the current one: {kinds} trained on "
    f"{ctx.bundle.training.get('n_strokes', 0):,} strokes of {ctx.source_label} (model {ctx.bundle.model_id}).",
    [trainee, ctx.source_label],
)

ratings = library.model_ratings(sessions, ctx.bundle)
usable = [s for s in sessions if s.id in ratings]
skipped = [s for s in sessions if s.id not in ratings]
if skipped:
    unrated_sessions(ctx, skipped)
if not usable:
    st.stop()
labels = distinct_labels(usable)
headline(trainee, usable, labels, ratings, len(sessions))

# -- recurring advice -----------------------------------------------------------------------------------------
st.subheader("Which advice recurs")
st.caption(
    "NNFB's suggestion for every stroke the network rates novice, with the current settings (C, ranges, λ). "
    "Computed once per session and kept in the library."
)
per_session = advice_per_session(ctx, usable)
advice, _ = recurring(ctx, usable, labels, per_session)

# -- two sessions side by side --------------------------------------------------------------------------------
st.subheader("Compare two sessions")
compare_two(ctx, usable, labels, ratings, per_session, advice)

# -- the cohort -----------------------------------------------------------------------------------------------
st.subheader("All trainees")
everyone = library.list_sessions()
cohort = cohort_frame(everyone, library.model_ratings(everyone, ctx.bundle))
st.caption(
    "Every trainee in the library, rated by the same model: the novice share of the first and the latest "
    "session it can rate, and the change in percentage points (fewer novice strokes is progress)."
)
show_table(
    cohort,
    key="progress.cohort",
    column_config={
        c: st.column_config.ProgressColumn(c, min_value=0.0, max_value=1.0, format="percent")
        for c in ("novice share, first", "novice share, latest")
    },
)
