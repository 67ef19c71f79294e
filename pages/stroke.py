"""Stroke: one stroke against experts and novices, NNFB's suggestion, the baselines side by side, and a what-if editor."""

from __future__ import annotations

import time

import numpy as np
import streamlit as st

from nnfb.plots.session import stroke_profile
from ui.state import (
    MODEL_LABELS,
    feedback_for,
    get_context,
    method_label,
    novice_rows,
    select_stroke,
    selected_stroke,
    session_probabilities,
)
from ui.widgets import column_title, comparison_frame, format_feature, other_model_probability

ctx = get_context()
session, bundle = ctx.session, ctx.bundle
ids = session.stroke_ids()
p = session_probabilities(ctx)
novices = novice_rows(ctx).tolist()
row = selected_stroke(ctx)

# -- which stroke ---------------------------------------------------------------------------------------------
st.title(f"Stroke {ids[row]}")
previous = [r for r in novices if r < row]
following = [r for r in novices if r > row]
nav_prev, nav_pick, nav_next = st.columns([1, 3, 1], vertical_alignment="bottom")
nav_prev.button(
    "← Previous novice stroke",
    key="stroke.prev",
    disabled=not previous,
    use_container_width=True,
    on_click=select_stroke,
    args=(previous[-1] if previous else row,),
)
nav_next.button(
    "Next novice stroke →",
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
    format_func=lambda r: f"{ids[r]} — {'novice' if p[r] < 0.5 else 'expert-like'} ({p[r]:.2f})",
    on_change=lambda: select_stroke(int(st.session_state["stroke.pick"])),
)
details = [f"session {ctx.session_label}"]
for column in ("participant", "time"):
    value = session.column_or_none(column)[row]
    if value is not None:
        details.append(f"{column} {value}{' s' if column == 'time' else ''}")
position = f"novice stroke {novices.index(row) + 1} of {len(novices)}" if row in novices else "rated expert-like"
st.caption(" · ".join([position, *details]))

# -- NNFB's suggestion ----------------------------------------------------------------------------------------
values = session.X[row]
# NNFB first and shown at once; the baselines (ILP with C ≥ 2 solves an integer program for seconds) follow.
started = time.perf_counter()
nnfb_result = feedback_for(ctx, "nnfb", rows=[row]).results[0]
nnfb_ms = (time.perf_counter() - started) * 1000.0
second = ctx.other_model

st.subheader("NNFB's suggestion")
if nnfb_result.changes:
    st.success(f"**{nnfb_result.message}**", icon=":material/lightbulb:")
else:
    st.info(nnfb_result.message)
used = dict(nnfb_result.params)  # read back from the result: what the search really ran with
st.caption(
    f"NNFB ran with λ = {used.get('lam', float('nan')):g}, ε = {used.get('eps', float('nan')):g} and at most "
    f"C = {ctx.settings.max_changes} changed metric(s) within the ranges set on the Tuning page"
    + (", narrowed to the experts' range." if ctx.settings.expert_range else ".")
)
cols = st.columns(3 if second else 2)
cols[0].metric(
    "Expert probability (neural network)",
    f"{nnfb_result.p_expert_after:.2f}",
    delta=f"{nnfb_result.p_expert_after - nnfb_result.p_expert_before:+.2f} from {nnfb_result.p_expert_before:.2f}",
    help="Before → after applying the suggestion, rated by the network NNFB searched on.",
)
if second:
    before, after = other_model_probability(bundle, np.vstack([values, nnfb_result.target]), second)
    cols[1].metric(
        f"Second opinion ({MODEL_LABELS[second]})",
        f"{after:.2f}",
        delta=f"{after - before:+.2f} from {before:.2f}",
        help="A different model rates the same suggestion: agreement means the advice does not rely on one "
        "model's quirks.",
    )
timing = cols[-1].empty()
timing.metric("Server time for the suggestions", f"{nnfb_ms:.0f} ms", help="NNFB's suggestion; the baselines follow.")

