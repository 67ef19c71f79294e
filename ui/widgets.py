"""Small helpers the pages share: column titles with units, the display frames (strokes, methods side by side),
the second opinion, and the few Streamlit pieces several pages draw (column formats, warnings, literal text).

The frames are plain pandas, so they are tested without a running app; only :func:`comparison_columns`,
:func:`show_warnings` and :func:`literal` touch Streamlit.
"""

from __future__ import annotations

import math
import re
from collections.abc import Callable, Iterable, Mapping, Sequence
from typing import Any, Literal, TypedDict, overload

import numpy as np
import pandas as pd
import streamlit as st
from streamlit.delta_generator import DeltaGenerator
from streamlit.elements.arrow import DataframeState

from nnfb import (
    NOVICE_THRESHOLD,
    FeatureSpec,
    FeedbackResult,
    ModelBundle,
    Rounding,
    StrokeTable,
    confidence_text,
    count_text,
    format_value,
    rounds_up_to_threshold,
    significant,
    with_unit,
)
from ui.config import MODEL_LABELS, method_help, method_name, plain_method
from ui.context import AppContext
from ui.keys import Keys
from ui.state import pick_session

SHORT_MODEL = {"nn": "NN", "forest": "forest"}
# The comparison's column per model, in an educator's words: the network is the main rating, the forest a second
# opinion (the research view adds which model each method searched, and more).
AFTER_COLUMN = {"nn": "confidence after (network)", "forest": "second opinion (forest)"}
CONFIDENCE = "confidence"
CONFIDENCE_HELP = (
    f"Confidence that the stroke is expert-like, by the neural network (0–1); below {NOVICE_THRESHOLD:g} "
    "the stroke counts as novice."
)
PLACEHOLDER = ""  # what a table shows for a missing value (never "None")


def strokes_text(n: int, kind: str = "") -> str:
    """``1 stroke``, ``2,400 strokes``, ``1 novice stroke``: a count of strokes as a sentence says it."""
    return count_text(n, f"{kind + ' ' if kind else ''}stroke")


def ms_text(seconds: float) -> str:
    """A duration in milliseconds with two significant digits: 0.000123 s → ``0.12 ms``."""
    return f"{significant(seconds * 1000.0)} ms"


class MetricDelta(TypedDict, total=False):
    """The ``st.metric`` keyword arguments of a change (:func:`metric_delta`), typed as ``st.metric`` takes them."""

    delta: str
    delta_color: Literal["normal", "inverse", "off"]
    delta_arrow: Literal["auto", "up", "down", "off"]


def metric_delta(
    change: float, text: str, *, digits: int = 2, inverse: bool = False, unchanged: str = "no change"
) -> MetricDelta:
    """``st.metric`` keyword arguments for a change shown as ``text`` (e.g. ``+0.12 since the first``). A change
    that rounds to zero at ``digits`` is ``unchanged``, in grey: never a red "−0.00"."""
    if not np.isfinite(change) or round(float(change), digits) == 0:
        return {"delta": unchanged, "delta_color": "off", "delta_arrow": "off"}
    return {"delta": text, "delta_color": "inverse" if inverse else "normal"}


def confidence_change(before: float, after: float, unchanged: str | None = None) -> MetricDelta:
    """:func:`metric_delta` for a confidence going from ``before`` to ``after`` ("+0.60 from 0.09"); ``unchanged``
    defaults to "unchanged from 0.09"."""
    return metric_delta(
        after - before,
        f"{after - before:+.2f} from {confidence_text(before)}",
        unchanged=f"unchanged from {confidence_text(before)}" if unchanged is None else unchanged,
    )


def session_picker(ctx: AppContext, *, key: str = Keys.PICK, container=st) -> None:
    """When the file under review holds several (participant, session) pairs: the picker of the one reviewed.

    Shared by the Session, Stroke, Live and Report pages (the choice is kept for the file, across pages)."""
    if len(ctx.groups) <= 1 or ctx.session_file is None:
        return
    groups, file = ctx.groups, ctx.session_file
    st.session_state[key] = ctx.pick  # mirrors the kept choice; choosing another one keeps it (a callback)

    def picked() -> None:
        group = groups[int(st.session_state[key])]
        pick_session(file.fingerprint, group.participant, group.session)

    container.selectbox(
        f"This file holds {len(groups)} sessions; you review one at a time",
        list(range(len(groups))),
        format_func=lambda i: f"{groups[i].label} ({strokes_text(len(groups[i].rows))})",
        key=key,
        on_change=picked,
        help="Each (participant, session) pair of the file is its own session: its timeline, strokes, report and "
        "progress point. The choice holds on every page.",
    )


