"""Choosing the advice: a target experts actually use, the smallest change that gets there, and the truth.

Everything here works in scaled units on a network's weights and on the experts' quantile table; it knows nothing
about files, sentences or methods (:mod:`nnfb.methods.nnfb` drives it, :mod:`nnfb.feedback` words it). What a
candidate is rated with — the network's margins, the experts' profile, the drivers — is in
:mod:`nnfb.advice_scoring` (re-exported here).

**Candidates.** For every mutable, non-derived metric, a line search along its advice range: a coarse grid, then
finer values around its best point (see :class:`AdviceSettings`), plus any values the caller proposes. For C ≥ 2, the best ``beam`` candidates are each extended by another metric's grid, C − 1 times. Every
candidate has its derived metrics recomputed (:class:`~nnfb.relations.Relations`); one whose consequence leaves
the advice range, or moves a frozen metric, is not allowed.

**Score** of a candidate x′ of a stroke x::

    log H(x′) + β · Σ typicality(x′_j) − λ · Σ |x′_j − x_j| / IQR_j

over the changed metrics j (consequences count in typicality, not in size). ``H`` is the network's calibrated
confidence; ``typicality`` is −z²/2 where z is the value's normal score among the experts' values of that
metric — 0 at the experts' median, −2 at their 2.5th or 97.5th percentile. It keeps a target inside what experts
do rather than on the edge of the range, where the network's extrapolated confidence is highest but other models
disagree. The size is in units of the experts' inter-quartile range, so λ means the same for every metric and
data set. The candidate set does not depend on λ, so raising λ can only make the chosen change smaller (the
argmax of f − λ·g has a non-increasing g).

**Outcome.** ``reached``: the chosen target's H ≥ the novice threshold. ``smaller_preferred``: λ chose a change
that does not reach although a larger allowed one does (that one is reported). ``not_reached``: no allowed change
of at most C metrics reaches; the target is the best attempt (highest log H + β·typicality) at λ = 0, and with
λ > 0 the best step by the full score (the closest attempt is then reported as well). ``no_change``: no allowed change raises
H at all.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from nnfb.advice_scoring import ExpertProfile, Network, confidence, drivers, log_confidence, ndtri
from nnfb.ranges import nearest_whole_numbers
from nnfb.results import NOVICE_THRESHOLD

_MARGIN_FLOOR = float(np.log(NOVICE_THRESHOLD / (1 - NOVICE_THRESHOLD)))  # the margin at which H = threshold


@dataclass(frozen=True)
class AdviceSettings:
    """The selection's knobs: ``lam`` (preference for small changes), ``plausibility`` (β), the line search's
    coarse ``grid_size`` and its ``refine`` points, and the ``beam`` of the multi-metric extension.

    The line search rates ``grid_size`` evenly spaced values of each metric, then ``refine`` more between the
    neighbours of its best one (by quality, so the candidates stay independent of λ): 12 + 8 values find the
    same targets as 32 evenly spaced ones at about 60 % of the cost.
    """

    lam: float = 0.0
    plausibility: float = 0.1
    grid_size: int = 12
    refine: int = 8
    beam: int = 3


@dataclass(frozen=True, eq=False)
class Choice:
    """The selection's answer for n strokes (scaled units)."""

    target: np.ndarray  # (n, m) the suggested stroke (consequences applied)
    margin: np.ndarray  # (n,) the network's calibrated margin at the target
    outcome: np.ndarray  # (n,) "reached" | "smaller_preferred" | "not_reached" | "no_change"
    reaching: np.ndarray  # (n, m) for smaller_preferred: the best allowed target that reaches; else NaN
    reaching_margin: np.ndarray  # (n,)
    alternatives: list[list[tuple[np.ndarray, float]]]  # per stroke: (target, margin) of other metric sets
    # (n, m) for not_reached where λ chose a smaller step than the closest attempt: that attempt; else NaN
    closest: np.ndarray
    closest_margin: np.ndarray  # (n,)


@dataclass(frozen=True, eq=False)
class _Block:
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


