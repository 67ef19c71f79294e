"""Violin outlines computed here, in numpy, instead of by Plotly in the browser.

A ``go.Violin`` trace carries every value it summarises, and Plotly estimates its density in the browser on every
draw: the Stroke page's profile (six metrics, two classes, 2,000 strokes each) took ~100–300 ms of the browser's
time at each λ step, for a shape that depends only on the training table. Here the same estimate — a Gaussian
kernel with Plotly's bandwidth rule (Silverman's), over the values' own span (Plotly's ``spanmode="hard"``) — is
computed once per figure from *all* the strokes (binned, so the cost does not grow with the table), and the figure
carries ~100 points per outline.
"""

from __future__ import annotations

import numpy as np

# Values are counted into this many bins, smoothed by the kernel sampled at the bins' spacing, and read off at the
# grid's points: far finer than any bandwidth the rule gives for a training table, so the outline equals the exact
# estimate to well under a pixel (tests compare the two), for a few milliseconds whatever the table's size.
_BINS = 1024
GRID_POINTS = 96


def bandwidth(values: np.ndarray) -> float:
    """Silverman's rule of thumb, as Plotly's violins use it: 1.059 · min(σ, IQR / 1.349) · n^(-1/5)."""
    values = np.asarray(values, dtype=float)
    if values.size < 2:
        return 0.0
    q1, q3 = np.quantile(values, [0.25, 0.75])
    spread = min(float(np.std(values, ddof=1)), float(q3 - q1) / 1.349)
    if spread <= 0:  # more than half the values equal: the IQR is 0; fall back to the standard deviation
        spread = float(np.std(values, ddof=1))
    return 1.059 * spread * values.size ** (-0.2)


def kernel_density(values: np.ndarray, grid_points: int = GRID_POINTS) -> tuple[np.ndarray, np.ndarray]:
    """(grid, density) of ``values`` on ``grid_points`` points from their minimum to their maximum.

    Empty input gives empty arrays; values that are all equal (no spread) give a single point of density 1.
    """
    values = np.asarray(values, dtype=float)
    values = values[np.isfinite(values)]
    if values.size == 0:
        return np.empty(0), np.empty(0)
    lo, hi = float(values.min()), float(values.max())
    h = bandwidth(values)
    if hi <= lo or h <= 0:
        return np.array([lo]), np.array([1.0])
    step = (hi - lo) / (_BINS - 1)  # bins centred from lo to hi, so the grid's ends are bin centres too
    counts, _ = np.histogram(values, bins=_BINS, range=(lo - step / 2, hi + step / 2))
    centres = lo + step * np.arange(_BINS)
    reach = min(_BINS - 1, int(np.ceil(5 * h / step)))  # the kernel beyond 5 bandwidths adds < 4e-6 of its peak
    offsets = np.arange(-reach, reach + 1) * step / h
    smoothed = np.convolve(counts, np.exp(-0.5 * offsets * offsets))[reach : reach + _BINS]  # centred on each bin
    grid = np.linspace(lo, hi, grid_points)
    density = np.interp(grid, centres, smoothed) / (values.size * h * np.sqrt(2 * np.pi))
    return grid, density


def half_violin(values: np.ndarray, side: int, half_width: float) -> tuple[list[float], list[float]]:
    """The closed outline (x, y) of one side of a split violin at x = 0: ``side`` +1 draws to the right, -1 to the
    left; the widest point is ``half_width`` (Plotly's ``scalemode="width"``: every violin as wide as the others)."""
    grid, density = kernel_density(values)
    if grid.size == 0:
        return [], []
    if grid.size == 1:  # no spread: a flat line at the one value
        return [0.0, side * half_width], [float(grid[0]), float(grid[0])]
    widths = side * half_width * density / density.max()
    x = np.concatenate([[0.0], widths, [0.0]])
    y = np.concatenate([[grid[0]], grid, [grid[-1]]])
    return np.round(x, 5).tolist(), y.tolist()