def column_title(spec: FeatureSpec) -> str:
    """``drill force (N)``: the feature's plain name with its unit, for table headers and inputs."""
    return f"{spec.label} ({spec.unit})" if spec.unit else spec.label


def input_format(bundle: ModelBundle, feature: str) -> str:
    """The printf format of a number input for ``feature``: four significant digits (``%.4g``: "0.3569", "89.86",
    "5") unless the metric's values reach 10,000 or its range is below 0.01 wide, where ``%g`` would turn to
    exponent notation ("2.331e+04", "7.398e-06"); then fixed decimals, about a thousandth of its range."""
    j = bundle.feature_names.index(feature)
    largest = float(max(abs(bundle.scaler.minimum[j]), abs(bundle.scaler.maximum[j])))
    span = float(bundle.scaler.span[j])
    if not (math.isfinite(largest) and math.isfinite(span)) or span <= 0 or (largest < 1e4 and span >= 0.01):
        return "%.4g"
    return f"%.{min(12, max(0, 3 - math.floor(math.log10(span))))}f"


def format_feature(bundle: ModelBundle, feature: str, value: float) -> str:
    """A value with the precision its range calls for, and its unit: ``0.48 N``; a whole-number metric without
    decimals (``3``), as the sentences write it."""
    j = bundle.feature_names.index(feature)
    span = float(bundle.scaler.span[j])
    if whole_number(bundle, feature):
        return rounding(bundle, feature, span).quantity(float(value))
    return with_unit(format_value(float(value), span), bundle.schema[feature].unit)


def whole_number(bundle: ModelBundle, feature: str) -> bool:
    """Whether ``feature`` is one of the model's whole-number metrics (every training stroke a whole number: a
    count, a zoom step; :attr:`nnfb.ModelBundle.integer_features`): its values and ranges are written without
    decimals, as the sentences write them."""
    return feature in bundle.integer_features


def rounding(bundle: ModelBundle, feature: str, spread: float) -> Rounding:
    """How the sentences write ``feature``'s values for an experts' ``spread`` (:meth:`nnfb.Rounding.for_spread`,
    whole numbers for a whole-number metric)."""
    return Rounding.for_spread(spread, bundle.schema[feature].unit, whole=whole_number(bundle, feature))


def whole_input(bundle: ModelBundle, feature: str, values: Sequence[float] | np.ndarray) -> bool:
    """Whether the number input of ``feature`` takes whole numbers (step 1, no decimals): a whole-number metric
    whose ``values`` (the strokes it is filled from) are all whole numbers. A session that records a count with
    decimals keeps a decimal input, so that the input shows the stroke's own value."""
    if not whole_number(bundle, feature):
        return False
    v = np.asarray(values, dtype=float)
    return bool(np.all(np.isfinite(v) & (v == np.round(v))))


def input_value(value: float, whole: bool) -> float | int:
    """A number input's value: an ``int`` for a whole-number input (Streamlit's integer input: step 1, no
    decimals), else a ``float``."""
    return int(round(float(value))) if whole else float(value)


def shown_confidence(p: float | np.ndarray) -> np.ndarray:
    """Confidences for a table that formats them with two decimals: a novice one that would round up to the
    threshold (0.4996 → "0.50", next to "novice below 0.5") is shown as 0.49; every other value as it is. The
    report's rule too (``nnfb.report.page_words.probability``)."""
    return np.where(rounds_up_to_threshold(p), NOVICE_THRESHOLD - 0.01, np.asarray(p, dtype=float))


def strokes_frame(
    session: StrokeTable, bundle: ModelBundle, p_expert: np.ndarray, rows: Sequence[int] | np.ndarray
) -> pd.DataFrame:
    """The strokes of ``rows`` for display: ids, the model's rating, and every metric in original units."""
    rows = np.asarray(rows, dtype=int)
    frame = session.frame.iloc[rows]
    out = pd.DataFrame(index=pd.RangeIndex(len(rows)))
    out["stroke"] = session.stroke_ids(rows.tolist())
    for column in ("participant", "session"):
        if column in frame.columns:
            out[column] = frame[column].to_numpy()
    if "time" in frame.columns:
        out["time (s)"] = frame["time"].to_numpy()
    if "label" in frame.columns:
        out["label (given)"] = frame["label"].to_numpy()
    out[CONFIDENCE] = shown_confidence(p_expert[rows])
    out["rated"] = np.where(p_expert[rows] < NOVICE_THRESHOLD, "novice", "expert-like")
    for spec in bundle.schema.features:
        values = frame[spec.name].to_numpy()
        # A whole-number metric shows as one ("3", not "3.0"): integers, when every shown stroke has a whole one.
        out[column_title(spec)] = values.astype(np.int64) if whole_input(bundle, spec.name, values) else values
    return out


