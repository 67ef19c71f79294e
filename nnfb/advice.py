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
class _Scored:
    """A block of candidates and what the selection needs of each: arrays of shape (K, n) (cands: (K, n, m))."""

    cands: np.ndarray
    margin: np.ndarray
    quality: np.ndarray
    size: np.ndarray
    ok: np.ndarray
    keys: np.ndarray  # which metrics each candidate changes directly, as a bit mask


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

    def evaluate(cands: np.ndarray, cols: list[int]) -> _Scored:
        """Score a block whose candidates differ from x0 only in ``cols`` (plus the derived ones they move)."""
        if whole is not None:
            cands = _whole_numbers(cands, cols, x0, lower, upper, whole, min_change)
        moved = sorted(set(cols) | {int(d) for c in cols for d in np.flatnonzero(dependants[c])})
        if derived.any():
            cands = apply(x0, cands)
        sub = cands[:, :, moved]
        start = x0[None][:, :, moved]
        changed = np.abs(sub - start) > min_change
        inside = (sub >= lower[None][:, :, moved] - 1e-9) & (sub <= upper[None][:, :, moved] + 1e-9)
        ok = (~changed | inside).all(axis=2)
        ok &= ~(changed & (frozen_derived | fixed)[moved][None, None, :]).any(axis=2)
        direct = changed & changeable[moved][None, None, :]
        count = direct.sum(axis=2)
        ok &= (count >= 1) & (count <= max_changes)
        margin = network.margins(x0, cands, cols=moved)
        typical = np.where(changed, profile.typicality_of(sub, moved), 0.0).sum(axis=2)
        size = (np.abs(sub - start) * direct / profile.iqr[moved][None, None, :]).sum(axis=2)
        quality = log_confidence(margin) + settings.plausibility * typical
        keys = (direct * bits[moved][None, None, :]).sum(axis=2)
        return _Scored(cands, margin, quality, size, ok, keys)

    fractions = np.linspace(0.0, 1.0, settings.grid_size)
    blocks: list[_Scored] = []
    for j in np.flatnonzero(changeable):
        values = lower[None, :, j] + fractions[:, None] * (upper[:, j] - lower[:, j])[None]  # (G, n)
        if extra_values is not None and len(extra_values):
            proposed = np.clip(
                np.asarray(extra_values, dtype=np.float64)[:, :, j], lower[None, :, j], upper[None, :, j]
            )
            values = np.concatenate([values, proposed])
        block = np.repeat(x0[None], len(values), axis=0)
        block[:, :, j] = values
        coarse = evaluate(block, [int(j)])
        blocks.append(coarse)
        if settings.refine > 0 and settings.grid_size > 1:
            blocks.append(
                evaluate(_refined(coarse, values[: settings.grid_size], int(j), settings.refine, x0), [int(j)])
            )
    if not blocks:
        blocks.append(evaluate(x0[None].copy(), []))
    # Multi-metric candidates: extend the best `beam` candidates by one more metric's grid, C − 1 times.
    frontier = _join(blocks)
    every = [int(j) for j in np.flatnonzero(changeable | derived)]
    for _ in range(max_changes - 1):
        extended = _extend(frontier, settings, changeable, lower, upper, fractions, x0)
        if extended is None:
            break
        frontier = evaluate(extended, every)
        blocks.append(frontier)
    return _decide(_join(blocks), base_margin, settings, x0, alternatives)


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
    mask, minimum, span = whole
    columns = [j for j in cols if mask[j]]
    if not columns:
        return cands
    cands = cands.copy()
    for j in columns:
        values = cands[:, :, j]
        changed = np.abs(values - x0[None, :, j]) > min_change
        snapped, _ = nearest_whole_numbers(
            minimum[j] + values * span[j], minimum[j] + lower[:, j] * span[j], minimum[j] + upper[:, j] * span[j]
        )
        cands[:, :, j] = np.where(changed, (snapped - minimum[j]) / span[j], values)
    return cands


