"""The forest geometry RI, SV and ILP search on: one stroke against the leaves of a :class:`RandomForestModel`.

A stroke's *feasible values* on a feature are its own value and the float32 values in [a, b] (scikit-learn
compares in float32). The forest's split thresholds on a feature cut its range into *cells* on which every tree
decides the same way; :func:`cell_values` places one value strictly inside each cell, clipped into [a, b], so that
a suggestion lands in the cell the search meant whatever rounding happens later. :class:`StrokeGeometry` holds
which leaves a stroke agrees with, and how many features it must change to reach each one;
:func:`best_single_change` is the exact best change of one feature (RI, and ILP for C = 1), and :func:`recheck`
re-rates near-best candidates with the exact evaluator.

A whole-number metric (a count; :class:`~nnfb.methods.base.WholeNumbers`) has as feasible values the whole numbers
in [a, b] only: a cell's value is the whole number of the cell nearest the stroke's own value (the smallest
whole-number change into that cell), a cell holding no whole number in [a, b] has none (it is not a candidate),
and a leaf box is reachable on it only if it holds such a whole number. Which cell a whole number is in is decided
as the forest decides it, on the float32 of its scaled value.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from nnfb.methods.base import WholeNumbers
from nnfb.models.forest import RandomForestModel, float32_ceil, float32_floor


def feasible_range(lower: np.ndarray, upper: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Float32 bounds ``A = ceil32(a)``, ``B = floor32(b)``: a float32 value v is in [a, b] iff A ≤ v ≤ B."""
    return float32_ceil(lower), float32_floor(upper)


def cell_values(thresholds: np.ndarray, low: np.float32, high: np.float32) -> np.ndarray:
    """One value per cell of the sorted float32 ``thresholds`` (K thresholds → K + 1 cells), NaN where empty.

    Cell k holds the float32 values v with ``t[k-1] < v <= t[k]`` (``t[-1] = -inf``, ``t[K] = +inf``); the value
    returned is the float32 midpoint of that cell intersected with [low, high] (float32 bounds, see
    :func:`feasible_range`), so it is inside both and evaluates into cell k exactly. NaN marks a cell with no
    float32 value in [low, high].
    """
    t = np.asarray(thresholds, dtype=np.float32)
    first = np.empty(len(t) + 1, dtype=np.float32)
    first[0] = low
    first[1:] = np.maximum(np.nextafter(t, np.float32(np.inf)), low)
    last = np.empty(len(t) + 1, dtype=np.float32)
    last[-1] = high
    last[:-1] = np.minimum(t, high)
    mid = ((first.astype(np.float64) + last.astype(np.float64)) / 2).astype(np.float32).astype(np.float64)
    return np.where(first <= last, mid, np.nan)


def first_whole_above(thresholds: np.ndarray, minimum: float, span: float) -> np.ndarray:
    """The smallest whole number k (original units) whose scaled value ``(k - minimum) / span``, as the forest reads
    it (float32), is above each float32 threshold: -inf for a threshold of -inf, +inf for +inf.

    Exact: a float estimate, then steps of one while it is wrong (k's float32 value never decreases with k, so
    each estimate moves one way only; one check for any span a whole-number metric has in practice)."""
    t32 = np.asarray(thresholds, dtype=np.float32)
    finite = np.isfinite(t32)
    k = np.ceil(minimum + np.where(finite, t32, 0).astype(np.float64) * span)

    def above(v: np.ndarray) -> np.ndarray:
        return ((v - minimum) / span).astype(np.float32) > t32

    while True:
        up = finite & ~above(k)  # k's value is not above the threshold yet
        down = finite & above(k - 1)  # a smaller whole number is above it already
        if not (up.any() or down.any()):
            break
        k = k + up - down
    return np.where(finite, k, np.where(t32 > 0, np.inf, -np.inf))