def other_model_probability(bundle: ModelBundle, targets: np.ndarray, kind: str) -> np.ndarray:
    """How model ``kind`` rates target strokes given in original units (the second opinion)."""
    targets = np.atleast_2d(np.asarray(targets, dtype=float))
    return bundle.model(kind).expert_probability(bundle.scale(targets))


def comparison_frame(ctx: AppContext, results: Sequence[FeedbackResult], research: bool = False) -> pd.DataFrame:
    """One row per method for one stroke: the method (what it does, in plain words), the suggestion, and the
    confidence after it by *both* models (the network, and the forest as a second opinion). Each result's
    ``target`` (original units) is rated by every model of the bundle, so all methods are compared on the same
    footing. ``research`` adds the paper's short name, the model each method searched on, the number of changes,
    whether the answer is proven optimal and the time it took."""
    rows = []
    for result in results:
        row: dict[str, object] = {"method": plain_method(result.method), "suggestion": result.message}
        for kind in ctx.bundle.models:
            after = (
                result.p_expert_after
                if kind == result.model
                else other_model_probability(ctx.bundle, np.asarray(result.target), kind)[0]
            )
            row[AFTER_COLUMN.get(kind, f"{SHORT_MODEL.get(kind, kind)} after")] = float(shown_confidence(after))
        if research:
            row["paper's name"] = method_name(result.method)
            row["searched on"] = MODEL_LABELS.get(result.model, result.model)
            row["changes"] = len(result.changes)
            row["proven optimal"] = {True: "yes", False: "no (time limit)", None: ""}[result.optimal]
            row["time"] = ms_text(result.seconds)
        rows.append(row)
    return pd.DataFrame(rows)


def comparison_columns(frame: pd.DataFrame) -> dict:
    """Column formats for :func:`comparison_frame` in ``st.dataframe``: confidence bars, wide sentences."""
    config = {
        c: st.column_config.ProgressColumn(
            c,
            min_value=0.0,
            max_value=1.0,
            format="%.2f",
            width="small",
            help="Confidence that the suggested stroke is expert-like, by this model.",
        )
        for c in frame.columns
        if c in AFTER_COLUMN.values() or c.endswith(" after")
    }
    config["suggestion"] = st.column_config.TextColumn(width="large")
    config["method"] = st.column_config.TextColumn(
        width="medium",
        help="What each method does. The paper's name of each:\n\n" + method_help(["nnfb", "rr", "ri", "sv", "ilp"]),
    )
    return config


@overload
def show_table(data: pd.DataFrame, *, on_select: Literal["ignore"] = "ignore", **kwargs: Any) -> DeltaGenerator: ...


@overload
def show_table(
    data: pd.DataFrame, *, on_select: Literal["rerun"] | Callable[..., None], **kwargs: Any
) -> DataframeState: ...


def show_table(
    data: pd.DataFrame, *, on_select: Literal["ignore", "rerun"] | Callable[..., None] = "ignore", **kwargs: Any
) -> DeltaGenerator | DataframeState:
    """``st.dataframe`` as every page shows tables: no index, an empty cell (not "None") for a missing value, and
    shares in whole percents, as the metrics above the tables show them (:func:`whole_percents`). With
    ``on_select``, the rows can be selected and it returns the selection (``.selection.rows``)."""
    kwargs.setdefault("hide_index", True)
    kwargs.setdefault("placeholder", PLACEHOLDER)
    container = kwargs.pop("container", st)
    data = whole_percents(data, kwargs.get("column_config") or {})
    return container.dataframe(data, on_select=on_select, **kwargs)


def whole_percents(data: pd.DataFrame, column_config: Mapping[str, Any]) -> pd.DataFrame:
    """``data`` with the columns ``column_config`` shows as percents rounded to whole percents: Streamlit's
    ``percent`` format shows two decimals ("68.75%", "10.67%") where the page's metrics say "69%"."""
    shares = [
        c
        for c, config in column_config.items()
        if c in data.columns
        and isinstance(config, Mapping)
        and (config.get("type_config") or {}).get("format") == "percent"
        and pd.api.types.is_float_dtype(data[c])
    ]
    if not shares:
        return data
    return data.assign(**{c: data[c].round(2) for c in shares})


