"""SV, split voting (Zhou et al. 2013, as the paper runs it): the forest's trees vote for a single change.

The reading implemented here (the original text is not available; DESIGN §3):

1. Every tree whose leaf for x votes novice (expert fraction ≤ novice fraction, scikit-learn's tie rule) looks
   at the leaves it can reach by crossing one split on x's path and changing only that split's feature f —
   the leaves whose box agrees with x on every other feature — restricted to mutable f and values in [a, b].
2. Among those, the leaves that vote expert are its proposals. For each (feature, direction up/down) the tree
   proposes the value nearest to x that lands in such a leaf (the midpoint of the forest's threshold cell at
   the near edge of the leaf's box, clipped into [a, b]). A tree votes once for each (feature, direction).
3. The (feature, direction) with the most votes wins (ties: the one whose best proposal gives the higher forest
   probability); the suggested value is the winning group's proposal with the highest forest expert probability
   (ties: the smaller move).
4. If no tree proposes anything, or the winner does not raise the forest's probability, x is returned unchanged
   (so H(x_f) ≥ H(x)). It changes one feature whatever C is; it is deterministic (``rng`` is unused).
"""

from __future__ import annotations

import time

import numpy as np

from nnfb.constraints import FeedbackProblem
from nnfb.methods.base import FeedbackMethod, SearchOutput
from nnfb.models.forest import RandomForestModel, StrokeGeometry, cell_of


class SplitVoting(FeedbackMethod):
    name = "sv"
    model_kind = "forest"
    description = "Split voting: novice-voting trees propose one-split changes; the most voted change wins"

    def __init__(self) -> None:
        pass

    def search(self, model, problem: FeedbackProblem, rng: np.random.Generator) -> SearchOutput:
        n = problem.n_strokes
        X_f = problem.X.copy()
        seconds = np.zeros(n)
        if not problem.mutable.any():
            return SearchOutput(X_f, seconds)
        lower, upper = problem.stroke_bounds()
        for i in range(n):
            started = time.perf_counter()
            X_f[i] = split_vote(model, StrokeGeometry.of(model, problem.X[i], lower[i], upper[i]), problem.mutable)
            seconds[i] = time.perf_counter() - started
        return SearchOutput(X_f, seconds)


def split_vote(model: RandomForestModel, g: StrokeGeometry, mutable: np.ndarray) -> np.ndarray:
    """The SV target for one stroke (see the module docstring); x itself when no vote improves it."""
    own = g.n_disagree == 0
    novice_trees = np.zeros(model.n_trees_, dtype=bool)
    novice_trees[model.leaf_tree_[own & ~model.leaf_votes_expert_]] = True
    one = np.flatnonzero(
        (g.n_disagree == 1) & model.leaf_votes_expert_ & novice_trees[model.leaf_tree_]
    )
    if not one.size:
        return g.x.copy()
    feats = g.disagree[one].argmax(axis=1)
    ok = mutable[feats] & g.reachable[one, feats] & (g.low[feats] <= g.high[feats])
    one, feats = one[ok], feats[ok]
    if not one.size:
        return g.x.copy()
    up = model.leaf_lower_[one, feats] >= g.x32[feats]
    values = np.array([_near_value(model, g, int(leaf), int(f), bool(u)) for leaf, f, u in zip(one, feats, up, strict=True)])
    trees = model.leaf_tree_[one]
    group = feats * 2 + up  # (feature, direction) as one integer
    candidates = np.repeat(g.x[None, :], len(one) + 1, axis=0)
    candidates[np.arange(1, len(one) + 1), feats] = values
    scores = model.expert_probability(candidates)
    base, scores = scores[0], scores[1:]
    # Votes: distinct (tree, group) pairs per group.
    pairs = np.unique(np.stack([trees, group], axis=1), axis=0)
    groups, votes = np.unique(pairs[:, 1], return_counts=True)
    best_in_group = np.array([scores[group == gid].max() for gid in groups])
    winner = groups[np.lexsort((-best_in_group, -votes))[0]]
    members = np.flatnonzero(group == winner)
    top = scores[members].max()
    if top <= base:
        return g.x.copy()
    ties = members[scores[members] == top]
    pick = ties[np.argmin(np.abs(values[ties] - g.x[feats[ties]]))]
    return candidates[pick + 1]


def _near_value(model: RandomForestModel, g: StrokeGeometry, leaf: int, f: int, up: bool) -> float:
    """Midpoint of the forest's threshold cell at the edge of the leaf's box (on f, within [a, b]) nearest x."""
    first = max(np.nextafter(model.leaf_lower_[leaf, f], np.float32(np.inf)), g.low[f])
    last = min(model.leaf_upper_[leaf, f], g.high[f])
    t = model.feature_thresholds_[f]
    if up:
        k = cell_of(t, first)
        last = min(last, t[k]) if k < len(t) else last
    else:
        k = cell_of(t, last)
        first = max(first, np.nextafter(t[k - 1], np.float32(np.inf))) if k > 0 else first
    return float(np.float32((float(first) + float(last)) / 2))
