"""How NNFB's selection keeps its candidates: as the few columns each changes, not as whole strokes.

A candidate of a stroke differs from it in one to C metrics (and the derived metrics they move), so a block of
candidates is kept as (K, n, S) slot arrays of columns and values (:class:`Block`), and a run of blocks is one
candidate axis (:class:`Pool`) whose whole strokes are built only for the candidates the selection reports.
Memory and time then grow with the number of metrics m, not with m² (BENCHMARKS.md "Wide tables"). Whole-number
metrics are rounded here (:class:`WholeNumbers`), and the slot arithmetic keeps the sums in the order whole
strokes gave them, so the scores are the same numbers either way. What allows a candidate, and what rates it, is
:class:`Rules`. :mod:`nnfb.advice` selects with them.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np

from nnfb.advice_scoring import RATING_CHUNK, ExpertProfile, log_confidence
from nnfb.ranges import nearest_whole_numbers


@dataclass(frozen=True, eq=False)
class Block:
    """K candidates of n strokes, kept as the few columns in which each differs from its stroke: candidate k of
    stroke i has ``vals[k, i, s]`` in column ``cols[k, i, s]`` (shape (K, n, S), ascending along s, −1 an unused
    slot; consequences applied), every other column is the stroke's. And what the selection needs of each
    candidate, arrays of shape (K, n)."""

    cols: np.ndarray
    vals: np.ndarray
    margin: np.ndarray
    quality: np.ndarray
    size: np.ndarray
    ok: np.ndarray
    keys: np.ndarray  # which metrics each candidate changes directly, as a bit mask


class Pool:
    """Blocks of candidates one after another, as one candidate axis: the (K, n) arrays joined, the candidates
    themselves built as whole strokes only for the ones asked for (:meth:`rows`)."""

    def __init__(self, blocks: list[Block], x0: np.ndarray) -> None:
        # Only the candidates themselves (columns, values) are kept of each block; its ratings are joined below.
        self.candidates = [(block.cols, block.vals) for block in blocks]
        self.x0 = x0
        self.offsets = np.cumsum([0] + [len(block.margin) for block in blocks])
        join = (lambda arrays: np.concatenate(arrays)) if len(blocks) > 1 else (lambda arrays: arrays[0])
        self.margin = join([block.margin for block in blocks])
        self.quality = join([block.quality for block in blocks])
        self.size = join([block.size for block in blocks])
        self.ok = join([block.ok for block in blocks])
        self.keys = join([block.keys for block in blocks])

    def __len__(self) -> int:
        return int(self.offsets[-1])

    def slots(self, index: np.ndarray, rows: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Columns and values (N, S) of candidates ``index`` of strokes ``rows`` (ascending, −1 unused)."""
        width = max(block_cols.shape[2] for block_cols, _ in self.candidates)
        cols = np.full((len(index), width), -1, dtype=np.int64)
        vals = np.zeros((len(index), width))
        which = np.searchsorted(self.offsets, index, side="right") - 1
        for b in np.unique(which):
            (block_cols, block_vals), start = self.candidates[b], self.offsets[b]
            here = np.flatnonzero(which == b)
            S = block_cols.shape[2]
            if S:
                local = index[here] - start
                # unused slots first, so that the columns stay ascending
                cols[here, width - S :] = block_cols[local, rows[here]]
                vals[here, width - S :] = block_vals[local, rows[here]]
        return cols, vals

    @property
    def cands(self) -> np.ndarray:
        """Every candidate as a whole stroke (K, n, m), as the selection once kept them: for experiments that judge
        the whole pool (``benchmarks/tune_smooth.py``); the selection itself never builds it."""
        K, n = self.margin.shape
        return self.rows(np.repeat(np.arange(K), n), np.tile(np.arange(n), K)).reshape(K, n, -1)

    def rows(self, index: np.ndarray, rows: np.ndarray) -> np.ndarray:
        """Candidates ``index`` of strokes ``rows`` as whole strokes (N, m)."""
        cols, vals = self.slots(index, rows)
        out = self.x0[rows].copy()
        used = cols >= 0
        at = np.broadcast_to(np.arange(len(index))[:, None], cols.shape)
        out[at[used], cols[used]] = vals[used]
        return out


