"""Progress: one trainee's stored sessions over time — how many strokes the model rates novice, the mean confidence,
which advice NNFB gives again and again — two sessions side by side, and the cohort of trainees. Every session is
rated by one model, named at the top: the current one."""

from __future__ import annotations

import pandas as pd
import streamlit as st

from nnfb import InputError, is_novice
from nnfb.plots.progress import advice_counts, advice_figure, progress_figure, top_advice
from ui import library
from ui.config import MODEL_LABELS
from ui.figures import readable_progress, show_figure
from ui.frame import page_context
from ui.keys import Keys
from ui.progress import SessionView, cohort_frame, experts_ranges, metrics_side_by_side, recurring_advice
from ui.state import pin_model
from ui.widgets import metric_delta, plain_caption, show_table

ctx = page_context()
st.title("Progress")
try:
    trainees = library.trainees()
except InputError as err:
    st.error(str(err))
    st.stop()
if not trainees:
    st.info(
        "The session library has no trainee yet: import sessions on the Sessions page (or with "
        "`python -m nnfb sessions import`)."
    )
    st.stop()
if st.session_state.get(Keys.PROGRESS_TRAINEE) not in trainees:
    # Start with the trainee who has the most sessions: that is where progress shows.
    counts = {t: len(library.list_sessions(trainee=t)) for t in trainees}
    st.session_state[Keys.PROGRESS_TRAINEE] = max(trainees, key=lambda t: counts[t])
trainee = st.selectbox("Trainee", trainees, key=Keys.PROGRESS_TRAINEE)
sessions = library.list_sessions(trainee=trainee)
kinds = " + ".join(MODEL_LABELS.get(k, k) for k in ctx.bundle.models)
plain_caption(
    f"{len(sessions)} stored session(s) of {trainee}, oldest first (by date when known, else by session name). "
    f"Every session is rated by one model, the current one: {kinds} trained on "
    f"{ctx.bundle.training.get('n_strokes', 0):,} strokes of {ctx.source_label} (model {ctx.bundle.model_id}).",
    [trainee, ctx.source_label],
)

ratings = library.model_ratings(sessions, ctx.bundle)
usable = [s for s in sessions if s.id in ratings]
skipped = [s for s in sessions if s.id not in ratings]
if skipped:
    st.warning(
        f"{len(skipped)} session(s) of this trainee were recorded with other metrics than the current model's, so "
        "it cannot rate them (the list says which metrics they lack). To see them, choose their model below, or "
        "the training data they were recorded for in the sidebar.",
        icon=":material/info:",
    )
    st.text(
        "\n".join(
            f"{s.session} (#{s.id}): missing {', '.join(library.missing_features(s, ctx.bundle)) or 'nothing'}"
            for s in skipped
        )
    )
    model = library.session_model(skipped[0].id)
    if model.status == "stored" and st.button(
        f"Rate with the model {skipped[0].session} was reviewed with",
        key="progress.use_model",
        help="Makes that stored model the current one (every page uses it) and rates this trainee's sessions with it.",
    ):
        pin_model(model.model_hash, f"{library.session_label(skipped[0])} ({model.model_id or model.model_hash[:12]})")
        st.rerun()
if not usable:
    st.stop()

# Two sessions may share a name (e.g. the same session number in two procedures): keep the x labels distinct.
names = [s.session for s in usable]
labels = [f"{s.session} (#{s.id})" if names.count(s.session) > 1 else s.session for s in usable]
if len(usable) == 1:
    st.info("Only one session so far: progress shows once the trainee has more.")
first, last = ratings[usable[0].id], ratings[usable[-1].id]
a, b, c = st.columns(3)
a.metric("Sessions", len(usable))
b.metric(
    "Rated novice, latest session",
    f"{last[0]:.0%}",
    **metric_delta(
        last[0] - first[0],
        f"{(last[0] - first[0]) * 100:+.0f} points since the first",
        digits=2,
        inverse=True,
        unchanged="same as the first",
    ),
)
c.metric(
    "Mean confidence, latest",
    f"{last[1]:.2f}",
    **metric_delta(last[1] - first[1], f"{last[1] - first[1]:+.2f} since the first", unchanged="same as the first"),
    help="Mean confidence that a stroke is expert-like (0–1).",
)
show_figure(
    readable_progress(
        progress_figure(
            labels,
            [ratings[s.id][0] for s in usable],
            [ratings[s.id][1] for s in usable],
            strokes=[s.n_strokes for s in usable],
            title=f"{trainee}: share of strokes rated novice and mean confidence per session",
        )
    ),
    key="progress.figure",
)

