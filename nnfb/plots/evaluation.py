"""The evaluation figures as pure functions: the paper's Figure 3 (the λ curve) and Figure 4 (effectiveness vs time),
and the advice curve (what the dashboard's λ does to the suggestions).

Inputs are the frames :mod:`nnfb.evaluation` builds (:func:`~nnfb.evaluation.lambda_sweep`,
:func:`~nnfb.evaluation.advice_curve`, :func:`~nnfb.evaluation.effectiveness_summary`); outputs are ``plotly.graph_objects.Figure`` objects that the
dashboard shows and the HTML report embeds. Nothing here trains, searches or reads files.
"""

from __future__ import annotations

import html
from typing import Any

import numpy as np
import pandas as pd
import plotly.graph_objects as go

from nnfb.errors import InputError
from nnfb.results import NOVICE_THRESHOLD
from nnfb.text import names_text

Line = tuple[Any, str, dict[str, str]]  # (values, name, line style) of one trace

# One colour per method (stable across figures and pages); unknown methods cycle through the rest.
METHOD_COLOURS = {
    "rr": "#9e9e9e",
    "ri": "#ff9800",
    "sv": "#4caf50",
    "ilp": "#2196f3",
    "nnfb": "#e91e63",
    "exhaustive": "#6d4c41",
}
_EXTRA_COLOURS = ("#9c27b0", "#00bcd4", "#795548", "#607d8b", "#cddc39")
# Two data sets side by side (the paper's D1 and D2): the second is drawn lighter.
_DATASET_OPACITY = (1.0, 0.55, 0.35)
_BOX_WIDTH = 0.16  # in decades of seconds


def _check_columns(frame: pd.DataFrame, columns: tuple[str, ...], what: str) -> None:
    missing = [c for c in columns if c not in frame.columns]
    if missing:
        raise InputError(f"{what} needs columns {names_text(columns)}; {names_text(missing)} missing.")


def _two_axis_lines(x: Any, left: Line, right: Line, hover: list[str]) -> go.Figure:
    """A figure of two lines over ``x``, ``left`` on the y axis and ``right`` on y2, both with the ``hover`` texts;
    each line is (values, name, line style)."""
    figure = go.Figure()
    for (y, name, line), axis in ((left, "y"), (right, "y2")):
        figure.add_trace(
            go.Scatter(
                x=x, y=y, name=name, mode="lines+markers", yaxis=axis, line=line, hovertext=hover, hoverinfo="text"
            )
        )
    return figure


def method_colour(method: str, index: int = 0) -> str:
    return METHOD_COLOURS.get(method, _EXTRA_COLOURS[index % len(_EXTRA_COLOURS)])


def lambda_curve(sweep_frame: pd.DataFrame) -> go.Figure:
    """Figure 3: λ (log x-axis) against the mean number of changed features (left) and mean H(x_f) (right).

    ``sweep_frame`` is :func:`nnfb.evaluation.lambda_sweep`'s output (columns ``lam``, ``mean_changes``,
    ``mean_p_after``; ``share_expert`` is shown in the hover). λ = 0 cannot sit on a log axis: it is drawn at a
    tenth of the smallest positive λ and labelled "λ = 0" in the hover.
    """
    _check_columns(sweep_frame, ("lam", "mean_changes", "mean_p_after"), "lambda_curve")
    frame = sweep_frame.sort_values("lam")
    lam = frame["lam"].to_numpy(dtype=float)
    positive = lam[lam > 0]
    zero_at = positive.min() / 10 if positive.size else 1e-3
    x = np.where(lam > 0, lam, zero_at)
    labels = [f"λ = {v:g}" for v in lam]
    share = frame["share_expert"].to_numpy(dtype=float) if "share_expert" in frame else np.full(len(frame), np.nan)
    hover = [
        f"{label}<br>changed features: {c:.2f}<br>mean H(x_f): {p:.3f}<br>H(x_f) ≥ {NOVICE_THRESHOLD:g}: {s:.0%}"
        for label, c, p, s in zip(labels, frame["mean_changes"], frame["mean_p_after"], share, strict=True)
    ]
    figure = _two_axis_lines(
        x,
        (frame["mean_changes"], "changed features", {"color": "#3f51b5"}),
        (frame["mean_p_after"], "mean H(x_f)", {"color": "#e91e63", "dash": "dash"}),
        hover,
    )
    figure.update_layout(
        title="NNFB: λ against sparsity and confidence (C = all features)",
        xaxis={"title": "λ (L1 weight)", "type": "log"},
        yaxis={"title": "mean number of changed features", "rangemode": "tozero"},
        yaxis2={"title": "mean H(x_f)", "overlaying": "y", "side": "right", "range": [0, 1.02]},
        legend={"orientation": "h", "y": -0.2},
        margin={"t": 50, "r": 60},
    )
    return figure