class _Pool:
    """Blocks of candidates one after another, as one candidate axis: the (K, n) arrays joined, the candidates
    themselves built as whole strokes only for the ones asked for (:meth:`rows`)."""

    def __init__(self, blocks: list[_Block], x0: np.ndarray) -> None:
        self.blocks = blocks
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
        width = max(block.cols.shape[2] for block in self.blocks)
        cols = np.full((len(index), width), -1, dtype=np.int64)
        vals = np.zeros((len(index), width))
        which = np.searchsorted(self.offsets, index, side="right") - 1
        for b in np.unique(which):
            block, start = self.blocks[b], self.offsets[b]
            here = np.flatnonzero(which == b)
            S = block.cols.shape[2]
            if S:
                local = index[here] - start
                # unused slots first, so that the columns stay ascending
                cols[here, width - S :] = block.cols[local, rows[here]]
                vals[here, width - S :] = block.vals[local, rows[here]]
        return cols, vals

    def rows(self, index: np.ndarray, rows: np.ndarray) -> np.ndarray:
        """Candidates ``index`` of strokes ``rows`` as whole strokes (N, m)."""
        cols, vals = self.slots(index, rows)
        out = self.x0[rows].copy()
        used = cols >= 0
        at = np.broadcast_to(np.arange(len(index))[:, None], cols.shape)
        out[at[used], cols[used]] = vals[used]
        return out


