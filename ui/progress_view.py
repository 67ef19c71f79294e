"""The Progress page's parts that draw (the tables they show come from :mod:`ui.progress`): the sessions the
current model cannot rate, the headline numbers and figure, NNFB's advice per session, and two sessions side by
side. Every session is rated by the one model of the context."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any, Final

import streamlit as st

from nnfb import FeedbackRun, InputError, StoredSession, StrokeTable, is_novice
from nnfb.plots.progress import Advice, advice_counts, advice_figure, progress_figure
from ui import library, library_models
from ui.context import AppContext
from ui.figures import readable_progress, show_figure
from ui.progress import SessionView, advice_table, experts_ranges, metrics_side_by_side, recurring_advice
from ui.state import pin_model
from ui.widgets import count_text, metric_delta, show_table

PerSession = list[tuple[StrokeTable | None, FeedbackRun | None]]
SCOPE: Final = (
    "session"  # the Progress page's choices outlive a visit to another page (Streamlit scopes them to the page)
)
COMPARE_A, COMPARE_B = "progress.compare_a", "progress.compare_b"


def unrated_sessions(ctx: AppContext, skipped: Sequence[StoredSession]) -> None:
    """Say which sessions the current model cannot rate (other metrics), and offer the model the first was
    reviewed with."""
    model = library_models.session_model(skipped[0].id)
    digest = library_models.stored_hash(model)
    choose = "choose their model below, or the training data" if digest is not None else "choose the training data"
    were = "was" if len(skipped) == 1 else "were"
    st.warning(
        f"{count_text(len(skipped), 'session')} of this trainee {were} recorded with other metrics than the current "
        f"model's, so it cannot rate them (the list says which metrics they lack). To see them, {choose} they were "
        "recorded for in the sidebar.",
        icon=":material/info:",
    )
    st.text(
        "\n".join(
            f"{s.session} (#{s.id}): missing {library.missing_metrics(s, ctx.bundle) or 'nothing'}" for s in skipped
        )
    )
    if digest is not None and st.button(
        f"Rate with the model {skipped[0].session} was reviewed with",
        key="progress.use_model",
        help="Makes that stored model the current one (every page uses it) and rates this trainee's sessions with it.",
    ):
        pin_model(digest, f"{library.session_label(skipped[0])} ({model.model_id or digest[:12]})")
        st.rerun()


def headline(
    trainee: str,
    usable: Sequence[StoredSession],
    labels: Sequence[str],
    ratings: Mapping[int, tuple[float, float]],
    stored: int,
) -> None:
    """The number of sessions, the latest novice share and confidence against the first, and the figure
    (``stored``: how many sessions the trainee has, the ones this model cannot rate included)."""
    if len(usable) == 1 and stored > 1:
        st.info(
            f"1 of this trainee's {stored} sessions can be rated by the current model: progress shows once it can "
            "rate more."
        )
    elif len(usable) == 1:
        st.info("Only one session so far: progress shows once the trainee has more.")
    first, last = ratings[usable[0].id], ratings[usable[-1].id]
    several = len(usable) > 1  # one session has no first to be compared with
    a, b, c = st.columns(3)
    a.metric("Sessions", len(usable))
    b.metric(
        "Rated novice, latest session",
        f"{last[0]:.0%}",
        **(
            metric_delta(
                last[0] - first[0],
                f"{(last[0] - first[0]) * 100:+.0f} points since the first",
                digits=2,
                inverse=True,
                unchanged="same as the first",
            )
            if several
            else {}
        ),
    )
    c.metric(
        "Mean confidence, latest",
        f"{last[1]:.2f}",
        **(
            metric_delta(
                last[1] - first[1], f"{last[1] - first[1]:+.2f} since the first", unchanged="same as the first"
            )
            if several
            else {}
        ),
        help="Mean confidence that a stroke is expert-like (0–1).",
    )
    show_figure(
        readable_progress(
            progress_figure(
                list(labels),
                [ratings[s.id][0] for s in usable],
                [ratings[s.id][1] for s in usable],
                strokes=[s.n_strokes for s in usable],
                title=f"{trainee}: share of strokes rated novice and mean confidence per session",
            )
        ),
        key="progress.figure",
    )


def advice_per_session(ctx: AppContext, usable: Sequence[StoredSession]) -> PerSession:
    """Each session's table (the model's metrics) and NNFB's run on it with the current settings (``None`` where it
    cannot be made, said on the page), with a progress bar."""
    per_session: PerSession = []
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
    return per_session


def recurring(
    ctx: AppContext, usable: Sequence[StoredSession], labels: Sequence[str], per_session: PerSession
) -> tuple[list[Mapping[Advice, int]], list[int]]:
    """The figure and table of the advice NNFB gives per session; returns the advice counts and novice strokes."""
    counts: list[Mapping[Advice, int]] = [advice_counts(run.results) if run else {} for _, run in per_session]
    novices = [sum(r.predicted_novice for r in run.results) if run else 0 for _, run in per_session]
    feature_labels = {f.name: f.label for f in ctx.bundle.schema.features}
    show_figure(
        advice_figure(
            list(labels),
            counts,
            novice_strokes=novices,
            labels=feature_labels,
            title="Share of the session's novice strokes that got each advice",
        ),
        key="progress.advice",
    )
    show_table(
        advice_table(labels, usable, counts, novices, feature_labels),
        key="progress.table",
        column_config={"of novice strokes": st.column_config.NumberColumn(format="percent")},
    )
    return counts, novices


def compare_two(
    ctx: AppContext,
    usable: Sequence[StoredSession],
    labels: Sequence[str],
    ratings: Mapping[int, tuple[float, float]],
    per_session: PerSession,
    counts: Sequence[Mapping[Advice, int]],
) -> None:
    """Two sessions chosen side by side: their numbers, every metric against the experts' range, the advice."""
    if len(usable) < 2:
        st.caption("With a second session of this trainee, the two can be compared here.")
        return
    # The choices are stored session ids, kept for the browser session (an educator who looks at another page and
    # comes back finds the same two sessions); another trainee's ids are not among the options, so the first and
    # the latest session are compared until two others are chosen.
    ids = [s.id for s in usable]
    label_of = dict(zip(ids, labels, strict=True))
    for key, default in ((COMPARE_A, ids[0]), (COMPARE_B, ids[-1])):
        if st.session_state.get(key) not in ids:
            st.session_state[key] = default
    left, right = st.columns(2)
    one = ids.index(
        left.selectbox("Session A", ids, format_func=label_of.__getitem__, key=COMPARE_A, persist_state=SCOPE)
    )
    two = ids.index(
        right.selectbox("Session B", ids, format_func=label_of.__getitem__, key=COMPARE_B, persist_state=SCOPE)
    )
    if one == two:
        st.caption("Choose two different sessions to compare them.")
        return
    views = []
    ranges: dict[str, tuple[float, float]] = {}
    # The tables name the sessions "A" and "B", as the two boxes above do: with their names (and ids) in every
    # header the table of metrics was wider than the page at 1280 px and cut its last column's numbers.
    for column, index, letter in ((left, one, "A"), (right, two, "B")):
        s, (table, run) = usable[index], per_session[index]
        if table is None or run is None:
            column.warning("No advice for this session (see above).")
            continue
        share, confidence = ratings[s.id]
        n_novice = sum(is_novice(r.p_expert_before) for r in run.results)
        views.append(SessionView(letter, table.X, share, confidence, counts[index], n_novice))
        ranges = ranges or experts_ranges(run.settings.get("advice_ranges"), ctx.bundle)
        x, y = column.columns(2)
        x.metric("Rated novice", f"{share:.0%}", help=f"{s.n_strokes:,} strokes")
        y.metric("Mean confidence", f"{confidence:.2f}")
    if len(views) < 2:
        return
    st.markdown(
        "**Every metric against the experts' range** (the median stroke and the share of strokes inside the range)"
    )
    frame = metrics_side_by_side(ctx.bundle, ranges, views)
    show_table(frame, key="progress.compare_metrics", column_config=_shares(frame.columns, "in experts' range", True))
    st.markdown("**The advice NNFB gives most often** (share of each session's novice strokes)")
    advice = recurring_advice(ctx.bundle, views)
    show_table(advice, key="progress.compare_advice", column_config=_shares(advice.columns, "of novice strokes", False))


def _shares(columns: Any, ending: str, bars: bool) -> dict[str, Any]:
    """Percent columns (as bars with ``bars``) for the columns whose name ends with ``ending``."""
    if bars:
        return {
            c: st.column_config.ProgressColumn(c, min_value=0.0, max_value=1.0, format="percent")
            for c in columns
            if c.endswith(ending)
        }
    return {c: st.column_config.NumberColumn(c, format="percent") for c in columns if c.endswith(ending)}
