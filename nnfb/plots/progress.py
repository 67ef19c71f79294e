"""A trainee's progress over sessions: novice share and mean expert probability, and which advice recurs.

Pure functions (no Streamlit, no I/O): :func:`advice_counts` summarises one session's feedback into
(feature, direction) counts, :func:`progress_figure` and :func:`advice_figure` draw Plotly figures. Every
user-supplied text (session names, feature labels) is HTML-escaped before it reaches Plotly.
"""

from __future__ import annotations

from collections import Counter
from collections.abc import Iterable, Mapping, Sequence

import numpy as np
import plotly.graph_objects as go
from plotly.subplots import make_subplots

from nnfb.errors import InputError
from nnfb.plots.style import EXPERT_COLOR, NOVICE_COLOR, safe_text
from nnfb.results import FeedbackResult

Advice = tuple[str, str]  # (feature, "increase" | "decrease")


def advice_counts(results: Iterable[FeedbackResult]) -> Counter[Advice]:
    """How often each (feature, direction) is advised among the results that change something."""
    counts: Counter[Advice] = Counter()
    for result in results:
        for change in result.changes:
            counts[(change.feature, change.direction)] += 1
    return counts


def top_advice(counts: Mapping[Advice, int]) -> tuple[Advice, int] | None:
    """The most frequent advice (ties broken by feature name, then direction, so the answer is stable)."""
    if not counts:
        return None
    advice = min(counts, key=lambda a: (-counts[a], a))
    return advice, int(counts[advice])


def _check_lengths(n: int, **columns: Sequence[object]) -> None:
    for name, values in columns.items():
        if len(values) != n:
            raise InputError(f"{name} has {len(values)} values for {n} sessions; give one per session.")


def progress_figure(
    sessions: Sequence[str],
    novice_share: Sequence[float],
    mean_expert_probability: Sequence[float],
    *,
    strokes: Sequence[int] | None = None,
    title: str = "Progress over sessions",
) -> go.Figure:
    """Two lines over the sessions in time order: share of strokes rated novice and mean expert probability.

    Both are in [0, 1] and share the y axis; the session names label the x axis in the order given.
    """
    n = len(sessions)
    _check_lengths(n, novice_share=novice_share, mean_expert_probability=mean_expert_probability)
    if strokes is not None:
        _check_lengths(n, strokes=strokes)
    names = [safe_text(s) for s in sessions]
    counts = [""] * n if strokes is None else [f"<br>{int(k):,} strokes" for k in strokes]
    fig = go.Figure()
    for values, name, color, shown in (
        (novice_share, "share rated novice", NOVICE_COLOR, "rated novice: %{y:.0%}"),
        (mean_expert_probability, "mean confidence", EXPERT_COLOR, "mean confidence: %{y:.2f}"),
    ):
        fig.add_trace(
            go.Scatter(
                x=names,
                y=list(map(float, values)),
                mode="lines+markers",
                name=name,
                line={"color": color},
                customdata=counts,
                hovertemplate=f"%{{x}}<br>{shown}%{{customdata}}<extra></extra>",
            )
        )
    fig.update_layout(
        title=safe_text(title),
        yaxis={"range": [0, 1.02], "title": "share / confidence", "tickformat": ".0%"},
        xaxis={"title": "session (in time order)", "type": "category"},
        legend={"orientation": "h", "y": -0.25},
        margin={"t": 60, "b": 40},
        hovermode="x unified",
    )
    return fig


def advice_figure(
    sessions: Sequence[str],
    counts: Sequence[Mapping[Advice, int]],
    *,
    novice_strokes: Sequence[int] | None = None,
    labels: Mapping[str, str] | None = None,
    max_advice: int = 8,
    title: str = "Which advice recurs",
) -> go.Figure:
    """A heat map: rows are the most frequent advice overall (feature + direction), columns the sessions.

    Cells show how many strokes got that advice, or — with ``novice_strokes`` — the share of the session's
    novice strokes. ``labels`` maps feature names to readable labels (default: the names).
    """
    n = len(sessions)
    _check_lengths(n, counts=counts)
    if novice_strokes is not None:
        _check_lengths(n, novice_strokes=novice_strokes)
    total: Counter[Advice] = Counter()
    for c in counts:
        total.update(c)
    rows = sorted(total, key=lambda a: (-total[a], a))[:max_advice]
    names = [safe_text(s) for s in sessions]
    fig = make_subplots(rows=1, cols=1)
    if not rows:
        fig.add_annotation(
            text="No advice in these sessions (no stroke rated novice).",
            showarrow=False,
            x=0.5,
            y=0.5,
            xref="paper",
            yref="paper",
        )
        fig.update_layout(title=safe_text(title), xaxis={"visible": False}, yaxis={"visible": False})
        return fig
    labels = labels or {}
    row_names = [safe_text(f"{direction} {labels.get(feature, feature)}") for feature, direction in rows]
    z = np.array([[c.get(a, 0) for c in counts] for a in rows], dtype=float)
    text = [[f"{int(v):,}" for v in row] for row in z]
    if novice_strokes is not None:
        denominators = np.maximum(np.asarray(novice_strokes, dtype=float), 1.0)
        z = z / denominators
        text = [[f"{v:.0%}" for v in row] for row in z]
    fig.add_trace(
        go.Heatmap(
            z=z,
            x=names,
            y=row_names,
            text=text,
            texttemplate="%{text}",
            colorscale="Purples",
            showscale=False,
            hovertemplate="%{y}<br>%{x}: %{text}<extra></extra>",
        )
    )
    fig.update_layout(
        title=safe_text(title),
        xaxis={"title": "session (in time order)", "type": "category"},
        yaxis={"autorange": "reversed"},
        margin={"t": 60, "l": 10},
        height=140 + 36 * len(rows),
    )
    return fig
