"""RI, random iterative (Cui et al. 2015, as the paper runs it): a random feature, its best value partition.

For each stroke a mutable feature is drawn uniformly (from ``rng``, per stroke:
:func:`~nnfb.methods.base.stroke_uniforms`, so the draw does not depend on the strokes searched with it); every cell of that feature's range cut by
the forest's split thresholds is tried (one value strictly inside each cell, within [a, b]) and the one with the
highest forest expert probability is kept — the stroke itself if no cell beats it, so H(x_f) ≥ H(x). Only the
cells that a single change can tell apart are evaluated (splits on the paths of leaves that agree with the stroke
on every other feature): the same best probability as trying every threshold, far fewer evaluations. It changes
one feature whatever C is. On a whole-number metric (a count) a cell's value is its whole number nearest the
stroke's own, and a cell holding no whole number in [a, b] is not tried.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar

import numpy as np

from nnfb.constraints import FeedbackProblem
from nnfb.methods.base import FeedbackMethod, SearchOutput, WholeNumbers, search_each, stroke_uniforms
from nnfb.methods.forest_search import StrokeGeometry, best_single_change
from nnfb.models.forest import RandomForestModel


@dataclass(kw_only=True, eq=False)
class RandomIterative(
    FeedbackMethod, name="ri", short_name="RI", model_kind="forest", label="RI — random feature, best forest split"
):
    """Random iterative: a random feature set to its best value partition on the forest."""

    batch_block: ClassVar[int | None] = 1

    def search(self, model: RandomForestModel, problem: FeedbackProblem, rng: np.random.Generator) -> SearchOutput:
        mutable = np.flatnonzero(problem.mutable)
        if not mutable.size:
            return SearchOutput(problem.X.copy(), np.zeros(problem.n_strokes))
        u = stroke_uniforms(rng, problem.X, 1)[:, 0]
        picks = mutable[np.minimum((u * mutable.size).astype(np.intp), mutable.size - 1)]

        whole = WholeNumbers.of(problem)

        def target(i: int, x: np.ndarray, lower: np.ndarray, upper: np.ndarray) -> np.ndarray:
            return best_single_change(model, StrokeGeometry.of(model, x, lower, upper, whole), picks[i : i + 1])[0]

        return search_each(problem, target)
