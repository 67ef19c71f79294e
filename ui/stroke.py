"""The Stroke page's parts: which stroke (title, previous/next novice, the stroke picker), and its review — NNFB's
suggestion and whether it is enough, why the stroke is novice-like, other changes to coach, the other methods side
by side, the educator's decision, the stroke against experts and novices, and the what-if editor.

Not a fragment, measured: every part of the review depends on λ (NNFB's suggestion, its alternatives, the
comparison, the decision form, the profile's target), so a λ fragment would hold all of it, and Streamlit 1.68 shows
a fragment rerun's output when the fragment has finished — the suggestion then waited for the profile chart. With
the whole page rerun the suggestion is on screen while the rest is still drawn (``BENCHMARKS.md``, Dashboard: 390 ms
against 1,295 ms, median of 8 λ steps in Chromium, the two versions back to back at load 24).
"""

from __future__ import annotations

import time
from collections.abc import Mapping
from typing import Any

import numpy as np
import streamlit as st
from streamlit.delta_generator import DeltaGenerator

from nnfb import (
    MIN_COACHING_GAIN,
    NOVICE_THRESHOLD,
    FeedbackResult,
    FeedbackRun,
    confidence_text,
    is_novice,
    significant,
)
from nnfb.plausibility import chosen_by_user, within_edge_limit
from ui.advice import (
    DRIVERS_SHOWN,
    advice_band,
    alternatives_frame,
    consequence_lines,
    drivers_columns,
    drivers_frame,
    expert_spreads,
    frozen_holding_back,
    show_suggestion,
)
from ui.cache import feedback_for, novice_rows, profile_background_for, session_probabilities
from ui.config import MODEL_LABELS, plain_method
from ui.context import ReviewContext
from ui.decisions import decision_panel
from ui.figures import show_figure
from ui.state import research_view, select_stroke
from ui.whatif import render_what_if
from ui.widgets import (
    comparison_frame,
    confidence_change,
    markdown_safe,
    ms_text,
    other_model_probability,
    plain_caption,
    session_picker,
    show_table,
    stroke_name,
    wrapped_table,
)


def stroke_header(ctx: ReviewContext, row: int) -> None:
    """The title, the session picker, previous/next novice stroke, the stroke picker and where the stroke sits."""
    session = ctx.session
    ids = session.stroke_ids()
    p = session_probabilities(ctx)
    novices = novice_rows(ctx).tolist()
    # A stroke id comes from the user's file: in the title only when Markdown cannot turn it into something else.
    st.title(f"Stroke {stroke_name(ids, row)}")
    if not markdown_safe(ids[row]):
        st.text(f"Stroke id: {ids[row]}")
    session_picker(ctx)
    previous = [r for r in novices if r < row]
    following = [r for r in novices if r > row]
    nav_prev, nav_pick, nav_next = st.columns([1.6, 2.4, 1.6], vertical_alignment="bottom")
    nav_prev.button(
        "← Previous novice",
        key="stroke.prev",
        disabled=not previous,
        use_container_width=True,
        on_click=select_stroke,
        args=(previous[-1] if previous else row,),
    )
    nav_next.button(
        "Next novice →",
        key="stroke.next",
        disabled=not following,
        use_container_width=True,
        on_click=select_stroke,
        args=(following[0] if following else row,),
    )
    # The picker mirrors the stored stroke; choosing another one stores it (the callback runs before this script).
    st.session_state["stroke.pick"] = row
    nav_pick.selectbox(
        "Stroke",
        range(len(session)),
        key="stroke.pick",
        format_func=lambda r: (
            f"{ids[r]} — {'novice' if is_novice(float(p[r])) else 'expert-like'} (confidence {confidence_text(float(p[r]))})"
        ),
        on_change=lambda: select_stroke(int(st.session_state["stroke.pick"])),
    )
    details = [f"session {ctx.session_label}"]
    for column in ("participant", "time"):
        value = session.column_or_none(column)[row]
        if value is not None:
            details.append(f"{column} {value}{' s' if column == 'time' else ''}")
    position = f"novice stroke {novices.index(row) + 1} of {len(novices)}" if row in novices else "rated expert-like"
    plain_caption(" · ".join([position, *details]), details)