# -- recurring advice -----------------------------------------------------------------------------------------
st.subheader("Which advice recurs")
st.caption(
    "NNFB's suggestion for every stroke the network rates novice, with the current settings (C, ranges, λ). "
    "Computed once per session and kept in the library."
)
per_session = []
progress = st.progress(0.0, text="Finding NNFB's advice for each session…")
for i, s in enumerate(usable):
    try:
        table = library.table_for_model(s, ctx.bundle)
        run = library.nnfb_run(s, table, ctx.bundle, ctx.settings, ctx.method_params.get("nnfb", {}), ctx.seed)
    except InputError as err:
        st.warning(f"No advice for session #{s.id}:", icon=":material/warning:")
        st.text(str(err))
        table, run = None, None
    per_session.append((table, run))
    progress.progress((i + 1) / len(usable), text=f"Advice for session {i + 1} of {len(usable)} ready")
progress.empty()

counts = [advice_counts(run.results) if run else {} for _, run in per_session]
novices = [sum(r.predicted_novice for r in run.results) if run else 0 for _, run in per_session]
feature_labels = {f.name: f.label for f in ctx.bundle.schema.features}
show_figure(
    advice_figure(
        labels,
        counts,
        novice_strokes=novices,
        labels=feature_labels,
        title="Share of the session's novice strokes that got each advice",
    ),
    key="progress.advice",
)
rows = []
for label, s, count, n in zip(labels, usable, counts, novices, strict=True):
    top = top_advice(count)
    rows.append(
        {
            "session": label,
            "date": s.date or "",
            "strokes": s.n_strokes,
            "rated novice": n,
            "most frequent advice": "" if top is None else f"{top[0][1]} {feature_labels.get(top[0][0], top[0][0])}",
            "feature": "" if top is None else top[0][0],
            "direction": "" if top is None else top[0][1],
            "of novice strokes": float("nan") if top is None or not n else top[1] / n,
        }
    )
show_table(
    pd.DataFrame(rows),
    key="progress.table",
    column_config={"of novice strokes": st.column_config.NumberColumn(format="percent")},
)

# -- two sessions side by side --------------------------------------------------------------------------------
st.subheader("Compare two sessions")
if len(usable) < 2:
    st.caption("With a second session of this trainee, the two can be compared here.")
else:
    positions = list(range(len(usable)))
    left, right = st.columns(2)
    one = left.selectbox("Session A", positions, index=0, format_func=labels.__getitem__, key="progress.compare_a")
    two = right.selectbox(
        "Session B", positions, index=len(usable) - 1, format_func=labels.__getitem__, key="progress.compare_b"
    )
    views = []
    ranges: dict[str, tuple[float, float]] = {}
    for column, index in ((left, one), (right, two)):
        s, (table, run) = usable[index], per_session[index]
        if table is None or run is None:
            column.warning("No advice for this session (see above).")
            continue
        share, confidence = ratings[s.id]
        n_novice = sum(is_novice(r.p_expert_before) for r in run.results)
        views.append(SessionView(labels[index], table.X, share, confidence, counts[index], n_novice))
        ranges = ranges or experts_ranges(run.settings.get("advice_ranges"), ctx.bundle)
        x, y = column.columns(2)
        x.metric("Rated novice", f"{share:.0%}", help=f"{s.n_strokes:,} strokes")
        y.metric("Mean confidence", f"{confidence:.2f}")
    if len(views) == 2:
        if views[0].label == views[1].label:
            st.caption("Choose two different sessions to compare them.")
        else:
            st.markdown(
                "**Every metric against the experts' range** (the median stroke and the share of strokes "
                "inside the range)"
            )
            frame = metrics_side_by_side(ctx.bundle, ranges, views)
            show_table(
                frame,
                key="progress.compare_metrics",
                column_config={
                    c: st.column_config.ProgressColumn(c, min_value=0.0, max_value=1.0, format="percent")
                    for c in frame.columns
                    if c.endswith("in experts' range")
                },
            )
            st.markdown("**The advice NNFB gives most often** (share of each session's novice strokes)")
            advice = recurring_advice(ctx.bundle, views)
            show_table(
                advice,
                key="progress.compare_advice",
                column_config={
                    c: st.column_config.NumberColumn(c, format="percent")
                    for c in advice.columns
                    if c.endswith("of novice strokes")
                },
            )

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
