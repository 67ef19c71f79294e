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
   (ties: the smaller move). On a whole-number metric (a count) the proposal is the whole number of the leaf's
   box nearest x within [a, b] (a box holding none proposes nothing).
4. If no tree proposes anything, or the winner does not raise the forest's probability, x is returned unchanged
   (so H(x_f) ≥ H(x)). It changes one feature whatever C is; it is deterministic (``rng`` is unused).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar

import numpy as np

from nnfb.constraints import FeedbackProblem
from nnfb.methods.base import FeedbackMethod, SearchOutput, WholeNumbers, search_each
from nnfb.methods.forest_search import StrokeGeometry
from nnfb.models.forest import RandomForestModel


@dataclass(kw_only=True, eq=False)
class SplitVoting(
    FeedbackMethod, name="sv", short_name="SV", model_kind="forest", label="SV — split voting of the forest's trees"
):
    """Split voting: novice-voting trees propose one-split changes; the most voted change wins."""

    batch_block: ClassVar[int | None] = 1  # stroke by stroke (search_each)

    def search(self, model: RandomForestModel, problem: FeedbackProblem, rng: np.random.Generator) -> SearchOutput:
        if not problem.mutable.any():
            return SearchOutput(problem.X.copy(), np.zeros(problem.n_strokes))

        whole = WholeNumbers.of(problem)

        def target(i: int, x: np.ndarray, lower: np.ndarray, upper: np.ndarray) -> np.ndarray:
            return split_vote(model, StrokeGeometry.of(model, x, lower, upper, whole), problem.mutable)

        return search_each(problem, target)


def split_vote(model: RandomForestModel, g: StrokeGeometry, mutable: np.ndarray) -> np.ndarray:
    """The SV target for one stroke (see the module docstring); x itself when no vote improves it."""
    own = g.n_disagree == 0
    novice_trees = np.zeros(model.n_trees_, dtype=bool)
    novice_trees[model.leaf_tree_[own & ~model.leaf_votes_expert_]] = True
    one = np.flatnonzero((g.n_disagree == 1) & model.leaf_votes_expert_ & novice_trees[model.leaf_tree_])
    if not one.size:
        return g.x.copy()
    feats = g.disagree[one].argmax(axis=1)
    ok = mutable[feats] & g.reachable[one, feats] & g.feasible[feats]
    one, feats = one[ok], feats[ok]
    if not one.size:
        return g.x.copy()
    up = model.leaf_lower_[one, feats] >= g.x32[feats]
    values = _near_values(model, g, one, feats, up)
    trees = model.leaf_tree_[one]
    group = feats * 2 + up  # (feature, direction) as one integer
    # Votes: each tree counts once per (feature, direction).
    pairs = np.unique(np.stack([trees, group], axis=1), axis=0)
    groups, votes = np.unique(pairs[:, 1], return_counts=True)
    contenders = groups[votes == votes.max()]
    # Only the most-voted groups' proposals are rated (each distinct value once).
    keys = np.unique(np.stack([feats, values], axis=1)[np.isin(group, contenders)], axis=0)
    candidates = np.repeat(g.x[None, :], len(keys) + 1, axis=0)
    candidates[np.arange(1, len(keys) + 1), keys[:, 0].astype(int)] = keys[:, 1]
    scores = model.expert_probability(candidates)
    base, scores = scores[0], scores[1:]
    key_group = keys[:, 0].astype(int) * 2 + (keys[:, 1] >= g.x32[keys[:, 0].astype(int)])
    best_in_group = np.array([scores[key_group == gid].max() for gid in contenders])
    winner = contenders[np.argmax(best_in_group)]
    members = np.flatnonzero(key_group == winner)
    top = scores[members].max()
    if top <= base:
        return g.x.copy()
    ties = members[scores[members] == top]
    pick = ties[np.argmin(np.abs(keys[ties, 1] - g.x[keys[ties, 0].astype(int)]))]
    return candidates[pick + 1]


def _near_values(
    model: RandomForestModel, g: StrokeGeometry, leaves: np.ndarray, feats: np.ndarray, up: np.ndarray
) -> np.ndarray:
    """Per proposal: the midpoint of the forest's threshold cell at the edge of the leaf's box nearest x (on its
    feature, within [a, b]); on a whole-number metric, the whole number of the box nearest x (within [a, b])."""
    values = _near_midpoints(model, g, leaves, feats, up)
    for f, box in g.whole_boxes.items():
        on_f = np.flatnonzero(feats == f)
        if on_f.size and g.whole is not None:
            near = np.where(up[on_f], box[leaves[on_f], 0], box[leaves[on_f], 1])
            values[on_f] = g.whole.scaled(near, f)
    return values


def _near_midpoints(
    model: RandomForestModel, g: StrokeGeometry, leaves: np.ndarray, feats: np.ndarray, up: np.ndarray
) -> np.ndarray:
    first = np.maximum(model.leaf_lower_next_[leaves, feats], g.low[feats])
    last = np.minimum(model.leaf_upper_[leaves, feats], g.high[feats])
    for f in np.unique(feats).tolist():
        on_f = feats == f
        t = model.feature_thresholds_[f]
        going_up, going_down = on_f & up, on_f & ~up
        # Up: the cell holding the box's lowest feasible value; down: the cell holding its highest.
        k = np.searchsorted(t, first[going_up], side="left")
        capped = np.minimum(last[going_up], t[np.minimum(k, len(t) - 1)]) if len(t) else last[going_up]
        last[going_up] = np.where(k < len(t), capped, last[going_up])
        k = np.searchsorted(t, last[going_down], side="left")
        below = np.nextafter(t[np.maximum(k - 1, 0)], np.float32(np.inf)) if len(t) else first[going_down]
        first[going_down] = np.where(k > 0, np.maximum(first[going_down], below), first[going_down])
    return ((first.astype(np.float64) + last.astype(np.float64)) / 2).astype(np.float32).astype(np.float64)
