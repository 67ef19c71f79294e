"""The research figures and tables as the dashboard shows them: the library's (``nnfb.plots``, ``nnfb.table2``)
with words a reader of the page understands and numbers that can be read — λ ticks at the values swept, times in
milliseconds with two significant digits."""

from __future__ import annotations

import re
from typing import Any

import numpy as np
import pandas as pd
import plotly.graph_objects as go

from nnfb import significant
from ui.config import method_name

_CELL = re.compile(r"^\s*(-?[\d.eE+-]+)\s*±\s*(-?[\d.eE+-]+)\s*$")


def readable_lambda_curve(figure: go.Figure, sweep: pd.DataFrame) -> go.Figure:
    """Figure 3 (:func:`nnfb.plots.evaluation.lambda_curve`) with a tick at every λ swept (λ = 0 at the place the
    library draws it, a tenth of the smallest positive λ) instead of a log axis' "2 5 2 5", and plain axis words."""
    lam = np.sort(sweep["lam"].to_numpy(dtype=float))
    positive = lam[lam > 0]
    zero_at = positive.min() / 10 if positive.size else 1e-3
    ticks = [float(v) if v > 0 else float(zero_at) for v in lam]
    figure.update_xaxes(
        tickmode="array",
        tickvals=ticks,
        ticktext=[f"{v:g}" for v in lam],
        minor={"showgrid": False},
        title="λ — preference for small changes (log scale; 0 drawn at the left)",
        tickangle=0,
    )
    figure.update_layout(yaxis2={"title": "mean confidence after"})
    for trace in figure.data:
        if trace.name == "mean H(x_f)":
            trace.name = "mean confidence after"
        elif trace.name == "changed features":
            trace.name = "metrics changed"
    return figure


def readable_figure4(figure: go.Figure) -> go.Figure:
    """Figure 4 with its axis in words (the share of suggested strokes the evaluation classifiers call expert) and
    its methods by the names the page's form gives them (``NNFB · mastoidectomy``, not ``nnfb · mastoidectomy``)."""
    figure.update_layout(yaxis={"title": "share of suggested strokes the classifiers call expert"})
    for trace in figure.data:
        method, dot, rest = (trace.name or "").partition(" · ")
        if dot:
            trace.name = f"{method_name(method)} · {rest}"
            if trace.hovertemplate:
                trace.hovertemplate = trace.hovertemplate.replace(f"{method} · ", f"{method_name(method)} · ", 1)
    return figure


def means_only(table: pd.DataFrame) -> pd.DataFrame:
    """A table of ``"mean ± std"`` cells (:func:`nnfb.table1`) as the means alone: over one held-out novice the
    std is 0 by construction, and "0.87 ± 0.00" would read as a measured spread of none."""
    return table.map(lambda cell: str(cell).split(" ± ")[0])


def readable_methods(table: pd.DataFrame) -> pd.DataFrame:
    """A research table (:func:`nnfb.table1`, :func:`nnfb.table2`, ...) with its methods by their short names
    (``NNFB``, ``RR``), as the page's form and figure name them, instead of the library's ids (``nnfb``, ``rr``)."""
    if "method" not in (table.index.names or ()):
        return table
    if isinstance(table.index, pd.MultiIndex):
        return table.rename(index=method_name, level="method")
    return table.rename(index=method_name)


def ms_table(table: pd.DataFrame) -> pd.DataFrame:
    """A table of ``"mean ± std"`` seconds (:func:`nnfb.table2` with many digits) in milliseconds with two
    significant digits: ``0.000123 ± 0.00004`` → ``0.12 ± 0.04 ms``."""

    def cell(text: object) -> str:
        found = _CELL.match(str(text))
        if not found:
            return str(text)
        mean, std = (float(v) * 1000.0 for v in found.groups())
        return f"{significant(mean)} ± {significant(std)} ms"

    return table.map(cell)


def readable_progress(figure: go.Figure) -> go.Figure:
    """The progress figure (:func:`nnfb.plots.progress.progress_figure`) saying what its confidence is of."""
    for trace in figure.data:
        if trace.name == "mean confidence":
            trace.name = "mean confidence (expert-like)"
    figure.update_layout(yaxis={"title": "share / confidence"})
    return figure


# The library's figure words an educator does not need, and the dashboard's for them.
PLAIN_WORDS = (
    ("mean expert probability", "mean confidence"),
    ("expert probability", "confidence"),
    ("Expert probability", "Confidence"),
    ("mean H(x_f)", "mean confidence after"),
    ("H(x_f) ≥ 0.5", "made expert-like"),
    ("H(x_f)", "confidence after"),
    ("λ (L1 weight)", "λ — preference for small changes"),
)


def _plain(text: object) -> object:
    if not isinstance(text, str):
        return text
    for old, new in PLAIN_WORDS:
        text = text.replace(old, new)
    return text


def plain_figure(figure: go.Figure) -> go.Figure:
    """``figure`` with the library's research words (expert probability, H(x_f), L1 weight) replaced by the
    dashboard's (confidence, preference for small changes) in titles, axis titles, legends, hovers and notes."""

    def trace(t: Any) -> None:
        for attribute in ("name", "hovertemplate", "hovertext", "text"):
            value = getattr(t, attribute, None)
            if isinstance(value, str):
                setattr(t, attribute, _plain(value))
            elif isinstance(value, (list, tuple)) and value and isinstance(value[0], str):
                setattr(t, attribute, [_plain(v) for v in value])

    figure.for_each_trace(trace)
    figure.for_each_xaxis(lambda axis: axis.update(title_text=_plain(axis.title.text)) if axis.title.text else None)
    figure.for_each_yaxis(lambda axis: axis.update(title_text=_plain(axis.title.text)) if axis.title.text else None)
    if figure.layout.title.text:
        figure.update_layout(title_text=_plain(figure.layout.title.text))
    for annotation in figure.layout.annotations or ():
        annotation.text = _plain(annotation.text)
    return figure


def show_figure(figure: go.Figure, key: str, container: Any = None, **kwargs: Any) -> None:
    """``st.plotly_chart`` of a library figure in the dashboard's words (:func:`plain_figure`)."""
    import streamlit as st

    (container or st).plotly_chart(plain_figure(figure), key=key, **kwargs)
