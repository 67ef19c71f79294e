"""The Tuning page's bounds editor: the range every metric may take in a suggestion, which are frozen, and — next to
them — the valid, experts' and applied range with who set it; and NNFB's weight of values typical of experts (β).

The inputs show the range applied. Where nobody set a bound, that is the default of the advice policy (the
experts' range, or the valid range with "Keep suggestions where experts are" off) or the schema's advice range; an
input moved away from that default becomes the educator's bound for that side, and an input moved back to it
clears the bound. When the defaults change (the switch, another model) the inputs are filled again.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import replace
from typing import Any

import numpy as np
import streamlit as st

from nnfb import FeedbackSettings, range_text
from nnfb.plausibility import MAX_PLAUSIBILITY, PLAUSIBILITY_GRID, chosen_by_user, model_plausibility
from ui.advice import range_texts
from ui.config import TYPICALITY_OWN, TYPICALITY_TYPED
from ui.context import AppContext, ReviewContext
from ui.keys import Keys
from ui.state import set_bounds, settings_problem
from ui.widgets import (
    column_title,
    format_feature,
    inline_text,
    input_format,
    markdown_or_none,
    plain_caption,
    rounding,
    whole_number,
)

WIDTHS = [1.6, 1.1, 1.1, 0.8, 1.8, 2.4]
# β the Tuning page offers: the model's own (the default), none, the grid the models choose from, and another
# value the educator types (Keys.TYPICALITY_TYPED).
TYPICALITY_CHOICES: tuple[str | float, ...] = (TYPICALITY_OWN, 0.0, *PLAUSIBILITY_GRID, TYPICALITY_TYPED)
FILLED = "tuning.filled_from"  # the defaults the inputs were last filled from


def _key(kind: str, feature: str) -> str:
    return f"tuning.{kind}.{feature}"


def default_ranges(ctx: AppContext) -> dict[str, tuple[float, float]]:
    """Per metric, the range a suggestion is kept in when the educator sets no bound (original units)."""
    ranges = ctx.bundle.constraints(replace(ctx.settings, bounds=())).ranges
    if ranges is None:  # cannot happen: a bundle's constraints always record the ranges they applied
        raise ValueError("The model's constraints record no ranges.")
    return {
        n: (float(lo), float(hi)) for n, lo, hi in zip(ranges.feature_names, ranges.lower, ranges.upper, strict=True)
    }


def _fill(ctx: AppContext, defaults: Mapping[str, tuple[float, float]], overwrite: bool) -> None:
    stored = dict(st.session_state.get(Keys.BOUNDS, {}))
    frozen = set(st.session_state.get(Keys.FROZEN, []))
    for spec in ctx.bundle.schema.features:
        lo, hi = stored.get(spec.name, (None, None))
        values = {
            _key("lo", spec.name): float(defaults[spec.name][0] if lo is None else lo),
            _key("hi", spec.name): float(defaults[spec.name][1] if hi is None else hi),
            _key("frozen", spec.name): spec.name in frozen or not spec.mutable,
        }
        for key, value in values.items():
            if overwrite or key not in st.session_state:
                st.session_state[key] = value


def reset_bounds(ctx: AppContext) -> None:
    """Every range back to its default and nothing frozen (a widget callback)."""
    set_bounds({}, [])
    _fill(ctx, default_ranges(ctx), overwrite=True)


def _limit(col: Any, label: str, key: str, step: float, fmt: str) -> float:
    return col.number_input(label, key=key, step=step, format=fmt, label_visibility="collapsed")


def _side(value: float, default: float) -> float | None:
    """The educator's bound for one side: ``None`` when the input still shows the default."""
    return None if np.isclose(value, default, rtol=1e-9, atol=1e-12) else float(value)