def stroke_review(ctx: ReviewContext, row: int) -> None:
    """Everything on the Stroke page below the header: NNFB's suggestion first, drawn before anything else runs."""
    research = research_view()
    started = time.perf_counter()
    nnfb_run = feedback_for(ctx, "nnfb", rows=[row])
    nnfb_result = nnfb_run.results[0]
    nnfb_ms = (time.perf_counter() - started) * 1000.0
    timing = _suggestion(ctx, row, nnfb_result, nnfb_ms, research)
    spreads = expert_spreads(nnfb_run.settings.get("advice_ranges"))
    consequences = consequence_lines(nnfb_result, ctx.bundle, spreads)
    if consequences:
        st.text("What follows from the change: " + "; ".join(consequences) + ".")
    if nnfb_result.predicted_novice and nnfb_result.drivers:
        _why_novice(ctx, nnfb_result, spreads)
    results = _all_methods(ctx, row, nnfb_result, research, timing, started, nnfb_ms)
    decision_panel(ctx, row, results)
    target = _profile(ctx, row, nnfb_run, nnfb_result)
    st.subheader("What if…")
    st.caption("Change the metrics by hand (original units) and see how both models rate the stroke.")
    render_what_if(ctx, row, target)
    st.caption(f"Methods shown: {', '.join(plain_method(m) for m in ('nnfb', *ctx.methods))}.")


def _typicality_words(applied: object, advice: Mapping[str, Any]) -> str:
    """How strongly the suggestion prefers values typical of experts, and where that weight came from
    (:mod:`nnfb.plausibility`: chosen per model on its training strokes)."""
    if not isinstance(applied, (int, float)):
        return ""
    if applied != advice.get("plausibility"):
        return f" Weight of typical expert values β = {significant(applied, 6)}."
    if chosen_by_user(advice):
        return f" Weight of typical expert values β = {significant(applied, 6)}, fixed when this model was trained."
    why = (
        "the smallest that keeps suggestions off the edge of the experts' range on its training strokes"
        if within_edge_limit(advice)
        else "of those tried, the one that puts the fewest suggestions on the edge of the experts' range"
    )
    return f" Weight of typical expert values β = {significant(applied, 6)}, chosen for this model: {why}."


def _suggestion(ctx: ReviewContext, row: int, result: FeedbackResult, nnfb_ms: float, research: bool) -> DeltaGenerator:
    """NNFB's suggestion, how it was made and the confidence before → after; returns the timing metric's place."""
    used = dict(result.params)  # read back from the result: what the search really ran with
    second = ctx.other_model
    st.subheader("NNFB's suggestion")
    unfreeze = frozen_holding_back(result, ctx.bundle, ctx.settings.frozen)
    show_suggestion(result, float(used.get("lam", float("nan"))), unfreeze)
    step = f", ε = {used.get('eps', float('nan')):g} (step size)" if research else ""
    st.caption(
        f"NNFB ran with λ = {used.get('lam', float('nan')):g} (preference for small changes){step} and at most "
        f"C = {ctx.settings.max_changes} changed {'metric' if ctx.settings.max_changes == 1 else 'metrics'} within "
        "the ranges set on the Tuning page"
        + (", kept where experts are." if ctx.settings.advice_range == "experts" else ".")
        + _typicality_words(used.get("plausibility"), ctx.bundle.advice)
    )
    cols = st.columns(3 if second else 2)
    cols[0].metric(
        "Confidence (neural network)",
        confidence_text(result.p_expert_after),
        **confidence_change(result.p_expert_before, result.p_expert_after),
        help="The network's confidence that the stroke is expert-like, before → after the suggested change "
        f"(calibrated: of the strokes it rates 0.7, about 70 % are expert strokes). From {NOVICE_THRESHOLD:g} on a "
        "stroke counts as expert-like.",
    )
    if second:
        values = ctx.session.X[row]
        before, after = other_model_probability(ctx.bundle, np.vstack([values, result.target]), second)
        cols[1].metric(
            f"Second opinion ({MODEL_LABELS[second]})",
            confidence_text(after),
            **confidence_change(before, after),
            help="A different model rates the same suggestion: agreement means the advice does not rely on one "
            "model's quirks.",
        )
    timing = cols[-1].empty()
    timing.metric(
        "Time for the suggestions", ms_text(nnfb_ms / 1000.0), help="NNFB's suggestion; the other methods follow."
    )
    return timing