def _refined(coarse: _Scored, grid: np.ndarray, j: int, points: int, x0: np.ndarray) -> np.ndarray:
    """``points`` values of metric ``j`` between the neighbours of each stroke's best coarse grid value (by
    quality among allowed candidates), as a block of candidates (points, n, m)."""
    G, n = grid.shape
    quality = np.where(coarse.ok[:G], coarse.quality[:G], -np.inf)
    best = quality.argmax(axis=0)
    rows = np.arange(n)
    low = grid[np.maximum(best - 1, 0), rows]
    high = grid[np.minimum(best + 1, G - 1), rows]
    # Interior points only: the coarse grid has the ends already.
    fractions = np.linspace(0.0, 1.0, points + 2)[1:-1]
    block = np.repeat(x0[None], points, axis=0)
    block[:, :, j] = low[None] + fractions[:, None] * (high - low)[None]
    return block


def _join(blocks: list[_Scored]) -> _Scored:
    if len(blocks) == 1:
        return blocks[0]
    fields = ("cands", "margin", "quality", "size", "ok", "keys")
    return _Scored(*(np.concatenate([getattr(b, f) for b in blocks]) for f in fields))


def _extend(
    frontier: _Scored,
    settings: AdviceSettings,
    changeable: np.ndarray,
    lower: np.ndarray,
    upper: np.ndarray,
    fractions: np.ndarray,
    x0: np.ndarray,
) -> np.ndarray | None:
    """The best ``beam`` allowed candidates of ``frontier`` per stroke, each with one more metric on its grid."""
    K, n, m = frontier.cands.shape
    if K == 0:
        return None
    # The beam is chosen by quality alone, so the candidate set does not depend on λ (see the module docstring).
    masked = np.where(frontier.ok, frontier.quality, -np.inf)
    order = np.argsort(-masked, axis=0, kind="stable")[: settings.beam]  # (B, n)
    rows = np.arange(n)
    out = []
    for b in range(order.shape[0]):
        start = frontier.cands[order[b], rows]  # (n, m)
        keys = frontier.keys[order[b], rows]
        valid = np.isfinite(masked[order[b], rows])
        for j in np.flatnonzero(changeable):
            block = np.repeat(start[None], len(fractions), axis=0)
            block[:, :, j] = lower[None, :, j] + fractions[:, None] * (upper[:, j] - lower[:, j])[None]
            # A metric already changed, or a start that is not allowed, gives no new candidate: x0 stands there
            # (and is discarded, since it changes nothing).
            keep = ((keys >> j) & 1 == 0) & valid
            out.append(np.where(keep[None, :, None], block, x0[None]))
    return np.concatenate(out) if out else None


def _decide(
    pool: _Scored, base_margin: np.ndarray, settings: AdviceSettings, x0: np.ndarray, with_alternatives: bool = True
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
    target = np.where(any_improves[:, None], pool.cands[pick, rows], x0)
    target_margin = np.where(any_improves, pool.margin[pick, rows], base_margin)
    outcome = np.where(
        ~any_improves,
        "no_change",
        np.where(reaches[pick, rows], "reached", np.where(any_reaches, "smaller_preferred", "not_reached")),
    )
    reaching = np.full((n, m), np.nan)
    reaching_margin = np.full(n, np.nan)
    smaller = outcome == "smaller_preferred"
    reaching[smaller] = pool.cands[reach_best[smaller], rows[smaller]]
    reaching_margin[smaller] = pool.margin[reach_best[smaller], rows[smaller]]
    smaller_step = (outcome == "not_reached") & (pick != closest)
    closest_target = np.full((n, m), np.nan)
    closest_margin = np.full(n, np.nan)
    closest_target[smaller_step] = pool.cands[closest[smaller_step], rows[smaller_step]]
    closest_margin[smaller_step] = pool.margin[closest[smaller_step], rows[smaller_step]]
    alternatives = (
        _alternatives(pool, score, improves, pick, any_improves) if with_alternatives else [[] for _ in range(n)]
    )
    return Choice(
        target, target_margin, outcome, reaching, reaching_margin, alternatives, closest_target, closest_margin
    )


def _alternatives(
    pool: _Scored, score: np.ndarray, improves: np.ndarray, pick: np.ndarray, any_improves: np.ndarray, limit: int = 3
) -> list[list[tuple[np.ndarray, float]]]:
    """Per stroke, the best candidate of each other set of changed metrics (up to ``limit``), best first."""
    K, n, m = pool.cands.shape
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
        for i in np.flatnonzero(found):
            out[i].append((pool.cands[k[i], i].copy(), float(pool.margin[k[i], i])))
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