def advice_curve_figure(curve: pd.DataFrame, current: float | None = None) -> go.Figure:
    """What the preference for small changes (λ) does to the advice, in plain words: per λ of the grid, how far
    the suggestion moves a metric (median, in experts' spreads; left axis) and the share of suggestions that
    make the stroke expert-like (right axis, %). ``curve`` is :func:`nnfb.evaluation.advice_curve`'s output; λ
    sits on an evenly spaced axis of the grid's own values (0 included), and ``current`` (the slider's λ) is
    marked when it is on the grid.
    """
    _check_columns(curve, ("lam", "median_change_iqr", "share_reached"), "advice_curve_figure")
    frame = curve.sort_values("lam")
    ticks = [f"{v:g}" for v in frame["lam"]]
    size = frame["median_change_iqr"].to_numpy(dtype=float)
    share = 100.0 * frame["share_reached"].to_numpy(dtype=float)
    mean_p = frame["mean_p_after"].to_numpy(dtype=float) if "mean_p_after" in frame else np.full(len(frame), np.nan)
    strokes = int(frame["n_strokes"].max()) if "n_strokes" in frame and len(frame) else 0
    hover = [
        f"λ = {t}<br>median change: {s:.2f} experts' spreads<br>made expert-like: {r:.0f} %"
        f"<br>mean confidence after: {p:.2f}"
        for t, s, r, p in zip(ticks, size, share, mean_p, strict=True)
    ]
    figure = _two_axis_lines(
        ticks,
        (size, "how far the suggestion moves a metric", {"color": "#3f51b5"}),
        (share, "suggestions that make the stroke expert-like", {"color": "#1b7837", "dash": "dash"}),
        hover,
    )
    if current is not None and f"{current:g}" in ticks:
        figure.add_vline(
            x=ticks.index(f"{current:g}"),
            line_dash="dot",
            line_color="#616161",
            annotation_text="λ in the sidebar",
            annotation_position="top",
        )
    on = f" on {strokes} novice stroke{'s' if strokes != 1 else ''}" if strokes else ""
    figure.update_layout(
        title=f"What the preference for small changes does{on}",
        xaxis={"title": "preference for small changes (λ)", "type": "category"},
        yaxis={"title": "median change (experts' spreads)", "rangemode": "tozero"},
        # Fixed ticks: an overlaying axis otherwise gets ticks synchronised to the left one's (62.4, 78.1 … %).
        yaxis2={
            "title": "made expert-like (%)",
            "overlaying": "y",
            "side": "right",
            "range": [0, 102],
            "tickmode": "array",
            "tickvals": [0, 25, 50, 75, 100],
            "showgrid": False,
        },
        legend={"orientation": "h", "y": -0.25},
        margin={"t": 60, "r": 70},
        height=420,
    )
    return figure


def effectiveness_vs_time(summary: pd.DataFrame, time_column: str = "seconds") -> go.Figure:
    """Figure 4: per method and data set, a box of effectiveness over the classifiers at its time per feedback.

    ``summary`` is :func:`nnfb.evaluation.effectiveness_summary`'s output (one row per data set, method and
    classifier: ``effectiveness`` and the times ``seconds`` — per stroke within a batch — and ``latency`` — one
    stroke searched alone); ``time_column`` picks which time is the x-axis. The x-axis is logarithmic; the paper's
    1 s real-time limit is drawn as a dotted line.
    """
    _check_columns(summary, ("dataset", "method", "classifier", "effectiveness", time_column), "effectiveness_vs_time")
    figure = go.Figure()
    datasets = list(dict.fromkeys(summary["dataset"]))
    methods = list(dict.fromkeys(summary["method"]))
    positive = summary.loc[summary[time_column] > 0, time_column]
    floor = float(positive.min()) / 2 if len(positive) else 1e-6
    # Boxes are drawn at log10(seconds) on a linear axis labelled in seconds: plotly sizes a box on a real log axis
    # in linear units, which makes boxes at 1 ms invisible next to boxes at 1 s.
    positions = []
    for d, dataset in enumerate(datasets):
        for m, method in enumerate(methods):
            rows = summary[(summary["dataset"] == dataset) & (summary["method"] == method)]
            if rows.empty:
                continue
            seconds = max(float(rows[time_column].mean()), floor)  # a zero time cannot sit on a log axis
            position = float(np.log10(seconds))
            positions.append(position)
            name = f"{html.escape(str(method))} · {html.escape(str(dataset))}"
            figure.add_trace(
                go.Box(
                    x=[position] * len(rows),
                    y=rows["effectiveness"],
                    name=name,
                    legendgroup=str(method),
                    marker={"color": method_colour(str(method), m)},
                    opacity=_DATASET_OPACITY[min(d, len(_DATASET_OPACITY) - 1)],
                    boxpoints="all",
                    jitter=0.3,
                    pointpos=0,
                    width=_BOX_WIDTH,
                    text=[html.escape(str(c)) for c in rows["classifier"]],
                    hovertemplate=f"{name}<br>%{{text}}: %{{y:.2f}}<br>{seconds:.3g} s per feedback<extra></extra>",
                )
            )
    positions.append(0.0)  # the real-time limit is always on the axis
    low, high = int(np.floor(min(positions) - 0.3)), int(np.ceil(max(positions) + 0.3))
    ticks = list(range(low, high + 1))
    figure.add_vline(x=0.0, line_dash="dot", line_color="#616161", annotation_text="real-time limit (1 s)")
    figure.update_layout(
        title="Effectiveness over the six evaluation classifiers against time-cost",
        xaxis={
            "title": "seconds per feedback (log scale)",
            "tickvals": ticks,
            "ticktext": [f"{10.0**t:g}" for t in ticks],
            "range": [low, high],
            "zeroline": False,
        },
        yaxis={"title": "effectiveness (share of x_f labelled expert)", "range": [0, 1.02]},
        boxmode="overlay",
        margin={"t": 50},
    )
    return figure
