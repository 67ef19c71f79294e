"""NNFB's advice on screen: the box that says whether the suggestion is enough, why the stroke is novice-like (the
drivers), what else could be coached (the alternatives), and the ranges a suggestion was kept in — the one expert
range the Tuning page lists and every chart shades.

The frames are plain pandas built from a :class:`~nnfb.FeedbackResult` and a run's ``settings["advice_ranges"]``,
so they are tested without a running app. Sentences and metric names come from the user's data: they are shown
with ``st.text`` or in dataframe cells, never as Markdown (an escaped ``www.…`` or ``:material/…:`` is still
turned into a link or an icon by Streamlit's Markdown); the boxes hold only our own words and numbers.
"""

from __future__ import annotations

import math
import re
from collections.abc import Collection, Mapping, Sequence
from typing import Any

import pandas as pd
import streamlit as st

from nnfb import FeedbackResult, ModelBundle, confidence_text, without_confidence_after
from ui.widgets import column_title, format_feature, inline_text, rounding

# What the Session page's column says of each outcome (sortable: "yes" first, then the two kinds of "not enough").
REACHES = {
    "reached": "yes",
    "not_reached": "no: closest change",
    "smaller_preferred": "no: smaller change chosen",
    "no_change": "no change possible",
    "expert": "",
}
# The filter the Session page offers on that column.
REACH_FILTERS = {
    "all": "Every stroke",
    "reached": "Suggestion makes it expert-like",
    "not_enough": "Suggestion is not enough",
}
DRIVERS_SHOWN = 3
SOURCE_WORDS = {
    "experts": "experts' range",
    "data": "valid range",
    "schema": "schema file",
    "educator": "your bound",
}
EXPERTS_BAND = "experts' range"
ALLOWED_BAND = "allowed range"


def percentile_words(q: float) -> str:
    """``5th–95th percentile`` for ``q = 0.05``."""
    return f"{_ordinal(100 * q)}–{_ordinal(100 * (1 - q))} percentile"


def _ordinal(value: float) -> str:
    text = f"{round(value, 1):g}"
    if "." in text:
        return f"{text}th"
    n = int(text)
    suffix = "th" if 10 <= n % 100 <= 20 else {1: "st", 2: "nd", 3: "rd"}.get(n % 10, "th")
    return f"{n}{suffix}"


# -- the outcome --------------------------------------------------------------------------------------------------


def headline(result: FeedbackResult, lam: float, unfreeze: str | None = None) -> tuple[str, str, str]:
    """(box kind, icon, our words) for ``result``'s outcome: ``success`` only when the suggestion makes the stroke
    expert-like; ``warning`` when it does not (two different notes: nothing allowed is enough, or λ chose a
    smaller change than would be); ``info`` when there is nothing to change. ``unfreeze``: the plain name of the
    metric the educator froze that holds the stroke back most (:func:`frozen_holding_back`), the first thing to
    try when nothing allowed is enough."""
    before, after = result.p_expert_before, result.p_expert_after
    change = f"confidence {confidence_text(before)} → {confidence_text(after)}"
    outcome = result.outcome or ("reached" if result.reached_expert else "not_reached")
    if not result.predicted_novice or outcome == "expert":
        return (
            "info",
            ":material/verified:",
            f"Already expert-like (confidence {confidence_text(before)}): nothing to change.",
        )
    if outcome == "no_change":
        return (
            "info",
            ":material/block:",
            (
                f"No change possible: nothing allowed makes this stroke more expert-like (confidence stays {confidence_text(before)})."
            ),
        )
    if outcome == "reached" and result.reached_expert:
        return "success", ":material/check_circle:", f"This change makes the stroke expert-like ({change})."
    if outcome == "smaller_preferred":
        return (
            "warning",
            ":material/compress:",
            (
                f"Smaller than needed: the preference for small changes (λ = {lam:g}) chose a change that leaves the "
                f"stroke novice-like ({change}). The sentence says what would be enough; lower λ in the sidebar to get it."
            ),
        )
    return (
        "warning",
        ":material/warning:",
        (
            f"Not enough on its own: the closest allowed change leaves the stroke novice-like ({change}). To go "
            + (
                f"further, unfreeze {unfreeze} on the Tuning page (you froze it, and it holds this stroke back most), "
                "allow one more change (C) in the sidebar or widen the ranges."
                if unfreeze
                else "further, allow one more change (C) in the sidebar or widen the ranges on the Tuning page."
            )
        ),
    )