def bounds_editor(ctx: AppContext) -> tuple[bool, dict[str, tuple[Any, Any]]]:
    """One line per metric: lowest and highest allowed value, frozen, and two cells the page fills with the ranges
    (:func:`fill_range_cells`) once it has the run that applied them. Returns (whether this run stored new bounds
    or frozen metrics, the cells per metric). An inverted range is refused, with the reason."""
    stored = dict(st.session_state.get(Keys.BOUNDS, {}))
    frozen = set(st.session_state.get(Keys.FROZEN, []))
    defaults = default_ranges(ctx)
    marker = (ctx.bundle.cache_key, ctx.settings.advice_range, ctx.settings.expert_quantile)
    refill = st.session_state.get(FILLED) != marker
    _fill(ctx, defaults, overwrite=refill)  # the inputs start from the stored settings when the page opens
    st.session_state[FILLED] = marker
    titles = [
        "Metric",
        "Lowest allowed",
        "Highest allowed",
        "Frozen",
        "Set by · valid range",
        "Seen in training · this stroke",
    ]
    for col, text in zip(st.columns(WIDTHS), titles, strict=True):
        col.markdown(f"**{text}**")
    new_bounds: dict[str, tuple[float | None, float | None]] = {}
    new_frozen: list[str] = []
    problems = []
    cells: dict[str, tuple[Any, Any]] = {}
    for spec in ctx.bundle.schema.features:
        name_col, lo_col, hi_col, frozen_col, range_col, seen_col = st.columns(WIDTHS, vertical_alignment="center")
        name_col.text(column_title(spec), help=markdown_or_none(spec.description))
        label = markdown_or_none(spec.label) or "this metric"  # widget labels are Markdown (here hidden: aria)
        low, high = defaults[spec.name]
        # A whole-number metric (a count, a zoom step) steps by one; its bounds may still be set between.
        step = 1.0 if whole_number(ctx.bundle, spec.name) else float(f"{(high - low) / 50 or 0.01:.1g}")
        fmt = input_format(ctx.bundle, spec.name)
        lo = _limit(lo_col, f"Lowest allowed {label}", _key("lo", spec.name), step, fmt)
        hi = _limit(hi_col, f"Highest allowed {label}", _key("hi", spec.name), step, fmt)
        is_frozen = frozen_col.toggle(
            f"Freeze {label}",
            key=_key("frozen", spec.name),
            label_visibility="collapsed",
            disabled=not spec.mutable,
            help="A frozen metric is never changed by any method."
            if spec.mutable
            else "The schema marks this metric as not changeable.",
        )
        cells[spec.name] = (range_col.container(), seen_col.container())
        if lo > hi:
            problems.append(f"{spec.label}: the lowest allowed value {lo:g} is above the highest {hi:g}.")
            continue
        sides = (_side(lo, low), _side(hi, high))
        if sides != (None, None):
            new_bounds[spec.name] = sides
        if is_frozen and spec.mutable:
            new_frozen.append(spec.name)
    if not problems and (new_bounds != stored or set(new_frozen) != frozen):
        problem = _refusal(ctx, new_bounds, new_frozen)
        if problem is None:
            set_bounds(new_bounds, new_frozen)
            return True, cells
        problems.append(problem)
    if problems:
        st.error(inline_text("Not applied — " + "; ".join(problems) + " Fix the range to apply your changes."))
    return False, cells


def _refusal(ctx: AppContext, bounds: Mapping[str, tuple[float | None, float | None]], frozen: list[str]) -> str | None:
    """Why the model cannot apply these bounds (one outside what the simulator can produce...), or ``None``.
    Refused here, the settings stay as they were; stored, every bound would be ignored."""
    settings = ctx.settings
    wanted = FeedbackSettings.create(
        max_changes=settings.max_changes,
        bounds=bounds,
        frozen=frozen,
        advice_range=settings.advice_range,
        expert_quantile=settings.expert_quantile,
    )
    return settings_problem(ctx.bundle, wanted)


