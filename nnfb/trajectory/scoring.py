"""How well a segmentation recovers known stroke boundaries (for generated logs with their true strokes)."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class BoundaryScores:
    """Boundaries are the first and last samples of the strokes; a detected one matches a true one of the same
    kind (first/last) at most ``tolerance`` samples away, each used once."""

    found: int
    detected: int
    true: int
    stroke_found: np.ndarray  # per true stroke: a detected stroke has both its boundaries within tolerance

    @property
    def precision(self) -> float:
        return self.found / self.detected if self.detected else 0.0

    @property
    def recall(self) -> float:
        return self.found / self.true if self.true else 0.0

    @property
    def f1(self) -> float:
        p, r = self.precision, self.recall
        return 2 * p * r / (p + r) if p + r else 0.0


def boundary_scores(
    true: Sequence[Sequence[int]] | np.ndarray, detected: Sequence[Sequence[int]] | np.ndarray, tolerance: int = 1
) -> BoundaryScores:
    """Match the (first, last) sample pairs of detected strokes against the true ones.

    >>> s = boundary_scores([(0, 10), (10, 20)], [(1, 10), (12, 20)])
    >>> s.found, s.true, round(s.f1, 3), s.stroke_found.tolist()
    (3, 4, 0.75, [True, False])
    """
    t = np.asarray(true, dtype=np.int64).reshape(-1, 2)
    d = np.asarray(detected, dtype=np.int64).reshape(-1, 2)
    found = _matches(t[:, 0], d[:, 0], tolerance) + _matches(t[:, 1], d[:, 1], tolerance)
    stroke_found = np.zeros(len(t), dtype=bool)
    if len(d):
        for i, (start, end) in enumerate(t):
            stroke_found[i] = bool(
                ((np.abs(d[:, 0] - start) <= tolerance) & (np.abs(d[:, 1] - end) <= tolerance)).any()
            )
    return BoundaryScores(found, 2 * len(d), 2 * len(t), stroke_found)


def _matches(true: np.ndarray, detected: np.ndarray, tolerance: int) -> int:
    # Points on a line, each matched once: taking for every true point (in order) the first free detected point in
    # reach gives the largest matching.
    true, detected = np.sort(true), np.sort(detected)
    j = hits = 0
    for x in true.tolist():
        while j < len(detected) and detected[j] < x - tolerance:
            j += 1
        if j < len(detected) and detected[j] <= x + tolerance:
            hits += 1
            j += 1
    return hits
