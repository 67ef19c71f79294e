"""Session: every stroke's confidence (that it is expert-like) over the session, the strokes table with NNFB's
suggestion and whether it is enough, and a way to open a stroke. A file with several sessions shows one at a time
(the picker on top)."""

from __future__ import annotations

import numpy as np
import streamlit as st

from nnfb import NOVICE_THRESHOLD
from nnfb.plots.session import feature_ranges, probability_timeline
from ui.advice import REACH_FILTERS, REACHES, advice_band, keep_by_reach, reach_label
from ui.cache import feedback_for, session_probabilities
from ui.figures import show_figure
from ui.frame import review_context
from ui.nav import go_to
from ui.state import select_stroke, selected_stroke
from ui.widgets import CONFIDENCE, CONFIDENCE_HELP, plain_caption, session_picker, show_table, strokes_frame

ctx = review_context()
session = ctx.session
st.title("Session")
session_picker(ctx)
plain_caption(
    f"{ctx.session_label} · {len(session):,} strokes · model: {ctx.source_label}", [ctx.session_label, ctx.source_label]
)

p = session_probabilities(ctx)
novice = p < NOVICE_THRESHOLD

# -- NNFB's suggestion for every novice stroke (one cached run, shared with the Tuning page) --------------------
all_novice = np.flatnonzero(novice)
with st.spinner("Finding a suggestion for every novice stroke…"):
    run = feedback_for(ctx, "nnfb", rows=all_novice.tolist())
by_row = {r.row: r for r in run.results}
reach = [reach_label(by_row.get(r)) for r in range(len(session))]

# -- filters --------------------------------------------------------------------------------------------------
participants = session.column_or_none("participant")
choices = sorted({p_ for p_ in participants if p_ is not None})
widths = [1.4, 1.6, 1.6, 2.0] if len(choices) > 1 else [1.4, 1.6, 2.4]
left, reach_col, *middle, right = st.columns(widths, vertical_alignment="bottom")
only_novice = left.toggle(
    "Novice strokes only", key="session.only_novice", help=f"Strokes the model rates below {NOVICE_THRESHOLD:g}."
)
keep = novice.copy() if only_novice else np.ones(len(session), dtype=bool)
by_reach = reach_col.selectbox(
    "NNFB's suggestion",
    list(REACH_FILTERS),
    format_func=REACH_FILTERS.get,
    key="session.reach",
    help="Keep the strokes whose suggestion makes them expert-like, or those where it is not enough (no allowed "
    "change is, or the preference for small changes chose a smaller one).",
)
keep &= np.array([keep_by_reach(label, by_reach) for label in reach], dtype=bool)
if len(choices) > 1:
    picked = middle[0].multiselect("Participants", choices, key="session.participants", placeholder="All participants")
    if picked:
        keep &= np.isin(np.asarray(participants, dtype=object), picked)
times = session.frame["time"].to_numpy(dtype=float) if "time" in session.frame.columns else None
if times is not None and len(times) and float(times.min()) < float(times.max()):
    low, high = float(np.floor(times.min())), float(np.ceil(times.max()))
    window = right.slider("Time in the session (s)", low, high, (low, high), step=1.0, key="session.time")
    keep &= (times >= window[0]) & (times <= window[1])
rows = np.flatnonzero(keep)

a, b, c, d = st.columns(4)
a.metric("Strokes shown", f"{len(rows):,} of {len(session):,}")
b.metric("Rated novice", f"{int(novice[rows].sum()):,}")
enough = sum(reach[r] == REACHES["reached"] for r in rows)
d.metric(
    "Made expert-like",
    f"{enough:,} of {int(novice[rows].sum()):,}",
    help="Novice strokes shown whose suggestion makes them expert-like on the network; for the others the Stroke "
    "page says why not, and what would be enough.",
)
c.metric(
    "Mean confidence",
    f"{p[rows].mean():.2f}" if len(rows) else "–",
    help="Mean confidence that a stroke is expert-like (neural network, 0–1).",
)
if not len(rows):
    st.info("No stroke matches the filters; widen the time range, show all participants or every suggestion.")
    st.stop()

# -- timeline -------------------------------------------------------------------------------------------------
ids = session.stroke_ids()
show_figure(
    probability_timeline(
        p[rows],
        stroke_ids=[ids[r] for r in rows],
        times=None if times is None else times[rows],
        novice=novice[rows],
        title="Confidence that each stroke is expert-like (neural network); below the line = novice",
    ),
    key="session.timeline",
)

# -- strokes table with NNFB's suggestion ---------------------------------------------------------------------
table = strokes_frame(session, ctx.bundle, p, rows)
place = table.columns.get_loc("rated") + 1
table.insert(place, "NNFB suggestion", [by_row[int(r)].message if int(r) in by_row else "" for r in rows])
table.insert(place + 1, "makes it expert-like", [reach[int(r)] for r in rows])
st.subheader("Strokes")
st.caption("Click a row to open that stroke. Metrics are in original units.")
first = ["stroke", "time (s)", CONFIDENCE, "rated", "makes it expert-like", "NNFB suggestion"]
columns = [c for c in first if c in table.columns] + [c for c in table.columns if c not in first]
event = show_table(
    table,
    column_order=columns,
    on_select="rerun",
    selection_mode="single-row",
    key="session.table",
    column_config={
        CONFIDENCE: st.column_config.ProgressColumn(
            CONFIDENCE, min_value=0.0, max_value=1.0, format="%.2f", width="small", help=CONFIDENCE_HELP
        ),
        "NNFB suggestion": st.column_config.TextColumn("NNFB suggestion", width="large"),
        "makes it expert-like": st.column_config.TextColumn(
            "makes it expert-like",
            help="Whether NNFB's suggestion makes the stroke expert-like on the network: yes; no (the closest "
            "allowed change is not enough, or the preference for small changes chose a smaller one); or no "
            "change possible. Click the header to sort.",
        ),
    },
)
if event.selection.rows:
    select_stroke(int(rows[event.selection.rows[0]]))
    go_to("pages/stroke.py")

# A keyboard-friendly way to open a stroke, too (and one that lists novice strokes first).
order = sorted(rows.tolist(), key=lambda r: (not novice[r], r))
current = selected_stroke(ctx)
pick_col, button_col = st.columns([3, 1], vertical_alignment="bottom")
choice = pick_col.selectbox(
    "Open a stroke",
    order,
    index=order.index(current) if current in order else 0,
    format_func=lambda r: (
        f"Stroke {ids[r]} — {'novice' if novice[r] else 'expert-like'}, confidence {p[r]:.2f}"
        + (f"; suggestion makes it expert-like: {reach[r]}" if reach[r] else "")
    ),
    key="session.pick",
)
if button_col.button("Open stroke", type="primary", key="session.open", use_container_width=True):
    select_stroke(int(choice))
    go_to("pages/stroke.py")

band, band_labels = advice_band(run.settings.get("advice_ranges"), ctx.bundle.feature_names)
with st.expander("This session's metrics against the range suggestions are kept in"):
    show_figure(
        feature_ranges(
            session.X[rows],
            ctx.training.X,
            ctx.training.labels,
            ctx.bundle.schema,
            stroke_ids=[ids[r] for r in rows],
            band=band,
            band_label=band_labels,
        ),
        key="session.ranges",
    )