def fill_range_cells(
    ctx: ReviewContext, cells: Mapping[str, tuple[Any, Any]], advice_ranges: Mapping[str, Any], row: int
) -> None:
    """Write each metric's ranges next to its inputs (which show the range applied): who set the applied range and
    the valid range; the experts' range (rounded as the sentences round it), the whole training table's range,
    and stroke ``row``'s value."""
    X_train = ctx.training.X
    for j, name in enumerate(ctx.bundle.feature_names):
        range_cell, seen_cell = cells[name]
        text = range_texts(advice_ranges, ctx.bundle, name)
        valid_low, valid_high = advice_ranges["features"][name]["valid"]
        unit = ctx.unit(name)
        plain_caption(text["source"], [unit], container=range_cell)
        plain_caption(f"valid {_span(ctx, name, valid_low, valid_high)}", [unit], container=range_cell)
        seen = _span(ctx, name, float(X_train[:, j].min()), float(X_train[:, j].max()))
        plain_caption(f"experts {text['experts']} · all {seen}", [unit], container=seen_cell)
        value = format_feature(ctx.bundle, name, ctx.session.X[row, j])
        plain_caption(f"this stroke {value}", [unit], container=seen_cell)


def _span(ctx: AppContext, name: str, low: float, high: float) -> str:
    """``0.1–30.0 mm``, ``-90.0 to 90.0°``: limits with the precision the training range calls for (as the tables
    show values), joined as the sentences join them; a whole-number metric's as the sentences write its ranges
    (``0–8``)."""
    span = float(ctx.bundle.scaler.span[ctx.bundle.feature_names.index(name)])
    if whole_number(ctx.bundle, name):
        return rounding(ctx.bundle, name, span).span(low, high)
    return range_text(low, high, span, ctx.unit(name))


def typicality_input(ctx: AppContext) -> None:
    """NNFB's weight of values typical of experts (β): the model's own (the default, showing its value), one of
    :data:`TYPICALITY_CHOICES`, or "another value…", which shows a number input for any β the command line takes
    (0 to 1e6; it starts at the model's own). Kept for the whole browser session (``Keys.TYPICALITY``, and the
    typed value ``Keys.TYPICALITY_TYPED``); every page's advice uses it, as it uses the sidebar's λ
    (:func:`ui.state.current_method_params`)."""
    own = model_plausibility(ctx.bundle.advice)
    how = "fixed when it was trained" if chosen_by_user(ctx.bundle.advice) else "chosen on its training strokes"

    def label(choice: str | float) -> str:
        if choice == TYPICALITY_OWN:
            return f"the model's ({own:g}, {how})"
        if choice == TYPICALITY_TYPED:
            return "another value…"
        return "0 (none)" if choice == 0 else f"{choice:g}"

    st.selectbox(
        "β — preference for values typical of experts",
        TYPICALITY_CHOICES,
        format_func=label,
        key=Keys.TYPICALITY,
        persist_state="session",
        help="How strongly a suggestion prefers values experts commonly use over values at the edge of the "
        "experts' range, where the network is most confident but other models often disagree. The model's own "
        "is chosen when it is trained: the smallest that keeps suggestions off that edge on its training strokes. "
        "0 ignores typicality; "
        "larger values pull suggestions towards the experts' median, at some cost in confidence. "
        "Applies to NNFB's advice on every page, and to the Report page's command (--typicality). "
        "Choose “another value…” to type one that is not in the list.",
    )
    if st.session_state.get(Keys.TYPICALITY) != TYPICALITY_TYPED:
        return
    if not isinstance(st.session_state.get(Keys.TYPICALITY_TYPED), (int, float)):
        st.session_state[Keys.TYPICALITY_TYPED] = float(own)  # starts at the model's own
    st.number_input(
        "Your β",
        min_value=0.0,
        max_value=MAX_PLAUSIBILITY,
        step=0.1,
        format="%g",
        key=Keys.TYPICALITY_TYPED,
        persist_state="session",
        help="Any weight from 0 to 1,000,000 for values typical of experts. 0 ignores typicality; the larger it "
        f"is, the closer suggestions stay to what experts commonly do. The model's own is {own:g}; the list's "
        "values go up to 3, beyond which typicality alone mostly decides.",
    )