def whole_cell_values(
    thresholds: np.ndarray, first: float, last: float, near: float, minimum: float, span: float
) -> np.ndarray:
    """:func:`cell_values` for a whole-number metric: per cell, the scaled value of its whole number nearest
    ``near`` (original units) among the whole numbers ``first``–``last`` allowed; NaN where the cell holds none."""
    above = first_whole_above(thresholds, minimum, span)
    lowest = np.concatenate([[first], np.maximum(above, first)])
    highest = np.concatenate([np.minimum(above - 1, last), [last]])
    value = np.clip(np.round(near), lowest, highest)
    return np.where(lowest <= highest, (value - minimum) / span, np.nan)


def cell_of(thresholds: np.ndarray, value32: np.float32) -> int:
    """Index of the cell of ``thresholds`` (sorted float32) that holds the float32 ``value32``."""
    return int(np.searchsorted(thresholds, value32, side="left"))


def _excluding_boxes(model: RandomForestModel, x32: np.ndarray) -> np.ndarray:
    """(L, m) bool: leaf l's box excludes the stroke's own value on feature f."""
    return ~((model.leaf_lower_ < x32) & (x32 <= model.leaf_upper_))


def _reachable_boxes(
    model: RandomForestModel, x32: np.ndarray, low: np.ndarray, high: np.ndarray, disagree: np.ndarray
) -> np.ndarray:
    """(L, m) bool: leaf l's box on feature f holds a feasible value (x's own, or a float32 in [low, high])."""
    # A box (lo, hi] meets [low, high] iff next32(lo) <= high and hi >= low (boxes are never empty).
    meets = (model.leaf_lower_next_ <= high) & (model.leaf_upper_ >= low) & (low <= high)
    return ~disagree | meets


def nodes_with_leaves(model: RandomForestModel, leaf_mask: np.ndarray) -> np.ndarray:
    """(N,) bool: the node's subtree holds at least one leaf of ``leaf_mask`` (it lies on such a leaf's path)."""
    counts = np.concatenate([[0], np.cumsum(leaf_mask, dtype=np.intp)])
    return counts[model.node_leaf_end_] > counts[model.node_leaf_start_]


