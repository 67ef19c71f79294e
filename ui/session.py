"""The Session page's parts: the filters over the session's strokes, and the strokes table with NNFB's suggestion
for every novice stroke and whether it makes the stroke expert-like."""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from typing import Any, Final

import numpy as np
import pandas as pd
import streamlit as st

from nnfb import NOVICE_THRESHOLD, FeedbackResult
from ui.advice import REACH_FILTERS, keep_by_reach
from ui.cache import feedback_for, novice_rows
from ui.context import AppContext, ReviewContext
from ui.state import selected_stroke
from ui.widgets import CONFIDENCE, CONFIDENCE_HELP, inline_text, markdown_safe, strokes_frame

# The Overview's illustration when the session gives no example of its own; its metric is the sample data's.
SAMPLE_EXAMPLE = "Increase drill force from 0.22 N to 0.48 N (experts: 0.25–0.86 N)."
SAMPLE_EXAMPLE_FEATURE = "drill_force"
# The filters are kept for the browser session: an educator opens a stroke from the filtered table and comes back
# to it (Streamlit drops the values of a page's widgets when the page is left). The time window and the
# participants are each session's own (their keys end with the session's fingerprint): a window kept from another
# session would lie outside this one's times.
KEPT: Final = "session"
TIME: Final = "session.time"
PARTICIPANTS: Final = "session.participants"
# The "Open a stroke" picker, and the stroke the educator chose in it but has not opened yet: (session key, the
# stroke open when it was chosen, the chosen row). Opening any stroke (here, on the Stroke page) supersedes it.
PICK: Final = "session.pick"
PENDING: Final = "session.pending_stroke"
FIRST_COLUMNS = ("stroke", "time (s)", CONFIDENCE, "rated", "makes it expert-like", "NNFB suggestion")


def stroke_filters(
    ctx: ReviewContext, novice: np.ndarray, reach: Sequence[str]
) -> tuple[np.ndarray, np.ndarray | None]:
    """The filters (novice only, whether the suggestion is enough, participants, a time window): the rows they
    keep, and the strokes' times (``None`` without a time column)."""
    session = ctx.session
    participants = session.column_or_none("participant")
    choices = sorted({p_ for p_ in participants if p_ is not None})
    widths = [1.4, 1.6, 1.6, 2.0] if len(choices) > 1 else [1.4, 1.6, 2.4]
    left, reach_col, *middle, right = st.columns(widths, vertical_alignment="bottom")
    only_novice = left.toggle(
        "Novice strokes only",
        key="session.only_novice",
        persist_state=KEPT,
        help=f"Strokes the model rates below {NOVICE_THRESHOLD:g}.",
    )
    keep = novice.copy() if only_novice else np.ones(len(session), dtype=bool)
    by_reach = reach_col.selectbox(
        "NNFB's suggestion",
        list(REACH_FILTERS),
        format_func=lambda choice: REACH_FILTERS[choice],
        key="session.reach",
        persist_state=KEPT,
        help="Keep the strokes whose suggestion makes them expert-like, or those where it is not enough (no allowed "
        "change is, or the preference for small changes chose a smaller one).",
    )
    keep &= np.array([keep_by_reach(label, by_reach) for label in reach], dtype=bool)
    if len(choices) > 1:
        picked = middle[0].multiselect(
            "Participants",
            choices,
            key=f"{PARTICIPANTS}.{ctx.session_key}",
            persist_state=KEPT,
            placeholder="All participants",
        )
        if picked:
            keep &= np.isin(np.asarray(participants, dtype=object), picked)
    times = session.frame["time"].to_numpy(dtype=float) if "time" in session.frame.columns else None
    if times is not None and len(times) and float(times.min()) < float(times.max()):
        low, high = float(np.floor(times.min())), float(np.ceil(times.max()))
        window = right.slider(
            "Time in the session (s)",
            low,
            high,
            (low, high),
            step=1.0,
            key=f"{TIME}.{ctx.session_key}",
            persist_state=KEPT,
        )
        keep &= (times >= window[0]) & (times <= window[1])
    return np.flatnonzero(keep), times


def stroke_picker(ctx: ReviewContext, order: Sequence[int], label: Callable[[int], str], place: Any) -> int:
    """The "Open a stroke" picker over the filtered strokes ``order`` (in ``place``); returns the row it shows.

    It shows the stroke the educator chose in it while the list holds it, else the stroke open on the Stroke page
    when the list holds that, else the list's first. Left to Streamlit, it kept whatever it showed as long as that
    row number was among the options: the first stroke of a narrowed list after the filters were set back, or the
    same row of another session."""
    chosen = st.session_state.get(PENDING)
    opened = selected_stroke(ctx)
    if chosen is not None and chosen[:2] == (ctx.session_key, opened) and chosen[2] in order:
        shown = int(chosen[2])
    else:
        shown = opened if opened in order else int(order[0])
    st.session_state[PICK] = shown
    return int(
        place.selectbox(
            "Open a stroke",
            order,
            format_func=label,
            key=PICK,
            on_change=_choose,
            args=(ctx.session_key, opened),
        )
    )