@dataclass(frozen=True, eq=False)
class Rules:
    """What a candidate of strokes ``x0`` (n, m) may change, and what it is rated with (scaled units).

    A candidate is allowed when every column it changes (by more than ``min_change``) stays within
    ``lower``/``upper`` (n, m), it changes no column that ``still`` (m,) marks (frozen derived metrics, and
    metrics neither changeable nor derived), and it sets 1 to ``max_changes`` of the ``changeable`` (m,) metrics
    itself. Its quality is log H + ``plausibility`` · Σ typicality over the columns it changes, its size
    Σ |change| / IQR over the ones it sets itself (the consequences count in typicality, not in size)."""

    x0: np.ndarray
    lower: np.ndarray
    upper: np.ndarray
    changeable: np.ndarray
    still: np.ndarray
    max_changes: int
    min_change: float
    profile: ExpertProfile
    plausibility: float

    def allowed(self, cols: np.ndarray, vals: np.ndarray, changed: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Which candidates (K, n) are allowed, and which of their changes (K, n, S) they make themselves: the
        candidates hold ``vals`` (K, n, S) in columns ``cols`` (the same for every candidate, (S,), or each its
        own, (K, n, S)), and ``changed`` (K, n, S) marks the slots that differ from the stroke."""
        at = np.arange(self.x0.shape[0])[:, None]
        inside = (vals >= self.lower[at, cols] - 1e-9) & (vals <= self.upper[at, cols] + 1e-9)
        ok = (~changed | inside).all(axis=2)
        ok &= ~(changed & self.still[cols]).any(axis=2)
        direct = changed & self.changeable[cols]
        count = direct.sum(axis=2)
        ok &= (count >= 1) & (count <= self.max_changes)
        return ok, direct

    def quality(self, margin: np.ndarray, typical: np.ndarray) -> np.ndarray:
        """log H + β · Σ typicality, from the network's margins and the typicality sums (K, n)."""
        return log_confidence(margin) + self.plausibility * typical

    def keys(self, direct: np.ndarray, cols: np.ndarray) -> np.ndarray:
        """The metrics each candidate sets itself (``direct`` (K, n, S) in columns ``cols``), as a bit mask (K, n)."""
        bits = (1 << np.arange(self.x0.shape[1])).astype(np.int64)
        return (direct * bits[cols]).sum(axis=2)

    def rate(
        self, moved: list[int], sub: np.ndarray, margin: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """``ok``, ``quality``, ``size`` and ``keys`` (K, n) of the candidates that hold ``sub`` (K, n,
        len(moved)) in the columns ``moved`` (ascending) and the stroke's values in every other, at the network's
        margins ``margin`` (K, n); ``keys``: the metrics each candidate sets itself, as a bit mask."""
        cols = np.asarray(moved, dtype=np.int64)
        start = self.x0[None][:, :, cols]
        changed = np.abs(sub - start) > self.min_change
        ok, direct = self.allowed(cols, sub, changed)
        typical = np.where(changed, self.profile.typicality_of(sub, moved), 0.0).sum(axis=2)
        size = (np.abs(sub - start) * direct / self.profile.iqr[cols]).sum(axis=2)
        return ok, self.quality(margin, typical), size, self.keys(direct, cols)


@dataclass(frozen=True, eq=False)
class WholeNumbers:
    """The metrics the scaler marks as whole numbers (counts, zoom steps), for strokes ``x0`` within their bounds
    ``lower``/``upper`` (scaled units): a changed value is only ever set to a whole number in original units inside
    the bounds (the nearest one; none inside: the rounded value, which the bounds check then refuses). ``mask``,
    ``minimum`` and ``span`` (m,) are the scaler's."""

    mask: np.ndarray
    minimum: np.ndarray
    span: np.ndarray
    x0: np.ndarray
    lower: np.ndarray
    upper: np.ndarray
    min_change: float

    def snap(self, values: np.ndarray, j: int) -> np.ndarray:
        """``values`` (K, n) of metric ``j`` with every changed one rounded, if ``j`` is a whole-number metric."""
        if not self.mask[j]:
            return values
        minimum, span = self.minimum[j], self.span[j]
        changed = np.abs(values - self.x0[None, :, j]) > self.min_change
        snapped, _ = nearest_whole_numbers(
            minimum + values * span, minimum + self.lower[:, j] * span, minimum + self.upper[:, j] * span
        )
        return np.where(changed, (snapped - minimum) / span, values)

    def on_strokes(self, cands: np.ndarray, cols: list[int]) -> np.ndarray:
        """Whole strokes ``cands`` (K, n, m) with the whole-number metrics among ``cols`` rounded."""
        columns = [j for j in cols if self.mask[j]]
        if not columns:
            return cands
        cands = cands.copy()
        for j in columns:
            cands[:, :, j] = self.snap(cands[:, :, j], j)
        return cands

    def on_slots(self, cols: np.ndarray, vals: np.ndarray) -> np.ndarray:
        """Slot values ``vals`` (B, n, S) of columns ``cols`` (B, n, S) with the whole-number metrics rounded."""
        vals = vals.copy()
        for j in np.unique(cols[cols >= 0]):
            if self.mask[j]:
                for s in range(cols.shape[2]):
                    here = cols[:, :, s] == j
                    if here.any():
                        vals[:, :, s] = np.where(here, self.snap(vals[:, :, s], int(j)), vals[:, :, s])
        return vals


def typicality_of_slots(
    profile: ExpertProfile,
    cols: np.ndarray,
    vals: np.ndarray,
    columns: Sequence[int] | None = None,
    into: np.ndarray | None = None,
) -> np.ndarray:
    """Typicality of slot values ``vals`` of columns ``cols`` (any shape; −1 unused: 0). With ``columns``, only
    the slots of those columns are rated, and the others keep their values in ``into``."""
    out = np.zeros(vals.shape) if into is None else into.copy()
    for j in np.unique(cols[cols >= 0]) if columns is None else columns:
        where = cols == j
        out[where] = profile.typicality_of(vals[where][:, None], [int(j)])[:, 0]
    return out


def consequences_of_slots(
    apply: Callable[[np.ndarray, np.ndarray], np.ndarray],
    profile: ExpertProfile,
    x0: np.ndarray,
    cols: np.ndarray,
    vals: np.ndarray,
    typical: np.ndarray,
    derived: list[int],
    block: int = 64,
) -> tuple[np.ndarray, np.ndarray]:
    """Slot candidates (K, n, S) with their derived columns recomputed by ``apply`` (which needs whole strokes:
    built ``block`` candidates at a time) and those columns' typicality with them."""
    K, n, S = cols.shape
    vals = vals.copy()
    used = cols >= 0
    at = np.broadcast_to(np.arange(n)[None, :, None], cols.shape)
    for k0 in range(0, K, block):
        part = slice(k0, k0 + block)
        c, u = cols[part], used[part]
        whole_rows = np.repeat(x0[None], c.shape[0], axis=0)
        which = np.broadcast_to(np.arange(c.shape[0])[:, None, None], c.shape)
        whole_rows[which[u], at[part][u], c[u]] = vals[part][u]
        whole_rows = apply(x0, whole_rows)
        vals[part] = np.where(u, whole_rows[which, at[part], np.where(u, c, 0)], vals[part])
    return vals, typicality_of_slots(profile, cols, vals, columns=derived, into=typical)


# A candidate's typicality and size are sums over the metrics it moves, in an order that decides their last
# digit once three or more terms are added. Both are the sums a candidate built as a whole stroke gets (a row
# over every metric, zeros where nothing moved), so that the scores, and with them every tie, are the same
# numbers whichever way the candidates are kept: numpy adds a contiguous row of typicality terms pairwise
# (sum_as_every), and the sizes, taken from columns of whole strokes, one metric after another in column
# order (sum_in_column_order).


def sum_in_column_order(terms: np.ndarray) -> np.ndarray:
    """Σ over the slots of ``terms`` (K, n, S), one slot after another (ascending columns; an unused slot adds 0)."""
    out = np.zeros(terms.shape[:2])
    for s in range(terms.shape[2]):
        out += terms[:, :, s]
    return out


def sum_as_every(
    terms: np.ndarray, nonzero: np.ndarray, cols: np.ndarray, position: np.ndarray, width: int, rows: int = 1 << 15
) -> np.ndarray:
    """Σ over slots of ``terms`` (K, n, S), added as numpy adds a contiguous row of ``width`` columns holding them
    at ``position[cols]`` and 0 elsewhere (pairwise): two terms add the same in any order, so only a candidate
    with three or more ``nonzero`` terms is spread on such a row, ``rows`` at a time."""
    out = terms.sum(axis=2)
    many = np.nonzero(nonzero.sum(axis=2) >= 3)
    if len(many[0]):
        t, c = terms[many], cols[many]  # (N, S)
        sums = np.empty(len(t))
        for s0 in range(0, len(t), rows):
            tt, cc = t[s0 : s0 + rows], c[s0 : s0 + rows]
            dense = np.zeros((len(tt), width))
            used = cc >= 0
            at = np.broadcast_to(np.arange(len(tt))[:, None], cc.shape)
            dense[at[used], position[cc[used]]] = tt[used]
            sums[s0 : s0 + rows] = dense.sum(axis=1)
        out[many] = sums
    return out


# The candidate pool one call of nnfb.advice.select holds at once (an estimate of its arrays, see strokes_per_block).
_SELECT_BYTES = 2**30


def strokes_per_block(
    n_changeable: int, n_derived: int, max_changes: int, grid_size: int, refine: int, beam: int
) -> int:
    """How many strokes :func:`nnfb.advice.select` takes at once so that their candidate pool stays within _SELECT_BYTES.

    An upper estimate, per stroke: the line search's candidates (grid + refined values of every metric) and each
    extension's (beam × metrics × grid), each with its columns, values and typicalities (24 bytes a slot) and its
    margin, quality, size, key and allowed flag (≈ 40 bytes), twice (the blocks and the pool joined from them).
    The six-metric tables (≈ 15 KB a stroke at C = 1) and 40 metrics at C ≤ 2 never split NNFB's chunk of 2,048
    strokes; 40 metrics at C = 3 take 1,536 at a time, 2,000 metrics at C = 1 208.
    """
    refine = refine if grid_size > 1 else 0
    per_stroke = n_changeable * (grid_size + refine) * (24 * (1 + n_derived) + 40)
    for c in range(2, max_changes + 1):
        per_stroke += beam * n_changeable * grid_size * (24 * (c + n_derived) + 40)
    per_block = max(1, _SELECT_BYTES // max(1, 2 * per_stroke))
    # In whole chunks of the network's rating (Network.margins_at), where a block can be that large: each chunk's
    # float32 products are then those of the unsplit call, to the last bit.
    return per_block - per_block % RATING_CHUNK if per_block >= RATING_CHUNK else per_block


def alternatives_of(
    pool: Pool, score: np.ndarray, improves: np.ndarray, pick: np.ndarray, any_improves: np.ndarray, limit: int = 3
) -> list[list[tuple[np.ndarray, float]]]:
    """Per stroke, the best candidate of each other set of changed metrics (up to ``limit``), best first."""
    n = pool.x0.shape[0]
    rows = np.arange(n)
    own = pool.keys[pick, rows]
    valid = improves & (pool.keys != own[None])
    masked = np.where(valid, score, -np.inf)
    out: list[list[tuple[np.ndarray, float]]] = [[] for _ in range(n)]
    for _ in range(limit):
        k = masked.argmax(axis=0)
        found = np.isfinite(masked[k, rows]) & any_improves
        if not found.any():
            break
        strokes = np.flatnonzero(found)
        targets = pool.rows(k[strokes], strokes)
        for t, i in enumerate(strokes):
            out[i].append((targets[t], float(pool.margin[k[i], i])))
        # Every candidate with the metric set just taken is done for that stroke.
        taken = np.where(found, pool.keys[k, rows], -1)
        masked = np.where(pool.keys == taken[None], -np.inf, masked)
    return out
