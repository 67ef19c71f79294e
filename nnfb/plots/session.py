"""Figures of one session: the expert-probability timeline, the session's features against expert ranges, and one
stroke against the expert and novice distributions of the training data.

Pure functions from arrays to ``plotly.graph_objects.Figure``: no Streamlit, no I/O. The dashboard and the HTML
report both call them, so a chart looks the same in both places.

Every user-supplied string (stroke ids, feature names, units) is HTML-escaped before it reaches Plotly, because
Plotly renders a subset of HTML tags in titles, labels and hover text; an escaped ``<script>`` is shown as text.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
import plotly.graph_objects as go

from nnfb.errors import InputError
from nnfb.plots.density import half_violin
from nnfb.plots.style import (
    BAND_COLOR,
    EXPERT_COLOR,
    NOVICE_COLOR,
    SESSION_COLOR,
    TARGET_COLOR,
    feature_title,
    panel_grid,
    panel_positions,
    safe_text,
)
from nnfb.schema import Schema


def probability_timeline(
    p_expert: Sequence[float] | np.ndarray,
    *,
    stroke_ids: Sequence[object],
    times: Sequence[float] | np.ndarray | None = None,
    novice: Sequence[bool] | np.ndarray | None = None,
    threshold: float | None = None,
    title: str | None = None,
) -> go.Figure:
    """The expert probability of every stroke over the session, novice strokes flagged.

    x is ``times`` (seconds) when given, else the stroke's position (1, 2, ...). ``novice`` defaults to
    ``p_expert < threshold``. Traces: a thin line through all strokes ("session"), markers for expert-like strokes
    ("expert-like") and red crosses for novice strokes ("novice"); a dashed line marks the threshold. Hover shows
    the stroke id and its probability.
    """
    if threshold is None:  # the one threshold (nnfb.results imports pandas: only when it is needed)
        from nnfb.results import NOVICE_THRESHOLD

        threshold = NOVICE_THRESHOLD
    p = np.asarray(p_expert, dtype=float).reshape(-1)
    ids = [safe_text(s) for s in stroke_ids]
    if len(ids) != p.size:
        raise InputError(f"probability_timeline: {p.size} probabilities but {len(ids)} stroke ids; give one id each.")
    if times is None:
        x = np.arange(1, p.size + 1, dtype=float)
        x_title = "stroke (order in the session)"
    else:
        x = np.asarray(times, dtype=float).reshape(-1)
        if x.size != p.size:
            raise InputError(f"probability_timeline: {p.size} probabilities but {x.size} times; give one time each.")
        x_title = "time (s)"
    flags = p < threshold if novice is None else np.asarray(novice, dtype=bool).reshape(-1)
    if flags.size != p.size:
        raise InputError(f"probability_timeline: {p.size} probabilities but {flags.size} novice flags.")
    order = np.argsort(x, kind="stable")
    ids_array = np.asarray(ids, dtype=object)
    hover = "stroke %{customdata}<br>" + ("t = %{x:.2f} s" if times is not None else "#%{x:.0f}")
    hover += "<br>confidence %{y:.2f}<extra></extra>"
    fig = go.Figure()
    fig.add_trace(
        go.Scatter(
            x=x[order],
            y=p[order],
            mode="lines",
            name="session",
            line={"color": "#9e9e9e", "width": 1},
            hoverinfo="skip",
            showlegend=False,
        )
    )
    for label, mask, marker in (
        ("expert-like", ~flags, {"color": EXPERT_COLOR, "size": 7, "symbol": "circle"}),
        ("novice", flags, {"color": NOVICE_COLOR, "size": 9, "symbol": "x"}),
    ):
        fig.add_trace(
            go.Scatter(
                x=x[mask],
                y=p[mask],
                mode="markers",
                name=label,
                marker=marker,
                customdata=ids_array[mask],
                hovertemplate=hover,
            )
        )
    fig.add_hline(
        y=threshold,
        line_dash="dash",
        line_color="#555555",
        annotation_text=f"expert threshold {threshold:g}",
        annotation_position="top left",
    )
    n_novice = int(flags.sum())
    default_title = f"Confidence that each stroke is expert-like ({n_novice} of {p.size} novice)"
    fig.update_layout(
        title=safe_text(title) if title is not None else default_title,
        xaxis_title=x_title,
        yaxis={"title": "confidence", "range": [-0.03, 1.03]},
        legend={"orientation": "h", "yanchor": "bottom", "y": 1.0, "xanchor": "right", "x": 1.0},
        margin={"l": 60, "r": 20, "t": 70, "b": 50},
        height=360,
        template="plotly_white",
    )
    return fig


def feature_ranges(
    session_X: np.ndarray,
    training_X: np.ndarray,
    training_labels: np.ndarray,
    schema: Schema,
    *,
    stroke_ids: Sequence[object] | None = None,
    band: tuple[Sequence[float], Sequence[float]] | None = None,
    band_label: str | Sequence[str] = "experts' range",
) -> go.Figure:
    """One panel per feature: the session's values (box with every point) against the advice range (shaded band)
    and the expert median of the training data, on the feature's own axis (titled with its unit).

    ``band`` = (lower, upper) per feature in original units: the range suggestions were kept in (the run's
    applied advice range — the one range shown everywhere); by default the experts' 5th–95th percentile of the
    training data. ``band_label`` names it in the legend: one name, or one per feature (e.g. "experts' range" for
    most and "allowed range" where the educator set it; each name is listed once).

    ``training_labels`` uses 1 = expert, 0 = novice. Works for any number of features (3 panels per row).
    Per panel traces: the band (filled, named ``band_label``), "expert median" (dashed line), "session" (box).
    """
    specs = schema.features
    session_X = _matrix(session_X, len(specs), "session_X")
    training_X = _matrix(training_X, len(specs), "training_X")
    expert = _expert_rows(training_X, training_labels)
    bands = _bands(band, training_X, expert, len(specs))
    labels = _band_labels(band_label, len(specs))
    ids = None if stroke_ids is None else np.asarray([safe_text(s) for s in stroke_ids], dtype=object)
    if ids is not None and ids.size != session_X.shape[0]:
        raise InputError(f"feature_ranges: {session_X.shape[0]} session strokes but {ids.size} stroke ids.")
    fig, positions = panel_grid([feature_title(s) for s in specs], row_height=250)
    for j, (row, col) in enumerate(positions):
        first = j == 0
        if bands is not None:
            _add_band(fig, bands[0][j], bands[1][j], labels[j], 0.45, row, col)
        if expert.any():
            median = float(np.median(training_X[expert, j]))
            fig.add_trace(
                go.Scatter(
                    x=[-0.45, 0.45],
                    y=[median, median],
                    mode="lines",
                    name="expert median",
                    line={"color": EXPERT_COLOR, "dash": "dash", "width": 2},
                    legendgroup="median",
                    showlegend=first,
                    hovertemplate=f"expert median: {median:.4g}<extra></extra>",
                ),
                row=row,
                col=col,
            )
        fig.add_trace(
            go.Box(
                y=session_X[:, j],
                x=np.zeros(session_X.shape[0]),
                name="session",
                legendgroup="session",
                showlegend=first,
                boxpoints="all",
                jitter=0.5,
                pointpos=0,
                width=0.5,
                marker={"color": SESSION_COLOR, "size": 4, "opacity": 0.7},
                line={"color": SESSION_COLOR},
                fillcolor="rgba(44, 127, 184, 0.15)",
                customdata=ids,
                hovertemplate=(
                    "stroke %{customdata}: %{y:.4g}<extra></extra>" if ids is not None else "%{y:.4g}<extra></extra>"
                ),
            ),
            row=row,
            col=col,
        )
        fig.update_xaxes(range=[-0.6, 0.6], showticklabels=False, showgrid=False, zeroline=False, row=row, col=col)
    fig.update_layout(title="This session's strokes against the experts, metric by metric", boxmode="overlay")
    return fig


def stroke_profile(
    values: Sequence[float] | np.ndarray,
    training_X: np.ndarray,
    training_labels: np.ndarray,
    schema: Schema,
    target: Sequence[float] | np.ndarray | None = None,
    *,
    band: tuple[Sequence[float], Sequence[float]] | None = None,
    band_label: str | Sequence[str] = "experts' range",
    background: go.Figure | None = None,
) -> go.Figure:
    """One stroke against the expert and novice distributions, one panel per feature on its own axis.

    Each panel has a split violin (expert on the right, novice on the left) of the training data, the stroke's
    value (diamond, "this stroke") and, where ``target`` differs from it, the suggested value (star, "suggested")
    joined to the stroke's value by an arrow-like line. Behind the violins, ``band`` = (lower, upper) per feature
    (original units) is shaded: the range the suggestion was kept in, named by ``band_label`` as in
    :func:`feature_ranges` (no band when ``None``). The violins' outlines are estimated here from every training stroke
    (:mod:`nnfb.plots.density`), so the figure stays small for large training tables and the browser draws it fast.

    ``background``: :func:`profile_background` of the same training data, schema and band, built once by a caller
    that draws many strokes (the dashboard, at every λ step); it is copied, never changed. Without it, it is built.
    """
    specs = schema.features
    m = len(specs)
    stroke = np.asarray(values, dtype=float).reshape(-1)
    if stroke.size != m:
        raise InputError(f"stroke_profile: the stroke has {stroke.size} values but the schema {m} features.")
    goal = None if target is None else np.asarray(target, dtype=float).reshape(-1)
    if goal is not None and goal.size != m:
        raise InputError(f"stroke_profile: the target has {goal.size} values but the schema {m} features.")
    if background is None:
        fig = profile_background(training_X, training_labels, schema, band=band, band_label=band_label)
    else:
        fig = go.Figure(background)
    for j, (row, col) in enumerate(panel_positions(m)):
        unit = f" {safe_text(specs[j].unit)}" if specs[j].unit else ""
        fig.add_trace(
            go.Scatter(
                x=[0],
                y=[stroke[j]],
                mode="markers",
                name="this stroke",
                legendgroup="stroke",
                showlegend=j == 0,
                marker={
                    "symbol": "diamond",
                    "size": 12,
                    "color": SESSION_COLOR,
                    "line": {"color": "white", "width": 1},
                },
                hovertemplate=f"this stroke: %{{y:.4g}}{unit}<extra></extra>",
            ),
            row=row,
            col=col,
        )
        if goal is not None and not math.isclose(goal[j], stroke[j], rel_tol=1e-9, abs_tol=1e-12):
            fig.add_trace(
                go.Scatter(
                    x=[0, 0],
                    y=[stroke[j], goal[j]],
                    mode="lines+markers",
                    name="suggested",
                    legendgroup="target",
                    showlegend=not any(t.name == "suggested" for t in fig.data),
                    line={"color": TARGET_COLOR, "width": 2, "dash": "dot"},
                    marker={"symbol": "star", "size": [0, 15], "color": TARGET_COLOR},
                    hovertemplate=f"suggested: %{{y:.4g}}{unit}<extra></extra>",
                ),
                row=row,
                col=col,
            )
    return fig


def profile_background(
    training_X: np.ndarray,
    training_labels: np.ndarray,
    schema: Schema,
    *,
    band: tuple[Sequence[float], Sequence[float]] | None = None,
    band_label: str | Sequence[str] = "experts' range",
) -> go.Figure:
    """What :func:`stroke_profile` draws whatever the stroke: the panels, the bands and the violins."""
    specs = schema.features
    m = len(specs)
    training_X = _matrix(training_X, m, "training_X")
    expert = _expert_rows(training_X, training_labels)
    classes = {"expert": expert, "novice": ~expert}
    bands = None if band is None else _bands(band, training_X, expert, m)
    labels = _band_labels(band_label, m)
    fig, positions = panel_grid([feature_title(s) for s in specs], row_height=250)
    for j, (row, col) in enumerate(positions):
        if bands is not None:
            _add_band(fig, bands[0][j], bands[1][j], labels[j], 0.5, row, col)
        for label, side, color in (("expert", 1, EXPERT_COLOR), ("novice", -1, NOVICE_COLOR)):
            x, y = half_violin(training_X[classes[label], j], side, half_width=0.45)
            if not x:
                continue
            fig.add_trace(
                go.Scatter(
                    x=x,
                    y=y,
                    mode="lines",
                    fill="toself",
                    name=f"{label} strokes",
                    line={"color": color, "width": 1},
                    fillcolor=_translucent(color, 0.35),
                    legendgroup=label,
                    showlegend=j == 0,
                    hoverinfo="skip",
                ),
                row=row,
                col=col,
            )
        fig.update_xaxes(range=[-0.6, 0.6], showticklabels=False, showgrid=False, zeroline=False, row=row, col=col)
    fig.update_layout(title="This stroke against expert and novice strokes (training data)")
    return fig


def _band_labels(band_label: str | Sequence[str], m: int) -> list[str]:
    labels = [band_label] * m if isinstance(band_label, str) else list(band_label)
    if len(labels) != m:
        raise InputError(f"The band has {len(labels)} labels but the schema {m} features; give one, or one each.")
    return [safe_text(label) for label in labels]


def _add_band(fig: go.Figure, lo: float, hi: float, label: str, half_width: float, row: int, col: int) -> None:
    """A shaded (lo, hi) band across a panel; each label is listed once in the legend."""
    group = f"band: {label}"
    listed = any(getattr(t, "legendgroup", None) == group and t.showlegend for t in fig.data)
    w = half_width
    fig.add_trace(
        go.Scatter(
            x=[-w, w, w, -w, -w],
            y=[lo, lo, hi, hi, lo],
            fill="toself",
            mode="lines",
            # A range of one value (every expert records the same setting) has no area: drawn as a thick line.
            line={"width": 0} if hi > lo else {"width": 5, "color": BAND_COLOR},
            fillcolor=BAND_COLOR,
            name=label,
            legendgroup=group,
            showlegend=not listed,
            hovertemplate=f"{label}: {lo:.4g} – {hi:.4g}<extra></extra>",
        ),
        row=row,
        col=col,
    )


def _bands(band, training_X: np.ndarray, expert: np.ndarray, m: int) -> tuple[np.ndarray, np.ndarray] | None:
    """The (lower, upper) band per feature: the one given, else the experts' default advice range."""
    if band is not None:
        lower, upper = (np.asarray(side, dtype=float).reshape(-1) for side in band)
        if lower.size != m or upper.size != m:
            raise InputError(
                f"The band has {lower.size}/{upper.size} values but the schema {m} features; give one each."
            )
        return lower, upper
    if not expert.any():
        return None
    from nnfb.ranges import DEFAULT_EXPERT_QUANTILE

    q = DEFAULT_EXPERT_QUANTILE
    return np.quantile(training_X[expert], q, axis=0), np.quantile(training_X[expert], 1 - q, axis=0)


def _matrix(X: np.ndarray, m: int, name: str) -> np.ndarray:
    array = np.asarray(X, dtype=float)
    if array.ndim == 1 and m == 1:
        array = array.reshape(-1, 1)
    if array.ndim != 2 or array.shape[1] != m:
        raise InputError(f"{name} has shape {array.shape}, but the schema has {m} features; pass (n, {m}).")
    return array


def _expert_rows(training_X: np.ndarray, training_labels: np.ndarray) -> np.ndarray:
    labels = np.asarray(training_labels).reshape(-1)
    if labels.size != training_X.shape[0]:
        raise InputError(f"training_labels has {labels.size} entries but training_X {training_X.shape[0]} rows.")
    return labels == 1


def _translucent(color: str, alpha: float) -> str:
    """``#rrggbb`` as ``rgba(r, g, b, alpha)`` (a fill that lets the band and the other class show through)."""
    r, g, b = (int(color[i : i + 2], 16) for i in (1, 3, 5))
    return f"rgba({r}, {g}, {b}, {alpha})"