def _choose(session_key: str, opened: int) -> None:
    st.session_state[PENDING] = (session_key, opened, int(st.session_state[PICK]))


def suggestions_table(
    ctx: ReviewContext,
    p: np.ndarray,
    rows: np.ndarray,
    by_row: Mapping[int, FeedbackResult],
    reach: Sequence[str],
) -> pd.DataFrame:
    """The strokes table of ``rows`` with NNFB's suggestion and whether it makes the stroke expert-like, next to
    the network's rating."""
    table = strokes_frame(ctx.session, ctx.bundle, p, rows)
    place = table.columns.get_loc("rated") + 1
    table.insert(place, "NNFB suggestion", [by_row[int(r)].message if int(r) in by_row else "" for r in rows])
    table.insert(place + 1, "makes it expert-like", [reach[int(r)] for r in rows])
    return table


def column_order(table: pd.DataFrame) -> list[str]:
    """The table's columns with the stroke, its rating and NNFB's suggestion first."""
    return [c for c in FIRST_COLUMNS if c in table.columns] + [c for c in table.columns if c not in FIRST_COLUMNS]


def suggestions_columns() -> dict[str, Any]:
    """Column formats of :func:`suggestions_table` in ``st.dataframe``."""
    return {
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
    }


def example_advice(ctx: ReviewContext, look_at: int = 20) -> tuple[str, str] | None:
    """(stroke id, NNFB's sentence) for the first of the session's first ``look_at`` novice strokes whose suggestion
    makes it expert-like — the Overview's example of what the advice reads like, in this session's own words and
    ranges — or ``None`` when none does."""
    rows = novice_rows(ctx)[:look_at]
    if not len(rows):
        return None
    for result in feedback_for(ctx, "nnfb", rows=[int(r) for r in rows]).results:
        if result.reached_expert and result.changes:
            return str(result.stroke), result.message
    return None


def advice_example(ctx: AppContext) -> str:
    """The Overview's "such as …" (Markdown): NNFB's advice for a stroke of the session under review
    (:func:`example_advice`: its numbers then agree with every other page); else the sample data's sentence, said
    to be the sample's when the model has other metrics (an educator's own model has no drill force)."""
    example = example_advice(ctx) if isinstance(ctx, ReviewContext) else None
    if (
        example and markdown_safe(example[0]) and markdown_safe(example[1])
    ):  # user strings: Markdown must not change them
        stroke, sentence = example
        whose = inline_text(f"NNFB's advice for stroke {stroke} of this session.")
        return f"*“{inline_text(sentence)}”* ({whose})"
    if SAMPLE_EXAMPLE_FEATURE in ctx.bundle.feature_names:
        return f"*“{SAMPLE_EXAMPLE}”*"
    return f"*“{SAMPLE_EXAMPLE}”* (an example from the sample data, not from your model's {metric_words(ctx)})"


def metric_words(ctx: AppContext) -> str:
    """The model's metrics for a Markdown sentence: ``path length, jerk and idle time`` (escaped), or ``6 metrics``
    when a name is one Markdown could change (user strings go into Markdown only when it cannot)."""
    labels = [ctx.bundle.schema[name].label for name in ctx.bundle.feature_names]
    if not labels or not all(markdown_safe(label) for label in labels):
        return f"{len(labels)} metric{'s' if len(labels) != 1 else ''}"
    return inline_text(labels[0] if len(labels) == 1 else ", ".join(labels[:-1]) + " and " + labels[-1])


def calibrated_on(ctx: AppContext) -> str:
    """The Overview's sentence on what the confidence was calibrated on: trainees held out of training; or, when
    the table had too few participants to hold any out whole, strokes of the training participants; or nothing."""
    validation = ctx.bundle.validation or {}
    if validation.get("participants"):
        return (
            "It is calibrated on trainees it never saw in training, so a confidence of 0.7 means that about 7 in 10 "
            "such strokes are expert strokes."
        )
    if validation.get("n_strokes"):
        return (
            "It is calibrated on strokes it never saw in training, but of the trainees it trained on (too few "
            "participants to hold any out whole): a confidence of 0.7 means that about 7 in 10 such strokes of "
            "theirs are expert strokes; for a new trainee it may be less reliable."
        )
    return "It is not calibrated (too few strokes to hold any out): read it as a rough rating."