# -- baselines ------------------------------------------------------------------------------------------------
st.subheader("All methods side by side")
if ctx.methods:
    spinner = "Running the baselines…" + (
        " ILP solves an exact integer program when C ≥ 2, which can take a few seconds per stroke."
        if "ilp" in ctx.methods and ctx.settings.max_changes > 1
        else ""
    )
    with st.spinner(spinner):
        baseline_results = feedback_for(ctx, ctx.methods, rows=[row]).results
    server_ms = (time.perf_counter() - started) * 1000.0
    timing.metric(
        "Server time for the suggestions",
        f"{server_ms:.0f} ms",
        help=f"Time to compute (or fetch) every suggestion on this page after the last change; NNFB's took "
        f"{nnfb_ms:.0f} ms.",
    )
    frame = comparison_frame(ctx, [nnfb_result, *baseline_results])
    before = {kind: float(other_model_probability(bundle, values, kind)[0]) for kind in bundle.models}
    st.caption(
        "Expert probability of the stroke as performed: "
        + ", ".join(f"{MODEL_LABELS.get(k, k)} {v:.2f}" for k, v in before.items())
        + ". *NN after* and *forest after* rate the suggested stroke by the neural network and by the random forest: "
        "a method's own model is in *searched on*, the other one is a second opinion. "
        + " ".join(f"{method_label(m)}." for m in ("nnfb", *ctx.methods))
    )
    probability = {
        c: st.column_config.ProgressColumn(c, min_value=0.0, max_value=1.0, format="%.2f")
        for c in frame.columns
        if c.endswith(" after")
    }
    st.dataframe(
        frame,
        hide_index=True,
        key="stroke.methods",
        column_config={
            **probability,
            "suggestion": st.column_config.TextColumn(width="large"),
            "time (ms)": st.column_config.NumberColumn(format="%.1f"),
        },
    )
else:
    st.caption("Choose baselines in the sidebar (*Baselines to compare with NNFB*) to see them here.")

# -- the stroke against the training distributions ------------------------------------------------------------
st.subheader("This stroke against experts and novices")
st.plotly_chart(
    stroke_profile(
        values,
        ctx.training.X,
        ctx.training.labels,
        bundle.schema,
        target=nnfb_result.target if nnfb_result.changes else None,
    ),
    key="stroke.profile",
)

# -- what-if --------------------------------------------------------------------------------------------------
st.subheader("What if…")
st.caption("Change the metrics by hand (original units) and see how both models rate the stroke.")
if st.session_state.get("whatif.row") != (ctx.session_key, row):
    st.session_state["whatif.row"] = (ctx.session_key, row)
    for j, feature in enumerate(bundle.feature_names):
        st.session_state[f"whatif.{feature}"] = float(values[j])


def _load(target: tuple[float, ...]) -> None:
    for j, feature in enumerate(bundle.feature_names):
        st.session_state[f"whatif.{feature}"] = float(target[j])


load_a, load_b, _ = st.columns([1, 1, 2])
load_a.button("Start from the stroke", key="whatif.reset", on_click=_load, args=(tuple(values),))
load_b.button(
    "Start from NNFB's suggestion",
    key="whatif.suggestion",
    on_click=_load,
    args=(nnfb_result.target,),
    disabled=not nnfb_result.changes,
)
inputs = st.columns(min(len(bundle.feature_names), 6))
edited = np.empty(len(bundle.feature_names))
for j, spec in enumerate(bundle.schema.features):
    span = float(bundle.scaler.span[j]) or 1.0
    edited[j] = inputs[j % len(inputs)].number_input(
        column_title(spec),
        key=f"whatif.{spec.name}",
        step=float(f"{span / 100:.1g}"),
        format="%.4g",
        help=f"{spec.description} As performed: {format_feature(bundle, spec.name, values[j])}.".strip(),
    )
results = st.columns(len(bundle.models))
for col, kind in zip(results, bundle.models, strict=True):
    now, then = other_model_probability(bundle, np.vstack([edited, values]), kind)
    col.metric(
        f"Expert probability ({MODEL_LABELS.get(kind, kind)})", f"{now:.2f}", delta=f"{now - then:+.2f} from {then:.2f}"
    )
changed = [spec for j, spec in enumerate(bundle.schema.features) if not np.isclose(edited[j], values[j])]
outside = [
    spec.label
    for j, spec in enumerate(bundle.schema.features)
    if spec.lower is not None and spec.upper is not None and not spec.lower <= edited[j] <= spec.upper
]
if changed:
    st.caption("Changed: " + ", ".join(spec.label for spec in changed) + ".")
if outside:
    st.warning("Outside the range seen in training (the models are guessing there): " + ", ".join(outside) + ".")
st.caption(f"Methods shown: {', '.join(method_label(m) for m in ('nnfb', *ctx.methods))}.")