def wrapped_table(data: pd.DataFrame, *, container=st) -> object:
    """A small table of sentences whose cells wrap, so nothing is cut on a laptop screen (``st.dataframe`` cuts a
    cell at its column's width): ``st.table``, no index, numbers with two decimals, an empty cell for a missing
    value. Cells are text (never Markdown)."""
    numbers = [c for c in data.columns if pd.api.types.is_float_dtype(data[c])]
    # st.table renders its cells (and headers) as Markdown: every text cell goes through inline_text, so an id
    # such as "![p](http://…)" in a sentence is shown as written, never fetched or linked.
    data = data.rename(columns=lambda c: inline_text(c))
    numbers = [inline_text(c) for c in numbers]
    text = [c for c in data.columns if not pd.api.types.is_numeric_dtype(data[c])]  # ints and bools stay numbers
    data = data.copy()
    for column in text:
        data[column] = [
            PLACEHOLDER if v is None or (isinstance(v, float) and np.isnan(v)) else inline_text(v) for v in data[column]
        ]
    styled = data.style.hide(axis="index").format("{:.2f}", subset=numbers, na_rep=PLACEHOLDER)
    return container.table(styled)


def show_warnings(warnings: Iterable[str]) -> None:
    """Each warning once, as a warning box (e.g. the context's, above the page)."""
    for warning in dict.fromkeys(warnings):
        st.warning(inline_text(warning))  # a warning may quote ids and column names from the data


def literal(text: str) -> str:
    """``text`` with every Markdown character escaped. Not enough on its own for user strings: Streamlit's Markdown
    still turns an escaped ``www.…``, ``http://…``, ``a@b.c`` into a link and ``:material/…:`` into an icon, so
    user strings go through :func:`markdown_safe` (or ``st.text``)."""
    return re.sub(r"([\\`*_{}\[\]()#+\-.!|<>~$:])", r"\\\1", text)


# Characters that, escaped, can only be read literally by Streamlit's Markdown: no "@" (e-mail links), no brackets,
# angle brackets or backticks, and a colon only before a space or at the end (":material/…:", ":smile:" and
# "http://" need a character right after it). "www." is refused separately (a bare-domain link).
_PLAIN = re.compile(r"[\w .,;/()%°·–→+=!?'-]*")
_HARMLESS_COLON = re.compile(r":(?=\s|$)")


def markdown_safe(text: str) -> bool:
    """True when ``text``, passed through :func:`literal`, shows exactly as written in a Markdown element."""
    return bool(_PLAIN.fullmatch(_HARMLESS_COLON.sub("", text))) and "www." not in text.lower()


def markdown_or_none(text: str | None) -> str | None:
    """``text`` escaped for a Markdown label, tooltip or heading when Markdown cannot change it, else ``None``
    (the caller then shows it as plain text, or leaves it out)."""
    return literal(text) if text and markdown_safe(text) else None


_CONTROL = re.compile(r"[\x00-\x08\x0b-\x1f\x7f-\x9f\u061c\u200b-\u200f\u202a-\u202e\u2066-\u2069\ufeff]")
_JOIN = "\u2060"  # WORD JOINER: invisible, and breaks what Markdown would turn into a link or an icon


def inline_text(text: object) -> str:
    """``text`` (our words, a user string, or both) for any Markdown place — a label, a caption, an alert, a
    toast — shown exactly as written: Markdown characters escaped (:func:`literal`); when it is not
    :func:`markdown_safe`, also an invisible word joiner after every ``:`` and before every ``@`` and ``.`` of
    ``www.`` (what Streamlit's Markdown would still make a link, an e-mail link or an icon of); control and
    direction characters shown as escapes (``\\x1b``)."""
    value = _CONTROL.sub(lambda m: ascii(m[0])[1:-1], str(text))
    if markdown_safe(value):
        return literal(value)
    broken = re.sub(r"(?i)(w)(ww\.)", lambda m: f"{m[1]}{_JOIN}{m[2]}", value.replace(":", ":" + _JOIN))
    return literal(broken.replace("@", _JOIN + "@"))


def stroke_name(stroke_ids: Sequence[str], row: int) -> str:
    """How a heading names stroke ``row``: its id (escaped) when Markdown cannot change it, else ``#`` and its
    position in the session (the page then shows the id itself as text)."""
    text = str(stroke_ids[row])
    return literal(text) if markdown_safe(text) else f"\\#{row + 1}"


def plain_caption(text: str, user: Iterable[str], *, container=st) -> None:
    """``text`` as a caption when none of the ``user`` strings in it (ids, names, units from the user's files) can
    be changed by Markdown, else all of it as plain text. Our own words in ``text`` may hold any character."""
    if all(markdown_safe(str(u)) for u in user):
        container.caption(literal(text))
    else:
        container.text(text)