@dataclass(frozen=True, eq=False)
class StrokeGeometry:
    """One stroke against the forest's leaves: what every forest search method starts from.

    ``x32`` the stroke as float32; ``low``/``high`` the float32 feasible ranges (:func:`feasible_range`);
    ``disagree`` (L, m) leaf box excludes x's value; ``reachable`` (L, m) leaf box holds a feasible value;
    ``n_disagree`` (L,) how many features must change to reach each leaf. With whole-number metrics: ``whole`` their
    scale, ``whole_range`` (m, 2) the whole numbers allowed (original units; first > last: none), and per such
    metric f ``whole_boxes[f]`` (L, 2) the whole numbers allowed inside each leaf's box.
    """

    x: np.ndarray
    x32: np.ndarray
    low: np.ndarray
    high: np.ndarray
    disagree: np.ndarray
    reachable: np.ndarray
    n_disagree: np.ndarray
    whole: WholeNumbers | None = None
    whole_range: np.ndarray | None = None
    whole_boxes: dict[int, np.ndarray] = field(default_factory=dict)

    @classmethod
    def of(
        cls,
        model: RandomForestModel,
        x: np.ndarray,
        lower: np.ndarray,
        upper: np.ndarray,
        whole: WholeNumbers | None = None,
    ) -> StrokeGeometry:
        x32 = np.asarray(x, dtype=np.float64).astype(np.float32)
        low, high = feasible_range(lower, upper)
        disagree = _excluding_boxes(model, x32)
        reachable = _reachable_boxes(model, x32, low, high, disagree)
        whole_range = None
        boxes: dict[int, np.ndarray] = {}
        if whole is not None:
            whole_range = np.zeros((len(x32), 2))
            for f in whole.columns:
                m, s = float(whole.minimum[f]), float(whole.span[f])
                ends = whole.ends(lower[f], upper[f], f)
                # Only whole numbers the forest reads inside the float32 range [low, high] (the search's cells).
                first = max(
                    float(ends[0]), float(first_whole_above(np.nextafter(low[f : f + 1], np.float32(-np.inf)), m, s)[0])
                )
                last = min(float(ends[1]), float(first_whole_above(high[f : f + 1], m, s)[0]) - 1)
                whole_range[f] = first, last
                box = np.stack(
                    [
                        np.maximum(first_whole_above(model.leaf_lower_[:, f], m, s), first),
                        np.minimum(first_whole_above(model.leaf_upper_[:, f], m, s) - 1, last),
                    ],
                    axis=1,
                )
                boxes[f] = box
                reachable[:, f] = ~disagree[:, f] | (box[:, 0] <= box[:, 1])
        return cls(
            np.asarray(x, dtype=np.float64),
            x32,
            low,
            high,
            disagree,
            reachable,
            disagree.sum(axis=1),
            whole,
            whole_range,
            boxes,
        )

    @property
    def feasible(self) -> np.ndarray:
        """(m,) bool: the feature has a feasible value besides x's own (a float32 in [a, b]; a whole number in
        [a, b] for a whole-number metric)."""
        ok = self.low <= self.high
        if self.whole_range is not None and self.whole is not None:
            ok = ok & (~self.whole.mask | (self.whole_range[:, 0] <= self.whole_range[:, 1]))
        return ok

    def cell_values(self, thresholds: np.ndarray, f: int) -> np.ndarray:
        """One feasible value per cell of feature f's ``thresholds`` (:func:`cell_values`; for a whole-number
        metric :func:`whole_cell_values`, the whole number nearest x's own value), NaN where the cell has none."""
        if self.whole is None or self.whole_range is None or not self.whole.mask[f]:
            return cell_values(thresholds, self.low[f], self.high[f])
        first, last = self.whole_range[f]
        m, s = float(self.whole.minimum[f]), float(self.whole.span[f])
        return whole_cell_values(thresholds, first, last, float(self.whole.original(self.x[f], f)), m, s)

    def hull(self, f: int) -> tuple[np.float32, np.float32]:
        """Smallest and largest feasible float32 value of feature f (x's own value counts)."""
        if self.low[f] <= self.high[f]:
            return min(self.x32[f], self.low[f]), max(self.x32[f], self.high[f])
        return self.x32[f], self.x32[f]

    def thresholds_on_paths(self, model: RandomForestModel, leaf_mask: np.ndarray, f: int) -> np.ndarray:
        """Sorted unique thresholds on feature f of splits on the paths to ``leaf_mask`` leaves that separate
        feasible values (a split every feasible value passes on the same side decides nothing and is dropped)."""
        nodes = model.split_nodes_
        nodes = nodes[(model.feature_[nodes] == f) & nodes_with_leaves(model, leaf_mask)[nodes]]
        t = np.unique(model.threshold_[nodes])
        lo, hi = self.hull(f)
        return t[(t >= lo) & (t < hi)]

    def axis(self, model: RandomForestModel, leaf_mask: np.ndarray, f: int) -> Axis:
        """Feature f's cells for the leaves of ``leaf_mask`` and each leaf's cell range on f (see :class:`Axis`)."""
        t = self.thresholds_on_paths(model, leaf_mask, f)
        leaves = np.flatnonzero(leaf_mask)
        lo, hi = self.hull(f)
        lower, upper = model.leaf_lower_[leaves, f], model.leaf_upper_[leaves, f]
        # A box edge that every feasible value passes on the same side is open-ended for this stroke.
        start = np.where(lower < lo, 0, np.searchsorted(t, lower, side="right"))
        end = np.where(upper >= hi, len(t) + 1, np.searchsorted(t, upper, side="right"))
        values = self.cell_values(t, f)
        own = cell_of(t, self.x32[f])
        values[own] = self.x[f]
        return Axis(t, leaves, start, end, values, own)

    def single_feature_scores(self, model: RandomForestModel, f: int) -> tuple[np.ndarray, np.ndarray]:
        """(values, scores) for every cell of a change of f alone; scores are Σ_t leaf value (rounded sums), −inf
        for x's own cell and for cells with no value in [a, b]."""
        others = self.n_disagree - self.disagree[:, f]
        ax = self.axis(model, (others == 0) & self.reachable[:, f], f)
        diff = np.zeros(len(ax.values) + 1)
        v = model.leaf_value_[ax.leaves]
        np.add.at(diff, ax.start, v)
        np.add.at(diff, ax.end, -v)
        scores = np.cumsum(diff)[: len(ax.values)]
        scores[np.isnan(ax.values)] = -np.inf
        scores[ax.own] = -np.inf
        return ax.values, scores


