"""Small helpers the pages share: column titles with units, the display frames (strokes, methods side by side),
the second opinion, and the few Streamlit pieces several pages draw (column formats, warnings, literal text).

The frames are plain pandas, so they are tested without a running app; only :func:`comparison_columns`,
:func:`show_warnings` and :func:`literal` touch Streamlit.
"""

from __future__ import annotations

import re
from collections.abc import Iterable, Sequence

import numpy as np
import pandas as pd
import streamlit as st

from nnfb import NOVICE_THRESHOLD, FeatureSpec, FeedbackResult, ModelBundle, StrokeTable, format_value
from ui.config import MODEL_LABELS, method_name
from ui.context import AppContext

SHORT_MODEL = {"nn": "NN", "forest": "forest"}


def column_title(spec: FeatureSpec) -> str:
    """``drill force (N)``: the feature's plain name with its unit, for table headers and inputs."""
    return f"{spec.label} ({spec.unit})" if spec.unit else spec.label


def format_feature(bundle: ModelBundle, feature: str, value: float) -> str:
    """A value with the precision its range calls for, and its unit: ``0.48 N``."""
    j = bundle.feature_names.index(feature)
    unit = bundle.schema[feature].unit
    text = format_value(float(value), float(bundle.scaler.span[j]))
    return f"{text} {unit}".strip()


def strokes_frame(
    session: StrokeTable, bundle: ModelBundle, p_expert: np.ndarray, rows: Sequence[int] | np.ndarray
) -> pd.DataFrame:
    """The strokes of ``rows`` for display: ids, the model's rating, and every metric in original units."""
    rows = np.asarray(rows, dtype=int)
    frame = session.frame.iloc[rows]
    out = pd.DataFrame(index=pd.RangeIndex(len(rows)))
    out["stroke"] = [session.stroke_ids()[r] for r in rows]
    for column in ("participant", "session"):
        if column in frame.columns:
            out[column] = frame[column].to_numpy()
    if "time" in frame.columns:
        out["time (s)"] = frame["time"].to_numpy()
    if "label" in frame.columns:
        out["label (given)"] = frame["label"].to_numpy()
    out["expert probability"] = p_expert[rows]
    out["rated"] = np.where(p_expert[rows] < NOVICE_THRESHOLD, "novice", "expert-like")
    for spec in bundle.schema.features:
        out[column_title(spec)] = frame[spec.name].to_numpy()
    return out


def other_model_probability(bundle: ModelBundle, targets: np.ndarray, kind: str) -> np.ndarray:
    """How model ``kind`` rates target strokes given in original units (the second opinion)."""
    targets = np.atleast_2d(np.asarray(targets, dtype=float))
    return bundle.model(kind).expert_probability(bundle.scale(targets))


def comparison_frame(ctx: AppContext, results: Sequence[FeedbackResult]) -> pd.DataFrame:
    """One row per method for one stroke: the suggestion, the expert probability after it by *both* models (the
    method's own model, and the other one as a second opinion), and the time it took. Each result's ``target``
    (original units) is rated by every model of the bundle, so all methods are compared on the same footing."""
    rows = []
    for result in results:
        row = {
            "method": method_name(result.method),
            "suggestion": result.message,
            "searched on": MODEL_LABELS.get(result.model, result.model),
            "changes": len(result.changes),
        }
        for kind in ctx.bundle.models:
            after = (
                result.p_expert_after
                if kind == result.model
                else other_model_probability(ctx.bundle, np.asarray(result.target), kind)[0]
            )
            row[f"{SHORT_MODEL.get(kind, kind)} after"] = float(after)
        row["proven optimal"] = {True: "yes", False: "no (time limit)", None: ""}[result.optimal]
        row["time (ms)"] = result.seconds * 1000.0
        rows.append(row)
    return pd.DataFrame(rows)


def comparison_columns(frame: pd.DataFrame) -> dict:
    """Column formats for :func:`comparison_frame` in ``st.dataframe``: probability bars, wide sentences, ms."""
    config = {
        c: st.column_config.ProgressColumn(c, min_value=0.0, max_value=1.0, format="%.2f")
        for c in frame.columns
        if c.endswith(" after")
    }
    config["suggestion"] = st.column_config.TextColumn(width="large")
    config["time (ms)"] = st.column_config.NumberColumn(format="%.1f")
    return config


def show_warnings(warnings: Iterable[str]) -> None:
    """Each warning once, as a warning box (e.g. the context's, above the page)."""
    for warning in dict.fromkeys(warnings):
        st.warning(warning)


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
