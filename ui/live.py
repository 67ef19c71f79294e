"""The Live page's pieces: the timeline of arrived strokes and the feedback cards (see :class:`nnfb.Replay`)."""

from __future__ import annotations

from collections.abc import Sequence

import streamlit as st

from nnfb import Arrival, StrokeTable, confidence_text, is_novice
from nnfb.plots.session import probability_timeline
from ui.figures import show_figure
from ui.widgets import confidence_change, ms_text, plain_caption

REAL_TIME_LIMIT_MS = 1000.0  # the paper's limit: feedback within 1 s, before the next move
TITLE = "Confidence that each stroke is expert-like, as it arrives"


def timeline(strokes: Sequence[Arrival], session: StrokeTable) -> None:
    """Each arrived stroke's confidence (that it is expert-like), on an x axis fixed to the whole session."""
    with_time = bool(strokes) and all(f.time is not None for f in strokes)
    if strokes:
        figure = probability_timeline(
            [f.before for f in strokes],
            stroke_ids=[f.stroke for f in strokes],
            times=[float(f.time) for f in strokes if f.time is not None] if with_time else None,
            novice=[f.novice for f in strokes],
            title=TITLE,
        )
    else:
        figure = probability_timeline([], stroke_ids=[], title=TITLE)
    # A fixed x range over the whole session makes the strokes run across the chart instead of rescaling it.
    times = session.column_or_none("time")
    if with_time or (not strokes and all(t is not None for t in times)):
        values = [float(t) for t in times if t is not None]
        figure.update_xaxes(range=[min(values) - 0.5, max(values) + 0.5], title="time (s)")
    else:
        figure.update_xaxes(range=[0.5, len(session) + 0.5])
    figure.update_layout(height=300, uirevision="live")
    show_figure(figure, key="live.timeline", config={"displayModeBar": False})


def card(item: Arrival, big: bool) -> None:
    """One stroke's feedback: large for the latest novice stroke, small for the earlier ones."""
    with st.container(border=True):
        # The sentence names metrics from the user's data: plain text, never Markdown. The box says, in our
        # words, whether following it makes the stroke expert-like.
        if big and item.changed and not is_novice(item.after):
            st.success(
                f"Makes the stroke expert-like (confidence {confidence_text(item.before)} → {confidence_text(item.after)}).",
                icon=":material/check_circle:",
            )
        elif big and item.changed:
            st.warning(
                f"Not enough on its own: the stroke stays novice-like (confidence "
                f"{confidence_text(item.before)} → {confidence_text(item.after)}); the closest change is below.",
                icon=":material/warning:",
            )
        elif big:
            st.info("No change to suggest.", icon=":material/info:")
        st.text(item.message)
        when = f" · t = {item.time:.1f} s" if item.time is not None else ""
        if big:
            left, right = st.columns(2)
            left.metric(
                "Confidence",
                confidence_text(item.after),
                **confidence_change(item.before, item.after),
                help="Confidence that the stroke is expert-like, before → after following the suggestion (neural "
                "network).",
            )
            right.metric(
                "Latency",
                ms_text(item.latency_ms / 1000.0),
                help=f"Measured for this stroke; the paper's limit is {REAL_TIME_LIMIT_MS:.0f} ms.",
            )
            plain_caption(f"Stroke {item.stroke}{when}", [item.stroke])
        else:
            plain_caption(
                f"Stroke {item.stroke}{when} · confidence {confidence_text(item.before)} → {confidence_text(item.after)} · "
                f"{ms_text(item.latency_ms / 1000.0)}",
                [item.stroke],
            )