def frozen_holding_back(result: FeedbackResult, bundle: ModelBundle, frozen: Collection[str]) -> str | None:
    """The plain name (Markdown-escaped) of the metric that holds ``result``'s stroke back most when it is one of
    ``frozen`` (the educator's frozen metrics; the schema's unchangeable ones cannot be unfrozen), else ``None``."""
    if not result.drivers:
        return None
    top = result.drivers[0]
    if not top.frozen or top.feature not in frozen or not bundle.schema[top.feature].mutable:
        return None
    return inline_text(bundle.schema[top.feature].label)


def show_suggestion(result: FeedbackResult, lam: float, unfreeze: str | None = None) -> None:
    """The outcome box (``unfreeze``: see :func:`headline`), then the sentence itself as plain text."""
    kind, icon, words = headline(result, lam, unfreeze)
    getattr(st, kind)(words, icon=icon)
    st.text(result.message)


def relation_words(bundle: ModelBundle, expression: str) -> str:
    """A schema relation with metric labels for names: ``stroke_length / duration`` → ``stroke length / duration``."""
    names = sorted(bundle.feature_names, key=len, reverse=True)
    if not names:
        return expression
    pattern = "|".join(re.escape(n) for n in names)  # one pass: a label is never replaced again
    return re.sub(pattern, lambda m: bundle.schema[m.group(0)].label, expression)


def expert_spreads(advice_ranges: Mapping[str, Any] | None) -> dict[str, float]:
    """The width of the experts' range per metric (what the sentences round to), from a run's ``advice_ranges``."""
    if not advice_ranges:
        return {}
    return {name: float(r["experts"][1] - r["experts"][0]) for name, r in advice_ranges["features"].items()}


def value_text(bundle: ModelBundle, feature: str, value: float, spreads: Mapping[str, float]) -> str:
    """``1290 mm/s²``: a value rounded as the sentences round it (to the experts' spread) when it is known; a
    whole-number metric's without decimals."""
    if feature in spreads:
        return rounding(bundle, feature, spreads[feature]).quantity(value)
    return format_feature(bundle, feature, value)


def consequence_lines(
    result: FeedbackResult, bundle: ModelBundle, spreads: Mapping[str, float] | None = None
) -> list[str]:
    """``drill speed (mm/s): 14 mm/s → 19 mm/s (it is stroke length / duration)`` per metric a relation moves."""
    spreads = spreads or {}
    lines = []
    for change in result.consequences:
        spec = bundle.schema[change.feature]
        how = f" (it is {relation_words(bundle, spec.derived)})" if spec.derived else ""
        lines.append(
            f"{column_title(spec)}: {value_text(bundle, change.feature, change.from_value, spreads)} → "
            f"{value_text(bundle, change.feature, change.to_value, spreads)}{how}"
        )
    return lines


# -- drivers and alternatives -------------------------------------------------------------------------------------


def drivers_frame(
    result: FeedbackResult,
    bundle: ModelBundle,
    frozen: Collection[str] = (),
    spreads: Mapping[str, float] | None = None,
) -> pd.DataFrame:
    """Every metric of the stroke, the one holding it back most first: how much moving it alone to the experts'
    median would add to the confidence, its value, the experts' median (rounded as the sentences round, with
    ``spreads`` from :func:`expert_spreads`), and whether a suggestion may change it."""
    spreads = spreads or {}
    rows = []
    strongest = max((d.log_odds for d in result.drivers if d.log_odds > 0), default=math.nan)
    for driver in result.drivers:
        spec = bundle.schema[driver.feature]
        if spec.derived and driver.feature not in frozen:
            status = f"follows from {relation_words(bundle, spec.derived)}"
        elif driver.frozen or driver.feature in frozen:
            status = "frozen: never changed"
        else:
            status = ""
        rows.append(
            {
                "metric": column_title(spec),
                "adds to confidence": driver.effect,
                "holds it back": 100 * max(driver.log_odds, 0.0) / strongest if strongest > 0 else math.nan,
                "this stroke": value_text(bundle, driver.feature, driver.value, spreads),
                "experts' median": value_text(bundle, driver.feature, driver.expert_median, spreads),
                "can it change?": status or "yes",
            }
        )
    return pd.DataFrame(
        rows,
        columns=["metric", "adds to confidence", "holds it back", "this stroke", "experts' median", "can it change?"],
    )


def drivers_columns() -> dict:
    return {
        "adds to confidence": st.column_config.NumberColumn(
            "adds to confidence",
            format="%+.2f",
            help="How much the confidence that the stroke is expert-like would rise if this metric alone were moved "
            "to the experts' median (0–1 scale).",
        ),
        "holds it back": st.column_config.ProgressColumn(
            "holds it back",
            width="small",
            format="%.0f%%",
            min_value=0.0,
            max_value=100.0,
            help="How strongly this metric holds the stroke back, against the metric that holds it back most "
            "(100 %), on the model's log-odds scale. On a stroke far from expert no single metric moves the "
            "confidence off 0, but this still says which one matters most.",
        ),
        "metric": st.column_config.TextColumn(),
        "can it change?": st.column_config.TextColumn(width="medium"),
    }


