"""Choosing the advice: a target experts actually use, the smallest change that gets there, and the truth.

Everything here works in scaled units on a network's weights and on the experts' quantile table; it knows nothing
about files, sentences or methods (:mod:`nnfb.methods.nnfb` drives it, :mod:`nnfb.feedback` words it).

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
of at most C metrics reaches; the target is the best attempt (highest log H + β·typicality, independent of λ). ``no_change``: no allowed change raises
H at all.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np

from nnfb.results import NOVICE_THRESHOLD

# Normal scores are clipped at the 0.5th/99.5th percentile: beyond the experts' extremes, all values are atypical.
_Z_CLIP = 0.005
_MARGIN_FLOOR = float(np.log(NOVICE_THRESHOLD / (1 - NOVICE_THRESHOLD)))  # the margin at which H = threshold


def ndtri(p: np.ndarray) -> np.ndarray:
    """The standard normal quantile function (Acklam's rational approximation, relative error < 1.2e-9): numpy
    only, so that rating a stroke never imports scipy."""
    p = np.asarray(p, dtype=np.float64)
    a = (
        -3.969683028665376e01,
        2.209460984245205e02,
        -2.759285104469687e02,
        1.383577518672690e02,
        -3.066479806614716e01,
        2.506628277459239e00,
    )
    b = (
        -5.447609879822406e01,
        1.615858368580409e02,
        -1.556989798598866e02,
        6.680131188771972e01,
        -1.328068155288572e01,
    )
    c = (
        -7.784894002430293e-03,
        -3.223964580411365e-01,
        -2.400758277161838e00,
        -2.549732539343734e00,
        4.374664141464968e00,
        2.938163982698783e00,
    )
    d = (7.784695709041462e-03, 3.224671290700398e-01, 2.445134137142996e00, 3.754408661907416e00)
    low, high = 0.02425, 1 - 0.02425
    out = np.empty_like(p)
    q = np.sqrt(-2 * np.log(np.where(p < low, p, 0.5)))
    tail_low = (((((c[0] * q + c[1]) * q + c[2]) * q + c[3]) * q + c[4]) * q + c[5]) / (
        (((d[0] * q + d[1]) * q + d[2]) * q + d[3]) * q + 1
    )
    q = np.sqrt(-2 * np.log(np.where(p > high, 1 - p, 0.5)))
    tail_high = -(((((c[0] * q + c[1]) * q + c[2]) * q + c[3]) * q + c[4]) * q + c[5]) / (
        (((d[0] * q + d[1]) * q + d[2]) * q + d[3]) * q + 1
    )
    q = p - 0.5
    r = q * q
    central = (
        (((((a[0] * r + a[1]) * r + a[2]) * r + a[3]) * r + a[4]) * r + a[5])
        * q
        / (((((b[0] * r + b[1]) * r + b[2]) * r + b[3]) * r + b[4]) * r + 1)
    )
    out = np.where(p < low, tail_low, np.where(p > high, tail_high, central))
    return out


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
class ExpertProfile:
    """What the selection knows about experts, in scaled units: the quantile table (L, m), median and IQR (m,)."""

    quantiles: np.ndarray
    iqr: np.ndarray
    median: np.ndarray

    @classmethod
    def from_table(cls, table_scaled: np.ndarray) -> ExpertProfile:
        table = np.asarray(table_scaled, dtype=np.float64)
        levels = np.linspace(0, 1, table.shape[0])

        def at(q: float) -> np.ndarray:
            return np.array([np.interp(q, levels, table[:, j]) for j in range(table.shape[1])])

        # A metric experts barely vary gets 1/100 of their whole range as its unit, never zero.
        iqr = np.maximum(at(0.75) - at(0.25), 0.01 * np.maximum(table[-1] - table[0], 1e-6))
        return cls(table, iqr, at(0.5))

    def typicality_of(self, values: np.ndarray, cols: Sequence[int]) -> np.ndarray:
        """−z²/2 of ``values`` whose last axis holds the columns ``cols`` (in that order)."""
        values = np.asarray(values, dtype=np.float64)
        levels = np.linspace(0, 1, self.quantiles.shape[0])
        out = np.empty(values.shape)
        for k, j in enumerate(cols):
            u = np.interp(values[..., k], self.quantiles[:, j], levels)
            out[..., k] = -0.5 * ndtri(np.clip(u, _Z_CLIP, 1 - _Z_CLIP)) ** 2
        return out


@dataclass(frozen=True, eq=False)
class Choice:
    """The selection's answer for n strokes (scaled units)."""

    target: np.ndarray  # (n, m) the suggested stroke (consequences applied)
    margin: np.ndarray  # (n,) the network's calibrated margin at the target
    outcome: np.ndarray  # (n,) "reached" | "smaller_preferred" | "not_reached" | "no_change"
    reaching: np.ndarray  # (n, m) for smaller_preferred: the best allowed target that reaches; else NaN
    reaching_margin: np.ndarray  # (n,)
    alternatives: list[list[tuple[np.ndarray, float]]]  # per stroke: (target, margin) of other metric sets


class Network:
    """Margins of candidate strokes from a two-layer ReLU network's weights (float32 arithmetic for ranking)."""

    def __init__(self, W1: np.ndarray, b1: np.ndarray, w: np.ndarray, c: float, temperature: float = 1.0) -> None:
        self.W1T = np.ascontiguousarray(np.asarray(W1, dtype=np.float32).T)  # (m, H)
        self.b1 = np.asarray(b1, dtype=np.float32)
        self.w = np.asarray(w, dtype=np.float32)
        self.c = float(c)
        self.temperature = float(temperature)

    def margins(
        self, x0: np.ndarray, candidates: np.ndarray, cols: Sequence[int] | None = None, chunk: int = 512
    ) -> np.ndarray:
        """Calibrated margins of ``candidates`` (K, n, m) of strokes ``x0`` (n, m): shape (K, n).

        ``cols`` lists the only columns in which candidates may differ from ``x0``: a change of c columns moves
        the hidden pre-activations along c rows of W1, so a candidate costs (c + 1)·H operations, not (m + 1)·H.
        """
        K, n, m = candidates.shape
        cols = list(range(m)) if cols is None else list(cols)
        out = np.empty((K, n), dtype=np.float64)
        x0_32 = np.asarray(x0, dtype=np.float32)
        for start in range(0, n, chunk):
            rows = slice(start, start + chunk)
            base = x0_32[rows] @ self.W1T + self.b1  # (r, H)
            if not cols:
                pre = np.repeat(base[None], K, axis=0)  # (K, r, H)
            for k, j in enumerate(cols):
                delta = (candidates[:, rows, j] - x0[None, rows, j]).astype(np.float32)  # (K, r)
                if k == 0:
                    # base + δ·W1[j] in one pass (addition commutes exactly: the same numbers as adding to a copy)
                    pre = delta[..., None] * self.W1T[j][None, None, :]
                    pre += base[None]
                else:
                    pre += delta[..., None] * self.W1T[j][None, None, :]
            np.maximum(pre, 0.0, out=pre)
            out[:, rows] = pre @ self.w + self.c
        return out / self.temperature

    def margin(self, X: np.ndarray) -> np.ndarray:
        """Calibrated margins of strokes ``X`` (n, m)."""
        return self.margins(X, np.asarray(X)[None], cols=[])[0]


def log_confidence(margin: np.ndarray) -> np.ndarray:
    """log H for a calibrated margin, overflow-free."""
    return -np.logaddexp(0.0, -margin)


def confidence(margin: np.ndarray) -> np.ndarray:
    """H for a calibrated margin (the logistic function, overflow-free)."""
    return 0.5 * (1.0 + np.tanh(0.5 * np.asarray(margin, dtype=np.float64)))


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
) -> Choice:
    """The advice for strokes ``x0`` (n, m, scaled) within per-stroke bounds ``lower``/``upper`` (n, m).

    ``changeable`` (m,) marks metrics a suggestion may set directly (mutable, not frozen, not derived).
    ``consequences(x0, candidates) -> candidates`` recomputes derived metrics (scaled units); ``dependants``
    (m, m) says which derived column each column moves; ``frozen_derived`` (m,) marks derived metrics that must
    not move (a change that would move one is not allowed). Any other metric never changes. ``extra_values``
    (E, n, m) are more values to try for each metric (e.g. the points of NNFB's path), checked like the grid's.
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
    return _decide(_join(blocks), base_margin, settings, x0)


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


def _decide(pool: _Scored, base_margin: np.ndarray, settings: AdviceSettings, x0: np.ndarray) -> Choice:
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
    # Nothing reaches: the target is the best attempt — confidence and plausibility, whatever λ says (the edge of
    # the range, where the network's confidence is highest, is rarely where experts are).
    closest = np.where(improves, pool.quality, -np.inf).argmax(axis=0)
    pick = np.where(any_reaches, best, closest)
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
    alternatives = _alternatives(pool, score, improves, pick, any_improves)
    return Choice(target, target_margin, outcome, reaching, reaching_margin, alternatives)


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


def drivers(network: Network, x: np.ndarray, profile: ExpertProfile) -> np.ndarray:
    """Why each stroke is novice: the confidence gained by moving each metric alone to the experts' median.

    Shape (n, m), in probability units (H after − H before); frozen and derived metrics are included — that is
    how an educator learns a stroke cannot be fixed without them.
    """
    n, m = x.shape
    cands = np.repeat(x[None], m, axis=0)
    for j in range(m):
        cands[j, :, j] = profile.median[j]
    p = confidence(network.margins(x, cands))  # (m, n)
    p0 = confidence(network.margin(x))
    return (p - p0[None]).T


__all__ = ["AdviceSettings", "Choice", "ExpertProfile", "Network", "confidence", "drivers", "log_confidence", "select"]