def select(
    network: Network,
    x0: np.ndarray,
    lower: np.ndarray,
    upper: np.ndarray,
    changeable: np.ndarray,
    max_changes: int,
    profile: ExpertProfile,
    settings: AdviceSettings,
    *,
    consequences: Callable[[np.ndarray, np.ndarray], np.ndarray] | None = None,
    dependants: np.ndarray | None = None,
    frozen_derived: np.ndarray | None = None,
    extra_values: np.ndarray | None = None,
    min_change: float = 1e-9,
    whole: tuple[np.ndarray, np.ndarray, np.ndarray] | None = None,
    alternatives: bool = True,
) -> Choice:
    """The advice for strokes ``x0`` (n, m, scaled) within per-stroke bounds ``lower``/``upper`` (n, m).

    ``changeable`` (m,) marks metrics a suggestion may set directly (mutable, not frozen, not derived).
    ``consequences(x0, candidates) -> candidates`` recomputes derived metrics (scaled units); ``dependants``
    (m, m) says which derived column each column moves; ``frozen_derived`` (m,) marks derived metrics that must
    not move (a change that would move one is not allowed). Any other metric never changes. ``extra_values``
    (E, n, m) are more values to try for each metric (e.g. the points of NNFB's path), checked like the grid's.
    ``whole`` = (mask (m,), minimum (m,), span (m,)) of the scaler: the metrics it marks (counts, zoom steps) are
    only ever set to whole numbers in original units, inside their bounds. ``alternatives=False`` leaves
    :attr:`Choice.alternatives` empty (the targets are the same; a caller that needs only them saves the search).

    A candidate is kept as the columns it changes (and the derived ones), not as a whole stroke, so the cost grows
    with the number of metrics m, not with m²; a table with relations builds whole strokes for
    ``consequences``, a block at a time.
    """
    n, m = x0.shape
    changeable = np.asarray(changeable, dtype=bool)
    apply = consequences or (lambda base, cand: cand)
    dependants = np.zeros((m, m), dtype=bool) if dependants is None else np.asarray(dependants, dtype=bool)
    derived = dependants.any(axis=0)
    frozen_derived = np.zeros(m, dtype=bool) if frozen_derived is None else np.asarray(frozen_derived, dtype=bool)
    fixed = ~changeable & ~derived
    bits = (1 << np.arange(m)).astype(np.int64)
    base_margin = network.margin(x0)
    # With relations every candidate keeps every derived column: recomputing them may leave a last-digit trace
    # even where no input moved, and the target is the candidate as the consequences left it.
    kept_derived = [int(d) for d in np.flatnonzero(derived)]
    rows = np.arange(n)

    def evaluate(values: np.ndarray | None, j: int | None) -> _Block:
        """Score the candidates that set metric ``j`` to ``values`` (K, n) (no metric: the stroke itself)."""
        cols = [] if j is None else [j]
        moved = sorted(set(cols) | {int(d) for c in cols for d in np.flatnonzero(dependants[c])})
        if derived.any():
            cands = np.repeat(x0[None], 1 if values is None else len(values), axis=0)
            if j is not None:
                cands[:, :, j] = values
            if whole is not None:
                cands = _whole_numbers(cands, cols, x0, lower, upper, whole, min_change)
            cands = apply(x0, cands)
            sub = cands[:, :, moved]
            stored = sorted(set(moved) | set(kept_derived))
            vals = cands[:, :, stored]
        else:
            assert values is not None and j is not None  # without derived metrics, moved == [j]
            value = values if whole is None else _snap(values, j, x0, lower, upper, whole, min_change)
            sub = value[:, :, None]
            stored, vals = moved, sub
        start = x0[None][:, :, moved]
        changed = np.abs(sub - start) > min_change
        inside = (sub >= lower[None][:, :, moved] - 1e-9) & (sub <= upper[None][:, :, moved] + 1e-9)
        ok = (~changed | inside).all(axis=2)
        ok &= ~(changed & (frozen_derived | fixed)[moved][None, None, :]).any(axis=2)
        direct = changed & changeable[moved][None, None, :]
        count = direct.sum(axis=2)
        ok &= (count >= 1) & (count <= max_changes)
        margin = network.margins_at(x0, moved, sub)
        typical = np.where(changed, profile.typicality_of(sub, moved), 0.0).sum(axis=2)
        size = (np.abs(sub - start) * direct / profile.iqr[moved][None, None, :]).sum(axis=2)
        quality = log_confidence(margin) + settings.plausibility * typical
        keys = (direct * bits[moved][None, None, :]).sum(axis=2)
        cols_of = np.broadcast_to(np.asarray(stored, dtype=np.int64), vals.shape)
        return _Block(cols_of, vals, margin, quality, size, ok, keys)

    fractions = np.linspace(0.0, 1.0, settings.grid_size)
    blocks: list[_Block] = []
    for j in np.flatnonzero(changeable):
        values = lower[None, :, j] + fractions[:, None] * (upper[:, j] - lower[:, j])[None]  # (G, n)
        if extra_values is not None and len(extra_values):
            proposed = np.clip(
                np.asarray(extra_values, dtype=np.float64)[:, :, j], lower[None, :, j], upper[None, :, j]
            )
            values = np.concatenate([values, proposed])
        coarse = evaluate(values, int(j))
        blocks.append(coarse)
        if settings.refine > 0 and settings.grid_size > 1:
            blocks.append(evaluate(_refined(coarse, values[: settings.grid_size], settings.refine), int(j)))
    if not blocks:
        if derived.any():
            blocks.append(evaluate(None, None))
        else:
            # Nothing may change: the stroke itself, not allowed (it changes nothing).
            empty = np.zeros((1, n, 0))
            margin = base_margin[None].copy()
            blocks.append(
                _Block(
                    empty.astype(np.int64), empty, margin, log_confidence(margin), np.zeros((1, n)),
                    np.zeros((1, n), dtype=bool), np.zeros((1, n), dtype=np.int64),
                )
            )  # fmt: skip
    # Multi-metric candidates: extend the best `beam` candidates by one more metric's grid, C − 1 times.
    frontier = _Pool(blocks, x0)
    every = [int(j) for j in np.flatnonzero(changeable | derived)]
    position = np.full(m, -1, dtype=np.int64)
    position[every] = np.arange(len(every))
    names = [int(j) for j in np.flatnonzero(changeable)]

    G, J = len(fractions), len(names)
    new = np.repeat(np.asarray(names, dtype=np.int64), G)  # extension candidate k sets metric new[k] ...
    grid = lower[None, :, names] + fractions[:, None, None] * (upper[:, names] - lower[:, names])[None]
    value = np.moveaxis(grid, 2, 0).reshape(J * G, n)  # ... to value[k], with typicality typical_new[k]
    typical_new = np.empty_like(value)
    if max_changes > 1:
        if whole is not None:
            for q, metric in enumerate(names):
                part = slice(q * G, (q + 1) * G)
                value[part] = _snap(value[part], metric, x0, lower, upper, whole, min_change)
        by_metric = np.moveaxis(value.reshape(J, G, n), 0, 2)  # (G, n, J): one typicality call for them all
        typical_new[:] = np.moveaxis(profile.typicality_of(by_metric, names), 2, 0).reshape(J * G, n)

    def extension(
        cols: np.ndarray, vals: np.ndarray, start_typical: np.ndarray, keys: np.ndarray, valid: np.ndarray
    ) -> _Block:
        """The candidates (one per metric not yet changed, on its grid) extending each of B starts
        ``cols``/``vals`` (B, n, S) of every stroke (their typicality ``start_typical``); ``keys``/``valid``
        (B, n): the starts' metrics and whether a start is allowed. One block of B·K candidates, start by start
        (the blocks of the starts one after another), so that one stroke pays the bookkeeping once, not B times."""
        B, S = cols.shape[0], cols.shape[2]
        K = J * G
        # A metric already changed, or a start that is not allowed, gives no new candidate (not allowed).
        keep = (((keys[:, None] >> new[None, :, None]) & 1 == 0) & valid[:, None]).reshape(B * K, n)
        starts = np.broadcast_to(cols[:, None], (B, K, n, S))
        slot = (B, K, n, 1)
        all_cols = np.concatenate(
            [np.where(starts == new[None, :, None, None], -1, starts), np.broadcast_to(new[None, :, None, None], slot)],
            axis=3,
        ).reshape(B * K, n, S + 1)
        all_vals = np.concatenate(
            [np.broadcast_to(vals[:, None], starts.shape), np.broadcast_to(value[None, ..., None], slot)], axis=3
        ).reshape(B * K, n, S + 1)
        all_typical = np.concatenate(
            [
                np.broadcast_to(start_typical[:, None], starts.shape),
                np.broadcast_to(typical_new[None, ..., None], slot),
            ],
            axis=3,
        ).reshape(B * K, n, S + 1)
        order = np.argsort(all_cols, axis=2, kind="stable")
        all_cols = np.take_along_axis(all_cols, order, axis=2)
        all_vals = np.take_along_axis(all_vals, order, axis=2)
        all_typical = np.take_along_axis(all_typical, order, axis=2)
        used = all_cols >= 0
        safe = np.where(used, all_cols, 0)
        start = x0[rows[None, :, None], safe]
        all_vals = np.where(used, all_vals, start)
        if derived.any():
            all_vals, all_typical = _consequences_of_slots(
                apply, profile, x0, all_cols, all_vals, all_typical, kept_derived
            )
        changed = (np.abs(all_vals - start) > min_change) & used
        r = rows[None, :, None]
        inside = (all_vals >= lower[r, safe] - 1e-9) & (all_vals <= upper[r, safe] + 1e-9)
        ok = (~changed | inside).all(axis=2)
        ok &= ~(changed & (frozen_derived | fixed)[safe]).any(axis=2)
        direct = changed & changeable[safe]
        count = direct.sum(axis=2)
        ok &= (count >= 1) & (count <= max_changes) & keep
        margin = network.margins_of_slots(x0, all_cols, all_vals)
        typical = _sum_as_every(np.where(changed, all_typical, 0.0), changed, all_cols, position, len(every))
        size = _sum_in_column_order(np.abs(all_vals - start) * direct / profile.iqr[safe])
        quality = log_confidence(margin) + settings.plausibility * typical
        keys_of = (direct * bits[safe]).sum(axis=2)
        return _Block(all_cols, all_vals, margin, quality, size, ok, keys_of)

    for _ in range(max_changes - 1):
        if not names or len(frontier) == 0:
            break
        # The beam is chosen by quality alone, so the candidate set does not depend on λ (see the module docstring).
        masked = np.where(frontier.ok, frontier.quality, -np.inf)
        best = np.argsort(-masked, axis=0, kind="stable")[: settings.beam]  # (B, n)
        starts = [frontier.slots(best[b], rows) for b in range(best.shape[0])]
        cols, vals = np.stack([c for c, _ in starts]), np.stack([v for _, v in starts])  # (B, n, S)
        used = cols >= 0
        vals = np.where(used, vals, x0[rows[None, :, None], np.where(used, cols, 0)])
        if whole is not None:
            vals = _snap_slots(cols, vals, x0, lower, upper, whole, min_change)
        typical = _typicality_of_slots(profile, cols, vals)
        extended = extension(cols, vals, typical, frontier.keys[best, rows], np.isfinite(masked[best, rows]))
        blocks.append(extended)
        frontier = _Pool([extended], x0)
    return _decide(_Pool(blocks, x0), base_margin, settings, x0, alternatives)


