"""The Stroke page's what-if editor: change a stroke's metrics by hand and see how every model rates it.

The inputs keep their values for the whole browser session (``persist_state="session"``): leaving the Stroke page
and coming back shows the same stroke's values, edited or not, never an empty input (which Streamlit would show
as 0 — issue 14, bug 1). They are filled from the stroke whenever another stroke is opened.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any, Final

import numpy as np
import streamlit as st

from nnfb import confidence_text
from ui.config import MODEL_LABELS
from ui.context import ReviewContext
from ui.keys import Keys
from ui.widgets import (
    column_title,
    confidence_change,
    format_feature,
    input_format,
    input_value,
    markdown_or_none,
    other_model_probability,
    plain_caption,
    whole_input,
)

ROW = Keys.WHATIF  # (session key, row) the inputs were last filled from
SCOPE: Final = "session"
PER_ROW: Final = 6  # inputs side by side


def _key(feature: str) -> str:
    return f"whatif.{feature}"


def _load(features: Sequence[str], values: Sequence[float], whole: Sequence[bool]) -> None:
    for feature, value, is_whole in zip(features, values, whole, strict=True):
        st.session_state[_key(feature)] = input_value(value, is_whole)


def render_what_if(ctx: ReviewContext, row: int, suggestion: Sequence[float] | None) -> None:
    """Inputs for every metric of stroke ``row`` (original units), filled from the stroke when it is opened, or
    from NNFB's ``suggestion`` (``None``: no change suggested) on request; both models rate the edited stroke."""
    bundle = ctx.bundle
    features = bundle.feature_names
    values = ctx.session.X[row]
    # A whole-number metric (a count, a zoom step) is edited in whole numbers: step 1, no decimals, as the
    # sentences write it (and NNFB's suggestion sets it), when the session records it so.
    whole = tuple(whole_input(bundle, f, ctx.session.X[:, j]) for j, f in enumerate(features))
    if st.session_state.get(ROW) != (ctx.session_key, row) or any(_key(f) not in st.session_state for f in features):
        st.session_state[ROW] = (ctx.session_key, row)
        _load(features, values, whole)
    load_a, load_b, _ = st.columns([1.1, 1.4, 1.5])
    load_a.button("Start from the stroke", key="whatif.reset", on_click=_load, args=(features, tuple(values), whole))
    load_b.button(
        "Start from NNFB's suggestion",
        key="whatif.suggestion",
        on_click=_load,
        args=(features, tuple(suggestion if suggestion is not None else values), whole),
        disabled=suggestion is None,
    )
    # Rows of up to PER_ROW inputs, each row its own columns aligned at the bottom: a long metric name that wraps
    # onto two lines does not push its input below its neighbours', and the 7th metric starts a row of its own.
    per_row = min(len(features), PER_ROW)
    edited = np.empty(len(features))
    inputs: list[Any] = []
    for j, spec in enumerate(bundle.schema.features):
        span = float(bundle.scaler.span[j]) or 1.0
        if j % per_row == 0:
            inputs = st.columns(per_row, vertical_alignment="bottom")
        column = inputs[j % per_row]
        # Widget labels and tooltips are Markdown: a metric name or description that Markdown could change is
        # shown as plain text above its input instead.
        label = markdown_or_none(column_title(spec))
        if label is None:
            column.text(column_title(spec))
        # The value as performed carries the schema's unit, a user string too: each part only when Markdown
        # cannot change it.
        parts = (spec.description, f"As performed: {format_feature(bundle, spec.name, values[j])}.")
        tip = " ".join(shown for shown in map(markdown_or_none, parts) if shown)
        edited[j] = column.number_input(
            label or f"metric {j + 1}",
            key=_key(spec.name),
            step=1 if whole[j] else float(f"{span / 100:.1g}"),
            format="%d" if whole[j] else input_format(bundle, spec.name),
            help=tip or None,
            label_visibility="visible" if label else "collapsed",
            persist_state=SCOPE,
        )
    for col, kind in zip(st.columns(len(bundle.models)), bundle.models, strict=True):
        now, then = other_model_probability(bundle, np.vstack([edited, values]), kind)
        col.metric(
            f"Confidence ({MODEL_LABELS.get(kind, kind)})",
            confidence_text(now),  # as the sentences and the outcome box write it ("0.0002", never "0.00")
            **confidence_change(then, now, unchanged=f"as performed: {confidence_text(then)}"),
            help="Confidence that the edited stroke is expert-like, by this model (0–1).",
        )
    specs = bundle.schema.features
    changed = [spec.label for j, spec in enumerate(specs) if not np.isclose(edited[j], values[j])]
    outside = [
        spec.label
        for j, spec in enumerate(specs)
        if spec.lower is not None and spec.upper is not None and not spec.lower <= edited[j] <= spec.upper
    ]
    if changed:
        plain_caption("Changed: " + ", ".join(changed) + ".", changed)
    if outside:
        st.warning("Outside the range seen in training (the models are guessing there):", icon=":material/warning:")
        st.text(", ".join(outside))
