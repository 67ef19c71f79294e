"""Tuning: the range every metric may take in a suggestion (with the valid, experts' and applied range), which are
frozen, NNFB's weight of values typical of experts (β), their effect at once, and what the preference for small
changes (λ) does to the advice."""

from __future__ import annotations

import pandas as pd
import streamlit as st

from nnfb import is_novice
from nnfb.plots.evaluation import advice_curve_figure, lambda_curve
from ui.advice import percentile_words, ranges_frame
from ui.bounds import bounds_editor, fill_range_cells, reset_bounds, typicality_input
from ui.cache import advice_curve_data, feedback_for, lambda_curve_data, novice_rows
from ui.config import plain_method
from ui.context import refreshed
from ui.figures import readable_lambda_curve, show_figure
from ui.frame import redraw_warnings, review_context
from ui.nav import go_to
from ui.state import max_changes_too_high, research_view, selected_stroke
from ui.widgets import comparison_frame, plain_caption, show_table, stroke_name, strokes_text, wrapped_table

ctx = review_context()
research = research_view()
bundle, session = ctx.bundle, ctx.session
row = selected_stroke(ctx)
st.title("Tuning")
st.markdown(
    "Set the range each metric may take in a suggestion, and **freeze** the metrics a trainee cannot or should not "
    "change. Every page uses these settings; the effect on the current stroke shows below at once."
)

# -- bounds editor --------------------------------------------------------------------------------------------
st.subheader("Allowed ranges (original units)")
intro = st.empty()
changed, cells = bounds_editor(ctx)
if changed:
    if max_changes_too_high(bundle):  # the sidebar drew C before this freeze: it lowers C, and says so
        st.rerun()
    ctx, _ = refreshed(ctx)
    redraw_warnings(ctx)
methods = ("nnfb", *ctx.methods)
results = feedback_for(ctx, methods, rows=[row])
advice_ranges = results.settings.get("advice_ranges")
if advice_ranges is not None:
    quantile = float(advice_ranges.get("expert_quantile", 0.05))
    intro.caption(
        "Unless you set a bound, a suggestion stays in the **experts' range** — the "
        f"{percentile_words(quantile)} of the expert strokes in the training data"
        + (
            " — "
            if ctx.settings.advice_range == "experts"
            else " — or, with *Keep suggestions where experts are* "
            "switched off in the sidebar, anywhere in the **valid range** (what the simulator can produce) — "
        )
        + "or in the range the schema file gives. Change a value to set your own bound; set it back (or press "
        "Reset) to return to the default."
    )
    fill_range_cells(ctx, cells, advice_ranges, row)
st.button("Reset all ranges and unfreeze everything", key="tuning.reset", on_click=reset_bounds, args=(ctx,))
typicality_input(ctx)
if ctx.settings.frozen or ctx.settings.bounds:
    parts = []
    if ctx.settings.frozen:
        parts.append("frozen: " + ", ".join(bundle.schema[f].label for f in sorted(ctx.settings.frozen)))
    if ctx.settings.bounds:
        parts.append("your ranges: " + ", ".join(bundle.schema[f].label for f, _, _ in ctx.settings.bounds))
    plain_caption("In use — " + "; ".join(parts) + ".", parts)
if advice_ranges is not None:
    with st.expander("Every range as numbers (original units)"):
        show_table(
            ranges_frame(advice_ranges, bundle),
            key="tuning.ranges",
            column_config={
                c: st.column_config.NumberColumn(format="%.4g")
                for c in ("valid from", "valid to", "experts from", "experts to", "applied from", "applied to")
            },
        )

# -- effect on the current stroke -----------------------------------------------------------------------------
st.subheader(f"Effect on stroke {stroke_name(session.stroke_ids(), row)}")
st.caption("The stroke open on the Stroke page.")
frame = comparison_frame(ctx, results.results, research=research)
wrapped_table(frame)
if st.button("Open this stroke", key="tuning.open"):
    go_to("pages/stroke.py")

# -- effect on the session ------------------------------------------------------------------------------------
novices = novice_rows(ctx)
st.subheader("Effect on this session's novice strokes (NNFB)")
if novices.size:
    with st.spinner("Suggestions for every novice stroke…"):
        run = feedback_for(ctx, "nnfb", rows=novices.tolist())
    counts = {spec.label: 0 for spec in bundle.schema.features}
    for result in run.results:
        for change in result.changes:
            counts[bundle.schema[change.feature].label] += 1
    reached = sum(not is_novice(r.p_expert_after) for r in run.results) / len(run.results)
    st.caption(
        f"{strokes_text(len(run.results), 'novice')}; {reached:.0%} of the suggestions make the stroke expert-like "
        "(network's rating). How often each metric is changed:"
    )
    st.bar_chart(pd.Series(counts, name="suggestions changing it"), horizontal=True, height=220)
else:
    st.info("The network rates no stroke of this session novice, so there is nothing to suggest.")

# -- the preference for small changes (λ) ---------------------------------------------------------------------
st.subheader("What the preference for small changes (λ) does")
lam = float(ctx.method_params["nnfb"]["lam"])
st.caption(
    "NNFB's suggestion for every novice stroke of this session at each λ of the sidebar's slider, with the ranges "
    "and frozen metrics above. The blue line is how far the suggestion moves a metric (the median over the "
    "strokes, in experts' spreads: 1 = the width of the middle half of the experts' values); the green line is "
    "the share of suggestions that make the stroke expert-like. A higher λ gives smaller changes that are more "
    f"often not enough; the sidebar's λ is {lam:g}."
)
if novices.size:
    with st.spinner("NNFB's suggestions at each λ…"):
        curve = advice_curve_data(ctx)
    show_figure(advice_curve_figure(curve, current=lam), key="tuning.advice_curve")
    with st.expander("The numbers behind the curve"):
        columns = {
            "lam": "λ",
            "median_change_iqr": "median change (experts' spreads)",
            "share_reached": "share made expert-like",
            "mean_p_after": "mean confidence after",
            "n_strokes": "novice strokes",
        }
        show_table(curve.rename(columns=columns), key="tuning.advice_numbers")
    if research:
        with st.expander("Research: λ in the paper's update (Figure 3 of Ma et al. 2017)"):
            st.caption(
                "The paper's λ weighs the distance from the stroke in NNFB's gradient search itself. Here every "
                "metric may change (C = all) so that λ alone decides how many change, as in the paper's Figure 3; "
                "the product's advice uses λ in its choice of target instead (the curve above)."
            )
            # Computed only when asked for: it reruns NNFB's search at every λ of the paper's grid after each change.
            if st.toggle("Show Figure 3 for this session", key="tuning.figure3"):
                sweep = lambda_curve_data(ctx, novices.tolist())
                show_figure(readable_lambda_curve(lambda_curve(sweep), sweep), key="tuning.lambda_curve")
                figure3 = {
                    "lam": "λ",
                    "mean_changes": "mean metrics changed",
                    "mean_p_after": "mean confidence after",
                    "share_expert": "share made expert-like",
                    "n_strokes": "strokes",
                }
                show_table(sweep.rename(columns=figure3), key="tuning.lambda_numbers")
st.caption("Methods compared above: " + ", ".join(plain_method(m) for m in methods) + ".")