@dataclass(frozen=True, eq=False)
class Axis:
    """One feature's cells for one stroke and a set of leaves.

    ``thresholds`` (K,) cut the feature into K + 1 cells; leaf ``leaves[i]`` covers cells
    ``start[i] <= k < end[i]``; ``values`` (K + 1,) the value placed in each cell (x's own value in x's cell
    ``own``, NaN for cells with no feasible value).
    """

    thresholds: np.ndarray
    leaves: np.ndarray
    start: np.ndarray
    end: np.ndarray
    values: np.ndarray
    own: int


# Cells whose summed score is within this of the best are re-rated with the exact evaluator (sums round at ~1e-13).
RECHECK_ATOL = 1e-7
RECHECK_MAX = 2000


def recheck(model: RandomForestModel, x: np.ndarray, rows: np.ndarray, approx: np.ndarray) -> tuple[np.ndarray, float]:
    """Re-rate the candidate ``rows`` whose approximate ``approx`` is near the best, exactly, with x itself.

    Returns the best (target, H); x wins unless a candidate is strictly better; among equal candidates the one
    with the fewest changes, then the smallest total move, wins.
    """
    finite = np.isfinite(approx)
    rows, approx = rows[finite], approx[finite]
    if len(rows):
        near = np.flatnonzero(approx >= approx.max() - RECHECK_ATOL)
        if len(near) > RECHECK_MAX:
            near = near[np.argsort(-approx[near], kind="stable")[:RECHECK_MAX]]
        rows = rows[near]
    rows = np.concatenate([x[None, :], rows])
    exact = model.expert_probability(rows)
    ties = np.flatnonzero(exact == exact.max())
    move = np.abs(rows[ties] - x)
    pick = ties[np.lexsort((move.sum(axis=1), (move > 0).sum(axis=1)))[0]]
    return rows[pick].copy(), float(exact[pick])


def best_single_change(
    model: RandomForestModel, geometry: StrokeGeometry, features: np.ndarray
) -> tuple[np.ndarray, float, float]:
    """The exact best change of one of ``features``: (target, H(target), H(x)).

    Changing f alone can only reach leaves that agree with x on every other feature; the splits on their paths
    cut f's range into cells on which the forest is constant. Every tree's leaf values are painted onto those
    cells with a difference array (one pass per feature, no tree walks); the best cells are re-rated exactly.
    The target is x itself unless some change raises H strictly.
    """
    x = geometry.x
    rows: list[np.ndarray] = []
    scores: list[np.ndarray] = []
    for f in np.asarray(features, dtype=int).tolist():
        if not geometry.feasible[f]:
            continue
        values, score = geometry.single_feature_scores(model, f)
        block = np.repeat(x[None, :], len(values), axis=0)
        block[:, f] = values
        rows.append(block)
        scores.append(score)
    if not rows:
        base = float(model.expert_probability(x[None, :])[0])
        return x.copy(), base, base
    target, value = recheck(model, x, np.concatenate(rows), np.concatenate(scores))
    base = value if np.array_equal(target, x) else float(model.expert_probability(x[None, :])[0])
    return target, value, base


__all__ = [
    "RECHECK_ATOL",
    "Axis",
    "StrokeGeometry",
    "best_single_change",
    "cell_of",
    "cell_values",
    "feasible_range",
    "first_whole_above",
    "recheck",
]
