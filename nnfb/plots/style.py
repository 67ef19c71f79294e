"""What every figure of :mod:`nnfb.plots` shares: the colours, user text escaped for Plotly, a feature's axis title,
and a grid of panels with one y axis each.

Plotly renders a subset of HTML tags in titles, labels and hover text, so every user-supplied string (stroke ids,
feature names, units, session names) goes through :func:`safe_text` before it reaches a figure; an escaped
``<script>`` is shown as text.
"""

from __future__ import annotations

import html
import math

import plotly.graph_objects as go
from plotly.subplots import make_subplots

from nnfb.schema import FeatureSpec

EXPERT_COLOR = "#1b7837"
NOVICE_COLOR = "#c51b7d"
SESSION_COLOR = "#2c7fb8"
TARGET_COLOR = "#e08214"
BAND_COLOR = "rgba(27, 120, 55, 0.18)"
PANEL_COLUMNS = 3


def safe_text(value: object) -> str:
    """``value`` as text Plotly shows literally: tags and entities escaped, so ``<b>`` is not bold."""
    return html.escape(str(value), quote=False)


def feature_title(spec: FeatureSpec) -> str:
    """``drill force (N)``, escaped for Plotly."""
    unit = f" ({spec.unit})" if spec.unit else ""
    return safe_text(spec.label + unit)


def panel_grid(titles: list[str], row_height: int) -> tuple[go.Figure, list[tuple[int, int]]]:
    """A grid of ``len(titles)`` panels, each with its own y axis; returns the figure and (row, col) per panel."""
    n = len(titles)
    if n == 0:
        fig = go.Figure()
        fig.add_annotation(text="No features to show.", showarrow=False, x=0.5, y=0.5, xref="paper", yref="paper")
        fig.update_layout(template="plotly_white", height=200)
        return fig, []
    cols = min(PANEL_COLUMNS, n)
    rows = math.ceil(n / cols)
    # make_subplots requires vertical_spacing <= 1 / (rows - 1); keep gaps a constant ~70 px whatever the count.
    total = row_height * rows + 100
    spacing = min(70 / total, 1 / max(rows - 1, 1) * 0.9) if rows > 1 else 0.0
    fig = make_subplots(rows=rows, cols=cols, subplot_titles=titles, vertical_spacing=spacing, horizontal_spacing=0.08)
    fig.update_layout(
        height=total,
        template="plotly_white",
        margin={"l": 50, "r": 20, "t": 80, "b": 60},
        # Below the panels: above them it collides with the figure title on narrow screens and paper.
        legend={"orientation": "h", "yanchor": "top", "y": -20 / total, "xanchor": "center", "x": 0.5},
    )
    # A metric's own numbers on its axis: Plotly's default SI prefixes write 150 µm as "150µ" on an axis titled
    # "(m)" and 50,000 as "50k", which an educator misreads next to the sentences' plain numbers.
    fig.update_yaxes(exponentformat="none", separatethousands=True)
    return fig, panel_positions(n)


def panel_positions(n: int) -> list[tuple[int, int]]:
    """The (row, col) of each of ``n`` panels in :func:`panel_grid`'s grid, row by row."""
    cols = max(1, min(PANEL_COLUMNS, n))
    return [(k // cols + 1, k % cols + 1) for k in range(n)]