def _why_novice(ctx: ReviewContext, result: FeedbackResult, spreads: Mapping[str, float]) -> None:
    """What holds the stroke back (each metric moved to the experts' median) and NNFB's other changes."""
    st.subheader("Why this stroke is novice-like")
    st.caption(
        "Each metric moved on its own to the experts' median: how much that would add to the network's confidence "
        "that the stroke is expert-like. The metrics at the top hold the stroke back most; the bar compares them "
        "with the first (on the model's log-odds scale, so it still ranks them on a stroke so far from expert that "
        "no metric alone adds anything). A suggestion never changes a frozen metric, so a stroke held back mainly by "
        "one cannot be fixed without it."
    )
    drivers = drivers_frame(result, ctx.bundle, ctx.settings.frozen, spreads)
    show_table(drivers.head(DRIVERS_SHOWN), key="stroke.drivers", column_config=drivers_columns())
    if len(drivers) > DRIVERS_SHOWN:
        with st.expander(f"Show all {len(drivers)} metrics"):
            show_table(drivers, key="stroke.drivers_all", column_config=drivers_columns())
    if drivers.head(DRIVERS_SHOWN)["can it change?"].str.startswith("frozen").any():
        top = [d.feature for d in result.drivers[:DRIVERS_SHOWN]]
        # The Tuning page can unfreeze what the educator froze, not what the schema marks as not changeable.
        if any(f in ctx.settings.frozen and ctx.bundle.schema[f].mutable for f in top):
            how = "Unfreeze it on the Tuning page if the trainee can work on it."
        else:
            how = (
                'The schema marks it as not changeable ("mutable": false); if the trainee can work on it, make it '
                "changeable in the schema file and train the model again."
            )
        st.warning(
            f"A frozen metric is among the three that hold this stroke back most: no suggestion may change it. {how}",
            icon=":material/lock:",
        )
    st.subheader("Other changes to coach")
    alternatives = alternatives_frame(result)
    if len(alternatives):
        st.caption(
            "NNFB's best change of each other metric"
            + (" set" if ctx.settings.max_changes > 1 else "")
            + ", best first, with the confidence it would give: pick the one that suits the trainee."
        )
        wrapped_table(alternatives)
    else:
        st.caption(
            "No change of another metric makes this stroke expert-like or raises its confidence noticeably "
            f"(by {MIN_COACHING_GAIN:g} or more) within the allowed ranges."
        )


def _all_methods(
    ctx: ReviewContext,
    row: int,
    nnfb_result: FeedbackResult,
    research: bool,
    timing: DeltaGenerator,
    started: float,
    nnfb_ms: float,
) -> dict[str, FeedbackResult]:
    """The chosen baselines next to NNFB (they follow NNFB's suggestion: ILP with C ≥ 2 can take seconds)."""
    st.subheader("All methods side by side")
    results = {"nnfb": nnfb_result}
    if not ctx.methods:
        st.caption("Choose other methods in the sidebar (*Other methods shown next to NNFB*) to see them here.")
        return results
    slow = "ilp" in ctx.methods and ctx.settings.max_changes > 1
    spinner = "Running the other methods…" + (
        " The exact forest search (ILP) solves an integer program when C ≥ 2, which can take a few seconds per stroke."
        if slow
        else ""
    )
    with st.spinner(spinner):
        baseline_results = feedback_for(ctx, ctx.methods, rows=[row]).results
    results.update({r.method: r for r in baseline_results})
    server_ms = (time.perf_counter() - started) * 1000.0
    timing.metric(
        "Time for the suggestions",
        ms_text(server_ms / 1000.0),
        help=f"Time to compute (or fetch) every suggestion on this page after the last change; NNFB's took "
        f"{ms_text(nnfb_ms / 1000.0)}.",
    )
    frame = comparison_frame(ctx, [nnfb_result, *baseline_results], research=research)
    values = ctx.session.X[row]
    before = {kind: float(other_model_probability(ctx.bundle, values, kind)[0]) for kind in ctx.bundle.models}
    st.caption(
        "Confidence that the stroke as performed is expert-like: "
        + ", ".join(f"{MODEL_LABELS.get(k, k)} {confidence_text(v)}" for k, v in before.items())
        + ". Each row is one method's suggestion; the last two columns rate the suggested stroke (0–1) by the neural "
        "network and, as a second opinion, by the random forest. The sidebar's *Other methods* help gives the "
        "paper's names."
    )
    wrapped_table(frame)  # wrapped: the methods' names and sentences are long for a laptop screen
    return results


def _profile(ctx: ReviewContext, row: int, run: FeedbackRun, result: FeedbackResult) -> tuple[float, ...] | None:
    """The stroke against the training distributions, with NNFB's target; returns the target (None: no change)."""
    from nnfb.plots.session import stroke_profile

    st.subheader("This stroke against experts and novices")
    target = result.target if result.changes else None
    band, band_labels = advice_band(run.settings.get("advice_ranges"), ctx.bundle.feature_names)
    st.caption("The shaded band is the range a suggestion is kept in (the Tuning page lists it).")
    show_figure(
        stroke_profile(
            ctx.session.X[row],
            ctx.training.X,
            ctx.training_labels,
            ctx.bundle.schema,
            target=target,
            band=band,
            band_label=band_labels,
            background=profile_background_for(ctx, band, band_labels),
        ),
        key="stroke.profile",
    )
    return target