def _snap(
    values: np.ndarray,
    j: int,
    x0: np.ndarray,
    lower: np.ndarray,
    upper: np.ndarray,
    whole: tuple[np.ndarray, np.ndarray, np.ndarray],
    min_change: float,
) -> np.ndarray:
    """``values`` (K, n) of metric ``j`` with every changed one rounded to a whole number in original units
    within the stroke's bounds, if ``whole`` marks ``j`` (see :func:`_whole_numbers`)."""
    mask, minimum, span = whole
    if not mask[j]:
        return values
    changed = np.abs(values - x0[None, :, j]) > min_change
    snapped, _ = nearest_whole_numbers(
        minimum[j] + values * span[j], minimum[j] + lower[:, j] * span[j], minimum[j] + upper[:, j] * span[j]
    )
    return np.where(changed, (snapped - minimum[j]) / span[j], values)


def _whole_numbers(
    cands: np.ndarray,
    cols: list[int],
    x0: np.ndarray,
    lower: np.ndarray,
    upper: np.ndarray,
    whole: tuple[np.ndarray, np.ndarray, np.ndarray],
    min_change: float,
) -> np.ndarray:
    """``cands`` with every changed value of a whole-number metric among ``cols`` rounded to a whole number in
    original units, within the stroke's bounds (the nearest whole number inside them; none inside: the rounded
    value, which the bounds check then refuses)."""
    columns = [j for j in cols if whole[0][j]]
    if not columns:
        return cands
    cands = cands.copy()
    for j in columns:
        cands[:, :, j] = _snap(cands[:, :, j], j, x0, lower, upper, whole, min_change)
    return cands


