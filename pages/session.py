"""Session: every stroke's confidence (that it is expert-like) over the session, the strokes table with NNFB's
suggestion and whether it is enough, and a way to open a stroke. A file with several sessions shows one at a time
(the picker on top). The filters and the table: :mod:`ui.session`."""

from __future__ import annotations

import numpy as np
import streamlit as st

from nnfb import NOVICE_THRESHOLD, confidence_text
from nnfb.plots.session import feature_ranges, probability_timeline
from ui.advice import REACHES, advice_band, reach_label
from ui.cache import feedback_for, session_probabilities
from ui.figures import show_figure
from ui.frame import review_context
from ui.nav import go_to
from ui.session import column_order, stroke_filters, stroke_picker, suggestions_columns, suggestions_table
from ui.state import select_stroke
from ui.widgets import plain_caption, session_picker, show_table, strokes_text

ctx = review_context()
session = ctx.session
st.title("Session")
session_picker(ctx)
plain_caption(
    f"{ctx.session_label} · {strokes_text(len(session))} · model: {ctx.source_label}",
    [ctx.session_label, ctx.source_label],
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
rows, times = stroke_filters(ctx, novice, reach)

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
table = suggestions_table(ctx, p, rows, by_row, reach)
st.subheader("Strokes")
st.caption("Click a row to open that stroke. Metrics are in original units.")
event = show_table(
    table,
    column_order=column_order(table),
    on_select="rerun",
    selection_mode="single-row",
    key="session.table",
    column_config=suggestions_columns(),
)
if event.selection.rows:
    select_stroke(int(rows[event.selection.rows[0]]))
    go_to("pages/stroke.py")

# A keyboard-friendly way to open a stroke, too (and one that lists novice strokes first).
order = sorted(rows.tolist(), key=lambda r: (not novice[r], r))
pick_col, button_col = st.columns([3, 1], vertical_alignment="bottom")
choice = stroke_picker(
    ctx,
    order,
    lambda r: (
        f"Stroke {ids[r]} — {'novice' if novice[r] else 'expert-like'}, confidence {confidence_text(float(p[r]))}"
        + (f"; suggestion makes it expert-like: {reach[r]}" if reach[r] else "")
    ),
    pick_col,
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
            ctx.training_labels,
            ctx.bundle.schema,
            stroke_ids=[ids[r] for r in rows],
            band=band,
            band_label=band_labels,
        ),
        key="session.ranges",
    )
