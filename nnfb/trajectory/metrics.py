"""The six skill metrics of one stroke, in the sample schema's units (``sample_data/schema.json``).

For a stroke from sample ``s`` to sample ``e`` (inclusive) with times ``t``, positions ``q`` (mm; optionally
smoothed by a centred moving average of half-width ``smoothing`` samples *within the stroke*, the window shrinking
towards the stroke's ends so its first and last samples stay as recorded — a straight motion is left exactly as it
is) and force ``f`` (N):

* ``duration`` = t_e - t_s (s);
* ``stroke_length`` = sum of |q_{i+1} - q_i| over the stroke's steps (mm, path length);
* ``drill_speed`` = stroke_length / duration (mm/s, the mean speed);
* ``straightness`` = |q_e - q_s| / stroke_length (chord / path length; 1 for a straight stroke);
* ``acceleration`` = the time-weighted mean of |a| over the stroke's samples (mm/s²), with
  a_i = (v_i - v_{i-1}) / ((t_{i+1} - t_{i-1}) / 2) from the step velocities v around sample i and weights the
  part of each sample's cell inside the stroke (half a cell at each end). A stroke's end sample uses the step
  beyond the stroke when the arrays have it (a stroke that starts from rest gets half of its speed-up, as the cut
  lies in the middle of it); where they do not, the nearest interior sample's value is used. So a straight line
  at constant speed gives 0, a circle arc v²/r, and a stop-and-go the speed changes over the duration;
* ``drill_force`` = the time-weighted (trapezoid) mean of f over the stroke (N), or absent without force.

Everything here is a pure function of the arrays it is given.
"""

from __future__ import annotations

import numpy as np

FEATURES = ("stroke_length", "drill_speed", "acceleration", "duration", "straightness", "drill_force")
UNITS = {
    "stroke_length": "mm",
    "drill_speed": "mm/s",
    "acceleration": "mm/s²",
    "duration": "s",
    "straightness": "",
    "drill_force": "N",
}


def stroke_metrics(
    time: np.ndarray,
    position: np.ndarray,
    force: np.ndarray | None,
    start: int,
    end: int,
    *,
    smoothing: int = 0,
    noise: float = 0.0,
) -> dict[str, float]:
    """The metrics of the stroke ``[start, end]`` of arrays ``time`` (n,), ``position`` (n, 3), ``force`` (n,).

    Only samples ``start - 1`` to ``end + 1`` are read (the neighbours for the end samples' acceleration).
    ``noise`` (mm, the sensor's standard deviation per coordinate) removes the part of each |a| that sensor noise
    adds on average: |a| becomes sqrt(max(0, |a|² - 3 s²)), s the noise of a second difference of the (smoothed)
    positions; 0 (the default) takes the positions as exact.

    >>> t = np.arange(5) * 0.1
    >>> p = np.column_stack([t * 10.0, 0 * t, 0 * t])            # 10 mm/s along x
    >>> m = stroke_metrics(t, p, None, 0, 4)
    >>> round(m["stroke_length"], 9), round(m["drill_speed"], 9), round(m["acceleration"], 9), m["straightness"]
    (4.0, 10.0, 0.0, 1.0)
    """
    n = len(time)
    if not 0 <= start < end < n:
        raise ValueError(f"stroke [{start}, {end}] is not inside {n} samples with start < end")
    if end - start < 2:
        raise ValueError("a stroke needs at least three samples for its acceleration")
    lo, hi = max(0, start - 1), min(n - 1, end + 1)
    t = np.asarray(time[lo : hi + 1], dtype=np.float64)
    s, e = start - lo, end - lo
    q = np.array(position[lo : hi + 1], dtype=np.float64)
    q[s : e + 1] = _smoothed(q[s : e + 1], smoothing)
    steps = np.diff(q, axis=0)
    dt = np.diff(t)
    step_length = np.sqrt((steps * steps).sum(axis=1))
    length = float(step_length[s:e].sum())
    duration = float(t[e] - t[s])
    chord = q[e] - q[s]
    straightness = float(np.sqrt((chord * chord).sum()) / length) if length > 0 else 1.0
    velocity = steps / dt[:, None]
    # a at every sample with a step on both sides: sample j gets |v_j - v_{j-1}| over its half-width
    accel = np.full(len(t), np.nan)
    dv = velocity[1:] - velocity[:-1]
    half = (t[2:] - t[:-2]) / 2.0
    squared = (dv * dv).sum(axis=1) / (half * half)
    if noise > 0:
        # A second difference of raw positions has noise sqrt(6) s / dt² per axis; of positions averaged over
        # 2m + 1 samples, 2 s / ((2m + 1) dt²) (only the samples entering one difference but not the other count).
        spread = np.sqrt(6.0) if smoothing <= 0 else 2.0 / (2 * smoothing + 1)
        sigma = spread * noise / (half * half)
        squared = np.maximum(0.0, squared - 3.0 * sigma * sigma)
    accel[1:-1] = np.sqrt(squared)
    if np.isnan(accel[s]):
        accel[s] = accel[s + 1]
    if np.isnan(accel[e]):
        accel[e] = accel[e - 1]
    cells = np.empty(e - s + 1)
    cells[0] = (t[s + 1] - t[s]) / 2.0
    cells[-1] = (t[e] - t[e - 1]) / 2.0
    cells[1:-1] = (t[s + 2 : e + 1] - t[s : e - 1]) / 2.0
    metrics = {
        "stroke_length": length,
        "drill_speed": length / duration,
        "acceleration": float((accel[s : e + 1] * cells).sum() / duration),
        "duration": duration,
        "straightness": min(1.0, straightness),
    }
    if force is not None:
        f = np.asarray(force[lo : hi + 1], dtype=np.float64)
        metrics["drill_force"] = float((f[s : e + 1] * cells).sum() / duration)
    return metrics


def _smoothed(q: np.ndarray, m: int) -> np.ndarray:
    """Centred moving average of half-width m, the window shrinking symmetrically at both ends (ends kept).

    One array slice per offset d: the rows whose window reaches d are those at least |d| from both ends, and each
    row adds its offsets in order from -h to h, as one loop per half-width h did (the same sums to the bit) in
    O(m) slices instead of O(m²) (at 1 kHz m is 500).
    """
    n = len(q)
    if m <= 0 or n < 3:
        return q
    rows = np.arange(n)
    half = np.minimum(np.minimum(rows, n - 1 - rows), m)
    widest = int(half.max())
    acc = np.zeros(q.shape)
    for d in range(-widest, widest + 1):
        k = abs(d)
        acc[k : n - k] += q[k + d : n - k + d]
    return acc / (2 * half + 1)[:, None]