def _snap_slots(
    cols: np.ndarray,
    vals: np.ndarray,
    x0: np.ndarray,
    lower: np.ndarray,
    upper: np.ndarray,
    whole: tuple[np.ndarray, np.ndarray, np.ndarray],
    min_change: float,
) -> np.ndarray:
    """:func:`_snap` on slot values ``vals`` (B, n, S) of columns ``cols`` (B, n, S) of the strokes ``x0``."""
    vals = vals.copy()
    for j in np.unique(cols[cols >= 0]):
        if whole[0][j]:
            for s in range(cols.shape[2]):
                here = cols[:, :, s] == j
                if here.any():
                    snapped = _snap(vals[:, :, s], int(j), x0, lower, upper, whole, min_change)
                    vals[:, :, s] = np.where(here, snapped, vals[:, :, s])
    return vals


def _typicality_of_slots(profile: ExpertProfile, cols: np.ndarray, vals: np.ndarray) -> np.ndarray:
    """Typicality of slot values ``vals`` of columns ``cols`` (any shape; −1 unused: 0)."""
    out = np.zeros(vals.shape)
    for j in np.unique(cols[cols >= 0]):
        where = cols == j
        out[where] = profile.typicality_of(vals[where][:, None], [int(j)])[:, 0]
    return out


