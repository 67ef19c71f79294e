"""The drill trajectory of a raw log, its strokes coloured by how expert-like the model finds them.

:func:`trajectory_figure` draws the tip's path seen from above the drilling plane (the plane in which the path
spreads most, found by principal components; a drill works a cavity, so this view shows the strokes side by side
with little overlap): the path between strokes thin and grey, every stroke a thick line coloured from red (novice,
expert probability 0) through yellow (the novice threshold) to green (expert, 1), a small dot where it starts, and
a hover label with its id, expert probability and rating. The colour bar marks the threshold. Axes are in mm and
drawn to the same scale, so shapes and lengths are true.

User strings (stroke ids, the title) are HTML-escaped: Plotly renders some tags in hover text and titles.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import plotly.graph_objects as go
from plotly.colors import sample_colorscale

from nnfb.plots.style import safe_text
from nnfb.results import NOVICE_THRESHOLD

# Red (novice) → yellow (at the threshold) → green (expert); the middle stop is moved to the threshold.
_COLOURS = ("#c0392b", "#f1c40f", "#27ae60")
IDLE_COLOUR = "#b8bcc2"
MAX_IDLE_POINTS = 20_000  # the grey path between strokes is thinned to about this many points


def colourscale(threshold: float = NOVICE_THRESHOLD) -> list[list]:
    """The figure's colour scale over expert probability 0–1, yellow at ``threshold``."""
    return [[0.0, _COLOURS[0]], [float(threshold), _COLOURS[1]], [1.0, _COLOURS[2]]]


def drilling_plane(position: np.ndarray) -> np.ndarray:
    """Coordinates (n, 2) of ``position`` (n, 3) in the plane of its two largest principal components, centred.

    The sign of each axis is fixed (its largest loading positive) so that the same log is always drawn the same way.
    """
    q = np.asarray(position, dtype=np.float64)
    if q.ndim != 2 or q.shape[1] != 3:
        raise ValueError(f"position must have shape (n, 3), got {q.shape}")
    centred = q - q.mean(axis=0) if len(q) else q
    if len(q) < 3:
        return centred[:, :2].copy()
    _, _, vt = np.linalg.svd(centred, full_matrices=False)
    axes = vt[:2]
    signs = np.sign(axes[np.arange(2), np.abs(axes).argmax(axis=1)])
    return centred @ (axes * signs[:, None]).T


def trajectory_figure(
    position: np.ndarray,
    strokes: Sequence[tuple[int, int]],
    p_expert: Sequence[float] | np.ndarray,
    *,
    stroke_ids: Sequence[str] | None = None,
    threshold: float = NOVICE_THRESHOLD,
    title: str = "Drill path seen from above the drilling plane; strokes coloured by confidence",
    height: int = 620,
) -> go.Figure:
    """The path of ``position`` (n, 3; mm) with stroke ``k`` (rows ``strokes[k]``, inclusive) coloured by
    ``p_expert[k]``.

    >>> t = np.linspace(0, 1, 50)
    >>> fig = trajectory_figure(np.column_stack([t, t * t, 0 * t]), [(0, 20), (25, 49)], [0.2, 0.9])
    >>> [tr.name for tr in fig.data][:3]
    ['between strokes', 'stroke 1', 'stroke 2']
    """
    p = np.asarray(p_expert, dtype=np.float64)
    if len(p) != len(strokes):
        raise ValueError(f"{len(strokes)} strokes but {len(p)} expert probabilities")
    ids = [str(k + 1) for k in range(len(strokes))] if stroke_ids is None else [str(s) for s in stroke_ids]
    if len(ids) != len(strokes):
        raise ValueError(f"{len(strokes)} strokes but {len(ids)} stroke ids")
    xy = drilling_plane(position)
    n = len(xy)
    in_stroke = np.zeros(n, dtype=bool)
    for start, end in strokes:
        in_stroke[start : end + 1] = True
    scale = colourscale(threshold)
    colours = sample_colorscale(scale, np.clip(p, 0.0, 1.0).tolist()) if len(p) else []
    fig = go.Figure()
    # The path between strokes, grey and thin, broken where a stroke runs (None breaks a Plotly line).
    idle = np.where(in_stroke[:, None], np.nan, xy)
    step = max(1, int(np.ceil(n / MAX_IDLE_POINTS)))
    idle = idle[::step]
    fig.add_trace(
        go.Scatter(
            x=idle[:, 0],
            y=idle[:, 1],
            mode="lines",
            name="between strokes",
            line={"color": IDLE_COLOUR, "width": 1},
            hoverinfo="skip",
            connectgaps=False,
        )
    )
    for k, (start, end) in enumerate(strokes):
        seg = xy[start : end + 1]
        rated = "novice" if p[k] < threshold else "expert-like"
        label = f"stroke {safe_text(ids[k])}<br>confidence {p[k]:.2f} ({rated})"
        fig.add_trace(
            go.Scatter(
                x=seg[:, 0],
                y=seg[:, 1],
                mode="lines",
                name=f"stroke {safe_text(ids[k])}",
                showlegend=False,
                line={"color": colours[k], "width": 4},
                hovertext=label,
                hoverinfo="text",
            )
        )
    if len(strokes):
        starts = np.array([xy[s] for s, _ in strokes])
        fig.add_trace(
            go.Scatter(
                x=starts[:, 0],
                y=starts[:, 1],
                mode="markers",
                name="stroke start",
                showlegend=False,
                marker={
                    "size": 7,
                    "color": p,
                    "colorscale": scale,
                    "cmin": 0.0,
                    "cmax": 1.0,
                    "line": {"color": "#333333", "width": 0.5},
                    "colorbar": {
                        "title": {"text": "confidence"},
                        "tickvals": [0, threshold, 1],
                        "ticktext": ["0 novice", f"{threshold:g}", "1 expert"],
                    },
                },
                hovertext=[f"start of stroke {safe_text(i)}" for i in ids],
                hoverinfo="text",
            )
        )
    fig.update_layout(
        title={"text": safe_text(title)},
        height=height,
        margin={"l": 60, "r": 20, "t": 60, "b": 50},
        plot_bgcolor="white",
        legend={"orientation": "h", "y": -0.12},
        xaxis={"title": {"text": "along the plane (mm)"}, "showgrid": True, "gridcolor": "#eeeeee", "zeroline": False},
        yaxis={
            "title": {"text": "across the plane (mm)"},
            "showgrid": True,
            "gridcolor": "#eeeeee",
            "zeroline": False,
            "scaleanchor": "x",
            "scaleratio": 1,
        },
    )
    return fig