def alternatives_frame(result: FeedbackResult) -> pd.DataFrame:
    """The other changes worth coaching (other metrics), best first, with the confidence after each."""
    rows = [
        {
            # The confidence has its own column: the sentence's "; confidence then 0.44" would say it twice.
            "other change": without_confidence_after(alternative.message, alternative.p_expert_after),
            "confidence after": alternative.p_expert_after,
            "makes it expert-like": "yes" if alternative.reached_expert else "no",
        }
        for alternative in result.alternatives
    ]
    return pd.DataFrame(rows, columns=["other change", "confidence after", "makes it expert-like"])


def reach_label(result: FeedbackResult | None) -> str:
    """The Session page's "makes it expert-like" cell for a stroke (empty for a stroke that needs nothing)."""
    if result is None or not result.predicted_novice:
        return ""
    return REACHES.get(result.outcome or ("reached" if result.reached_expert else "not_reached"), "")


def keep_by_reach(label: str, choice: str) -> bool:
    """Whether a stroke whose cell reads ``label`` passes the Session page's filter ``choice``."""
    if choice == "reached":
        return label == REACHES["reached"]
    if choice == "not_enough":
        return bool(label) and label != REACHES["reached"]
    return True


# -- the ranges a suggestion is kept in ---------------------------------------------------------------------------


def _source_words(source: str) -> str:
    sides = source.split("/")
    if len(sides) == 2:
        return f"lowest: {SOURCE_WORDS.get(sides[0], sides[0])}; highest: {SOURCE_WORDS.get(sides[1], sides[1])}"
    return SOURCE_WORDS.get(source, source)


def ranges_frame(advice_ranges: Mapping[str, Any], bundle: ModelBundle) -> pd.DataFrame:
    """One row per metric: the valid range (what the simulator can produce), the experts' range and the range
    applied, in original units, and who set the applied one — exactly the run's ``advice_ranges``."""
    rows = []
    for name, r in advice_ranges["features"].items():
        rows.append(
            {
                "metric": column_title(bundle.schema[name]),
                "valid from": r["valid"][0],
                "valid to": r["valid"][1],
                "experts from": r["experts"][0],
                "experts to": r["experts"][1],
                "applied from": r["applied"][0],
                "applied to": r["applied"][1],
                "set by": _source_words(r["source"]),
            }
        )
    return pd.DataFrame(rows)


def span_text(bundle: ModelBundle, feature: str, low: float, high: float, spread: float | None = None) -> str:
    """``0.23–0.53 s``, rounded as the sentences round (about a hundredth of the experts' spread; a whole-number
    metric's without decimals: ``0–4``)."""
    width = high - low if spread is None else spread
    return rounding(bundle, feature, width if math.isfinite(width) else float("nan")).span(low, high)


def range_texts(advice_ranges: Mapping[str, Any], bundle: ModelBundle, feature: str) -> dict[str, str]:
    """``feature``'s experts' range as the sentences write it (``0.23–0.53 s``, rounded to about a hundredth of
    the range) and who set the range applied (``experts' range``, ``your bound``, ...)."""
    r = advice_ranges["features"][feature]
    return {"experts": span_text(bundle, feature, *r["experts"]), "source": _source_words(r["source"])}


def advice_band(
    advice_ranges: Mapping[str, Any] | None, feature_names: Sequence[str]
) -> tuple[tuple[list[float], list[float]] | None, list[str] | str]:
    """The band the charts shade — the applied advice range of every feature — and its label per feature:
    ``experts' range (5th–95th percentile)`` where it is the experts', ``allowed range`` where the educator, the
    schema or the valid range set it. ``(None, label)`` when the run records no ranges (the chart then shades the
    experts' default range itself)."""
    q = 0.05 if advice_ranges is None else float(advice_ranges.get("expert_quantile", 0.05))
    experts = f"{EXPERTS_BAND} ({percentile_words(q)})"
    if advice_ranges is None:
        return None, experts
    features = advice_ranges["features"]
    lower = [float(features[f]["applied"][0]) for f in feature_names]
    upper = [float(features[f]["applied"][1]) for f in feature_names]
    labels = [experts if features[f]["source"] == "experts" else ALLOWED_BAND for f in feature_names]
    return (lower, upper), labels