def _consequences_of_slots(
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
    typical = typical.copy()
    for d in derived:
        where = cols == d
        typical[where] = profile.typicality_of(vals[where][:, None], [d])[:, 0]
    return vals, typical


# A candidate's typicality and size are sums over the metrics it moves, in an order that decides their last
# digit once three or more terms are added. Both are the sums a candidate built as a whole stroke gets (a row
# over every metric, zeros where nothing moved), so that the scores, and with them every tie, are the same
# numbers whichever way the candidates are kept: numpy adds a contiguous row of typicality terms pairwise
# (_sum_as_every), and the sizes, taken from columns of whole strokes, one metric after another in column
# order (_sum_in_column_order).


def _sum_in_column_order(terms: np.ndarray) -> np.ndarray:
    """Σ over the slots of ``terms`` (K, n, S), one slot after another (ascending columns; an unused slot adds 0)."""
    out = np.zeros(terms.shape[:2])
    for s in range(terms.shape[2]):
        out += terms[:, :, s]
    return out


def _sum_as_every(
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


def _refined(coarse: _Block, grid: np.ndarray, points: int) -> np.ndarray:
    """``points`` values (points, n) of the block's metric between the neighbours of each stroke's best coarse
    grid value ``grid`` (G, n) (by quality among allowed candidates)."""
    G, n = grid.shape
    quality = np.where(coarse.ok[:G], coarse.quality[:G], -np.inf)
    best = quality.argmax(axis=0)
    rows = np.arange(n)
    low = grid[np.maximum(best - 1, 0), rows]
    high = grid[np.minimum(best + 1, G - 1), rows]
    # Interior points only: the coarse grid has the ends already.
    fractions = np.linspace(0.0, 1.0, points + 2)[1:-1]
    return low[None] + fractions[:, None] * (high - low)[None]


def _decide(
    pool: _Pool, base_margin: np.ndarray, settings: AdviceSettings, x0: np.ndarray, with_alternatives: bool = True
) -> Choice:
    n, m = x0.shape
    rows = np.arange(n)
    improves = pool.ok & (pool.margin > base_margin[None] + 1e-9)
    reaches = improves & (pool.margin >= _MARGIN_FLOOR)
    # Ties (a flat network far from the data) go to the smaller change.
    score = np.where(improves, pool.quality - settings.lam * pool.size - 1e-9 * pool.size, -np.inf)
    best = score.argmax(axis=0)
    reach_best = np.where(reaches, score, -np.inf).argmax(axis=0)
    any_improves = np.asarray(improves.any(axis=0))  # an array (numpy's stubs allow a scalar)
    any_reaches = reaches.any(axis=0)
    # The preference for small changes (λ > 0) may pick a change that does not reach expert, but only if it
    # really is smaller than the best one that does. So the size chosen is min(size(best), size(reach_best)),
    # both non-increasing in λ: raising λ never makes a suggestion larger.
    switch = any_reaches & ((settings.lam == 0) | (pool.size[reach_best, rows] <= pool.size[best, rows]))
    best = np.where(switch, reach_best, best)
    # Nothing reaches: at λ = 0 the target is the best attempt (confidence and plausibility: the edge of the range,
    # where the network's confidence is highest, is rarely where experts are). With λ > 0 it is the best step by
    # the same score as everywhere else — a preference for small changes applies to a stroke no single change
    # fixes too (otherwise λ leaves every such stroke's advice as it is) — and the closest attempt is reported.
    closest = np.where(improves, pool.quality, -np.inf).argmax(axis=0)
    pick = np.where(any_reaches, best, closest if settings.lam == 0 else best)
    target = np.where(any_improves[:, None], pool.rows(pick, rows), x0)
    target_margin = np.where(any_improves, pool.margin[pick, rows], base_margin)
    outcome = np.where(
        ~any_improves,
        "no_change",
        np.where(reaches[pick, rows], "reached", np.where(any_reaches, "smaller_preferred", "not_reached")),
    )
    reaching = np.full((n, m), np.nan)
    reaching_margin = np.full(n, np.nan)
    smaller = outcome == "smaller_preferred"
    reaching[smaller] = pool.rows(reach_best[smaller], rows[smaller])
    reaching_margin[smaller] = pool.margin[reach_best[smaller], rows[smaller]]
    smaller_step = (outcome == "not_reached") & (pick != closest)
    closest_target = np.full((n, m), np.nan)
    closest_margin = np.full(n, np.nan)
    closest_target[smaller_step] = pool.rows(closest[smaller_step], rows[smaller_step])
    closest_margin[smaller_step] = pool.margin[closest[smaller_step], rows[smaller_step]]
    alternatives = (
        _alternatives(pool, score, improves, pick, any_improves) if with_alternatives else [[] for _ in range(n)]
    )
    return Choice(
        target, target_margin, outcome, reaching, reaching_margin, alternatives, closest_target, closest_margin
    )


def _alternatives(
    pool: _Pool, score: np.ndarray, improves: np.ndarray, pick: np.ndarray, any_improves: np.ndarray, limit: int = 3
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


__all__ = [
    "AdviceSettings",
    "Choice",
    "ExpertProfile",
    "Network",
    "confidence",
    "drivers",
    "log_confidence",
    "ndtri",
    "select",
]
