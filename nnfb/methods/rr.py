"""RR, random random (the paper's weakest baseline): one random mutable feature set to a uniform random value.

For each stroke, a mutable feature is drawn uniformly, and its new value uniformly from that stroke's [a, b].
It needs no model to search, but it is rated (and listed) with the forest like the other baselines, so
``model_kind`` is "forest". It changes exactly one feature whatever C is (C only caps changes), may lower the
expert probability, and reproduces exactly for the same ``rng``. Its draws are per stroke
(:func:`~nnfb.methods.base.stroke_uniforms`): a stroke's feature and value do not depend on the strokes searched
with it. Vectorised over all strokes. A whole-number metric (a count) is set to one of the whole numbers inside
[a, b] other than the stroke's own, drawn uniformly; where there is none, the stroke is left as it is.
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from typing import Any, ClassVar

import numpy as np

from nnfb.constraints import FeedbackProblem
from nnfb.methods.base import FeedbackMethod, SearchOutput, WholeNumbers, stroke_uniforms


@dataclass(kw_only=True, eq=False)
class RandomRandom(
    FeedbackMethod, name="rr", short_name="RR", model_kind="forest", label="RR — random feature, random value"
):
    """Random random: a random mutable feature set to a random value within its bounds."""

    batch_block: ClassVar[int | None] = 1

    def search(self, model: Any, problem: FeedbackProblem, rng: np.random.Generator) -> SearchOutput:
        started = time.perf_counter()
        X_f = problem.X.copy()
        n = problem.n_strokes
        mutable = np.flatnonzero(problem.mutable)
        if n and mutable.size:
            lower, upper = problem.stroke_bounds()
            rows = np.arange(n)
            u = stroke_uniforms(rng, problem.X, 2)
            cols = mutable[np.minimum((u[:, 0] * mutable.size).astype(np.intp), mutable.size - 1)]
            low, high = lower[rows, cols], upper[rows, cols]
            X_f[rows, cols] = low + u[:, 1] * (high - low)
            whole = WholeNumbers.of(problem)
            if whole is not None:
                for j in whole.columns:
                    on_j = np.flatnonzero(cols == j)
                    X_f[on_j, j] = _random_whole_number(whole, j, problem.X[on_j, j], low[on_j], high[on_j], u[on_j, 1])
        seconds = (time.perf_counter() - started) / max(n, 1)
        return SearchOutput(X_f, np.full(n, seconds))


def _random_whole_number(
    whole: WholeNumbers, j: int, x: np.ndarray, low: np.ndarray, high: np.ndarray, u: np.ndarray
) -> np.ndarray:
    """Scaled values of whole-number metric ``j``: for each stroke (own value ``x``, bounds ``low``–``high``, one
    uniform draw ``u``) a whole number inside the bounds other than its own, uniformly; ``x`` where there is none."""
    first, last = whole.ends(low, high, j)
    own = whole.original(x, j)
    own_whole = np.round(own)
    # The stroke's own value is not a change: left out of the draw when it is one of the whole numbers allowed.
    skip = (np.abs(own - own_whole) <= 1e-6) & (own_whole >= first) & (own_whole <= last)
    count = np.maximum(last - first + 1 - skip, 0)
    k = first + np.minimum(np.floor(u * count), count - 1)
    k = k + (skip & (k >= own_whole))
    return np.where(count > 0, whole.scaled(k, j), x)
