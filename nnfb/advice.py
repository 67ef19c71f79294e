"""Choosing the advice: a target experts actually use, the smallest change that gets there, and the truth.

Everything here works in scaled units on a network's weights and on the experts' quantile table; it knows nothing
about files, sentences or methods (:mod:`nnfb.methods.nnfb` drives it, :mod:`nnfb.feedback` words it). What a
candidate is rated with — the network's margins, the experts' profile, the drivers — is in
:mod:`nnfb.advice_scoring` (re-exported here); how candidates are kept (the columns each changes, not whole
strokes) and the rules that allow and rate a block of them are in :mod:`nnfb.advice_candidates`.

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
from dataclasses import dataclass, fields

import numpy as np

from nnfb.advice_candidates import (
    Block,
    Pool,
    Rules,
    WholeNumbers,
    alternatives_of,
    consequences_of_slots,
    strokes_per_block,
    sum_as_every,
    sum_in_column_order,
    typicality_of_slots,
)
from nnfb.advice_scoring import ExpertProfile, Network, confidence, drivers, log_confidence, ndtri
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
    dependants = np.zeros((m, m), dtype=bool) if dependants is None else np.asarray(dependants, dtype=bool)
    per_block = strokes_per_block(
        int(changeable.sum()), int(dependants.any(axis=0).sum()), max_changes, settings.grid_size, settings.refine,
        settings.beam,
    )  # fmt: skip
    if n > per_block:
        # Each stroke's choice is its own, so strokes are taken a block at a time: the candidate pool of a block
        # fits _SELECT_BYTES whatever the number of metrics (2,000 metrics: ≈ 5 MB a stroke at C = 1).
        parts = []
        for start in range(0, n, per_block):
            part = slice(start, start + per_block)
            parts.append(
                select(
                    network, x0[part], lower[part], upper[part], changeable, max_changes, profile, settings,
                    consequences=consequences, dependants=dependants, frozen_derived=frozen_derived,
                    extra_values=None if extra_values is None else np.asarray(extra_values)[:, part],
                    min_change=min_change, whole=whole, alternatives=alternatives,
                )
            )  # fmt: skip
        return _joined(parts)
    apply = consequences or (lambda base, cand: cand)
    derived = dependants.any(axis=0)
    frozen_derived = np.zeros(m, dtype=bool) if frozen_derived is None else np.asarray(frozen_derived, dtype=bool)
    fixed = ~changeable & ~derived
    rules = Rules(
        x0, lower, upper, changeable, frozen_derived | fixed, max_changes, min_change, profile, settings.plausibility
    )
    base_margin = network.margin(x0)
    rounding = None if whole is None else WholeNumbers(*whole, x0, lower, upper, min_change)
    # With relations every candidate keeps every derived column: recomputing them may leave a last-digit trace
    # even where no input moved, and the target is the candidate as the consequences left it.
    kept_derived = [int(d) for d in np.flatnonzero(derived)]
    rows = np.arange(n)

    def evaluate(values: np.ndarray | None, j: int | None) -> Block:
        """Score the candidates that set metric ``j`` to ``values`` (K, n) (no metric: the stroke itself)."""
        cols = [] if j is None else [j]
        moved = sorted(set(cols) | {int(d) for c in cols for d in np.flatnonzero(dependants[c])})
        if derived.any():
            cands = np.repeat(x0[None], 1 if values is None else len(values), axis=0)
            if j is not None:
                cands[:, :, j] = values
            if rounding is not None:
                cands = rounding.on_strokes(cands, cols)
            cands = apply(x0, cands)
            sub = cands[:, :, moved]
            stored = sorted(set(moved) | set(kept_derived))
            vals = cands[:, :, stored]
        else:
            assert values is not None and j is not None  # without derived metrics, moved == [j]
            value = values if rounding is None else rounding.snap(values, j)
            sub = value[:, :, None]
            stored, vals = moved, sub
        margin = network.margins_at(x0, moved, sub)
        ok, quality, size, keys = rules.rate(moved, sub, margin)
        cols_of = np.broadcast_to(np.asarray(stored, dtype=np.int64), vals.shape)
        return Block(cols_of, vals, margin, quality, size, ok, keys)

    fractions = np.linspace(0.0, 1.0, settings.grid_size)
    blocks: list[Block] = []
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
                Block(
                    empty.astype(np.int64), empty, margin, log_confidence(margin), np.zeros((1, n)),
                    np.zeros((1, n), dtype=bool), np.zeros((1, n), dtype=np.int64),
                )
            )  # fmt: skip
    # Multi-metric candidates: extend the best `beam` candidates by one more metric's grid, C − 1 times.
    frontier = Pool(blocks, x0) if max_changes > 1 else None  # the singles as one pool, for the first extension
    every = [int(j) for j in np.flatnonzero(changeable | derived)]
    position = np.full(m, -1, dtype=np.int64)
    position[every] = np.arange(len(every))
    names = [int(j) for j in np.flatnonzero(changeable)]

    G, J = len(fractions), len(names)
    if max_changes > 1:  # the extension's grid: not built for C = 1, the default
        new = np.repeat(np.asarray(names, dtype=np.int64), G)  # extension candidate k sets metric new[k] ...
        grid = lower[None, :, names] + fractions[:, None, None] * (upper[:, names] - lower[:, names])[None]
        value = np.moveaxis(grid, 2, 0).reshape(J * G, n)  # ... to value[k], with typicality typical_new[k]
        typical_new = np.empty_like(value)
        if rounding is not None:
            for q, metric in enumerate(names):
                part = slice(q * G, (q + 1) * G)
                value[part] = rounding.snap(value[part], metric)
        by_metric = np.moveaxis(value.reshape(J, G, n), 0, 2)  # (G, n, J): one typicality call for them all
        typical_new[:] = np.moveaxis(profile.typicality_of(by_metric, names), 2, 0).reshape(J * G, n)

    def extension(
        cols: np.ndarray, vals: np.ndarray, start_typical: np.ndarray, keys: np.ndarray, valid: np.ndarray
    ) -> Block:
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
            all_vals, all_typical = consequences_of_slots(
                apply, profile, x0, all_cols, all_vals, all_typical, kept_derived
            )
        changed = (np.abs(all_vals - start) > min_change) & used
        ok, direct = rules.allowed(safe, all_vals, changed)
        ok &= keep
        margin = network.margins_of_slots(x0, all_cols, all_vals)
        # Summed as a whole stroke sums them (see nnfb.advice_candidates): each candidate has its own columns.
        typical = sum_as_every(np.where(changed, all_typical, 0.0), changed, all_cols, position, len(every))
        size = sum_in_column_order(np.abs(all_vals - start) * direct / profile.iqr[safe])
        return Block(all_cols, all_vals, margin, rules.quality(margin, typical), size, ok, rules.keys(direct, safe))

    for _ in range(max_changes - 1):
        assert frontier is not None
        if not names or len(frontier) == 0:
            break
        # The beam is chosen by quality alone, so the candidate set does not depend on λ (see the module docstring).
        masked = np.where(frontier.ok, frontier.quality, -np.inf)
        best = np.argsort(-masked, axis=0, kind="stable")[: settings.beam]  # (B, n)
        starts = [frontier.slots(best[b], rows) for b in range(best.shape[0])]
        cols, vals = np.stack([c for c, _ in starts]), np.stack([v for _, v in starts])  # (B, n, S)
        used = cols >= 0
        vals = np.where(used, vals, x0[rows[None, :, None], np.where(used, cols, 0)])
        if rounding is not None:
            vals = rounding.on_slots(cols, vals)
        typical = typicality_of_slots(profile, cols, vals)
        extended = extension(cols, vals, typical, frontier.keys[best, rows], np.isfinite(masked[best, rows]))
        blocks.append(extended)
        frontier = Pool([extended], x0)
        del extended
    # The pool joins the blocks' ratings and keeps only their candidates' columns and values: dropping the blocks
    # here frees their own ratings before the decision (a third of the selection's peak on a wide table).
    pool, frontier = Pool(blocks, x0), None
    del blocks
    return _decide(pool, base_margin, settings, x0, alternatives)


def _joined(parts: list[Choice]) -> Choice:
    """One :class:`Choice` of the strokes of ``parts``, in order."""
    arrays = {
        field.name: np.concatenate([getattr(part, field.name) for part in parts])
        for field in fields(Choice)
        if field.name != "alternatives"
    }
    return Choice(**arrays, alternatives=[per_stroke for part in parts for per_stroke in part.alternatives])


def _refined(coarse: Block, grid: np.ndarray, points: int) -> np.ndarray:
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
    pool: Pool, base_margin: np.ndarray, settings: AdviceSettings, x0: np.ndarray, with_alternatives: bool = True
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
        alternatives_of(pool, score, improves, pick, any_improves) if with_alternatives else [[] for _ in range(n)]
    )
    return Choice(
        target, target_margin, outcome, reaching, reaching_margin, alternatives, closest_target, closest_margin
    )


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
