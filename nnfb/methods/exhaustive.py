"""Exhaustive reference (beyond the paper): a dense grid search on the network itself.

For C = 1 it tries ``grid_size`` evenly spaced values across [a, b] of every mutable feature; for C ≥ 2 it also
tries every pair of features on a coarser ``pair_grid_size`` × ``pair_grid_size`` grid. Up to the grid's
resolution this is the optimum of Problem 1 for the network, which tells how close NNFB's gradient search gets.
Cost grows with m·G (and m²·G² for pairs), so it is a yardstick, not a real-time method. A whole-number metric
(a count) takes the whole number nearest each grid value inside its bounds (every one of them when the range holds
fewer than ``grid_size``), none where the bounds hold no whole number.
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from itertools import combinations
from typing import TYPE_CHECKING

import numpy as np

from nnfb.constraints import FeedbackProblem
from nnfb.methods.base import FeedbackMethod, SearchOutput, WholeNumbers
from nnfb.params import check_param

if TYPE_CHECKING:
    from nnfb.models.network import TrainedNetwork

_MAX_CANDIDATES_PER_CHUNK = 2_000_000


@dataclass(kw_only=True, eq=False)
class Exhaustive(
    FeedbackMethod,
    name="exhaustive",
    short_name="Exhaustive",
    model_kind="nn",
    label="Exhaustive — grid optimum on the neural network (reference)",
):
    """Dense grid search over single features (and pairs for C ≥ 2): the optimum NNFB aims for."""

    grid_size: int = 201
    pair_grid_size: int = 41

    def validate_params(self) -> None:
        super().validate_params()
        check_param(self.grid_size >= 2, "grid_size", "at least 2", self.grid_size)
        check_param(self.pair_grid_size >= 2, "pair_grid_size", "at least 2", self.pair_grid_size)

    def search(self, model: TrainedNetwork, problem: FeedbackProblem, rng: np.random.Generator) -> SearchOutput:
        self.validate_params()
        started = time.perf_counter()
        X = problem.X
        n, m = X.shape
        lower, upper = problem.stroke_bounds()
        best = X.copy()
        # Rated by the network's margin, of which H is an increasing function: the same optimum, and one that a
        # stroke far from expert still has where H itself rounds to 0 (a gain of 1e-9 in H was then no gain).
        best_score = model.decision_margin(X) + 1e-9  # a change must beat the stroke itself
        mutable = np.flatnonzero(problem.mutable)
        whole = WholeNumbers.of(problem)
        groups: list[tuple[int, ...]] = [(j,) for j in mutable.tolist()]
        if problem.max_changes >= 2:
            groups += list(combinations(mutable.tolist(), 2))
        for group in groups:
            size = self.grid_size if len(group) == 1 else self.pair_grid_size
            axes = np.linspace(0.0, 1.0, size)
            grid = np.stack(np.meshgrid(*([axes] * len(group)), indexing="ij"), axis=-1).reshape(-1, len(group))
            chunk = max(1, _MAX_CANDIDATES_PER_CHUNK // len(grid))
            for start in range(0, n, chunk):
                rows = slice(start, start + chunk)
                cols = list(group)
                lo, hi = lower[rows][:, cols], upper[rows][:, cols]
                values = lo[:, None, :] + grid[None, :, :] * (hi - lo)[:, None, :]  # (r, G, |group|)
                if whole is not None:
                    values = _whole_values(whole, values, cols, lo, hi, X[rows])
                candidates = np.repeat(X[rows][:, None, :], len(grid), axis=1)
                candidates[:, :, cols] = values
                scores = model.decision_margin(candidates.reshape(-1, m)).reshape(-1, len(grid))
                arg = scores.argmax(axis=1)
                top = scores[np.arange(len(arg)), arg]
                better = top > best_score[rows]
                idx = np.flatnonzero(better) + start
                best[idx] = candidates[better, arg[better]]
                best_score[idx] = top[better]
        seconds = (time.perf_counter() - started) / max(n, 1)
        return SearchOutput(best, np.full(n, seconds))


def _whole_values(
    whole: WholeNumbers, values: np.ndarray, cols: list[int], lo: np.ndarray, hi: np.ndarray, X: np.ndarray
) -> np.ndarray:
    """The grid ``values`` (r, G, |cols|) with each whole-number metric at the whole number nearest each value
    inside its bounds ``lo``/``hi`` (r, |cols|); the stroke's own value where they hold none."""
    values = values.copy()
    for c, j in enumerate(cols):
        if whole.mask[j]:
            values[:, :, c] = whole.nearest_or_own(values[:, :, c], lo[:, None, c], hi[:, None, c], X[:, None, j], j)
    return values
