"""Scoring one method's targets on a fold: effectiveness per evaluation classifier (Eq. 8), violations (counted,
never raised), changed features, L1 distance, plausibility, the method's own model's verdict, how realistic the
suggested values are (:func:`advice_quality`) and the latency of one stroke searched alone.
"""

from __future__ import annotations

import time
from collections.abc import Mapping
from typing import Any

import numpy as np

from nnfb.bundle import ModelBundle
from nnfb.constraints import FeedbackProblem, changed_mask, check_targets
from nnfb.data import EXPERT
from nnfb.evaluation.folds import MAJORITY
from nnfb.evaluation.results import MethodScores
from nnfb.feedback import method_rng
from nnfb.methods import FeedbackMethod
from nnfb.plausibility import share_on_edge
from nnfb.results import NOVICE_THRESHOLD

PLAUSIBILITY_NEIGHBOURS = 10  # x_f is plausible when most of its 10 nearest training strokes are expert


def score_method(
    method: FeedbackMethod,
    bundle: ModelBundle,
    problem: FeedbackProblem,
    classifiers: Mapping[str, Any],
    y_train: np.ndarray,
    *,
    seed: int,
    latency_strokes: int,
) -> MethodScores:
    """Run ``method`` on every stroke of ``problem`` and score its targets (violations counted, not raised)."""
    model = bundle.model(method.model_kind)
    output = method.search(model, problem, method_rng(seed, method.name))
    return score_found(
        method,
        model,
        problem,
        np.asarray(output.X_f, dtype=np.float64),
        np.asarray(output.seconds, dtype=np.float64),
        classifiers,
        y_train,
        seed=seed,
        latency_strokes=latency_strokes,
    )


def score_found(
    method: FeedbackMethod,
    model: Any,
    problem: FeedbackProblem,
    X_found: np.ndarray,
    seconds: np.ndarray,
    classifiers: Mapping[str, Any],
    y_train: np.ndarray,
    *,
    seed: int,
    latency_strokes: int,
) -> MethodScores:
    """Score a method's raw targets ``X_found`` for every stroke of ``problem`` (violations counted, not raised)."""
    X_f = problem.finalise(X_found)
    reasons = check_targets(problem, X_f)
    valid = np.array([r is None for r in reasons], dtype=bool)
    # A broken target is neither expert nor plausible; its values may be non-finite, so classify a safe stand-in.
    X_safe = np.where(valid[:, None], X_f, problem.X) if X_f.shape == problem.X.shape else problem.X
    effectiveness = {
        name: float(np.mean((classifier.predict(X_safe) == EXPERT) & valid)) for name, classifier in classifiers.items()
    }
    neighbours = classifiers["KNN"].kneighbors(X_safe, n_neighbors=PLAUSIBILITY_NEIGHBOURS, return_distance=False)
    plausible = (y_train[neighbours] == EXPERT).mean(axis=1) > MAJORITY
    if X_f.shape == problem.X.shape:
        changes = (changed_mask(problem.X, X_f) & ~problem.constraints.derived[None, :]).sum(axis=1)  # direct only
        l1 = np.abs(X_f - problem.X).sum(axis=1)
    else:
        changes = l1 = np.full(problem.n_strokes, np.nan)
    p_after = model.expert_probability(X_safe)
    advice = advice_quality(problem, X_safe, valid)
    latency = _single_stroke_latency(method, model, problem, seed, latency_strokes)
    return MethodScores(
        method=method.name,
        params=method.applied_params(problem.constraints),
        n_strokes=problem.n_strokes,
        effectiveness=effectiveness,
        seconds_mean=float(seconds.mean()) if seconds.size else float("nan"),
        seconds_std=float(seconds.std()) if seconds.size else float("nan"),
        latency_mean=float(latency.mean()) if latency.size else float("nan"),
        latency_std=float(latency.std()) if latency.size else float("nan"),
        mean_changes=float(np.mean(changes)) if problem.n_strokes else float("nan"),
        mean_l1=float(np.mean(l1)) if problem.n_strokes else float("nan"),
        violations=int((~valid).sum()),
        violation_examples=tuple(sorted({r for r in reasons if r is not None}))[:3],
        plausibility=float(np.mean(plausible & valid)),
        own_share_expert=float(np.mean((p_after >= NOVICE_THRESHOLD) & valid)),
        own_mean_p_after=float(np.mean(p_after)),
        **advice,
    )


def advice_quality(problem: FeedbackProblem, X_f: np.ndarray, valid: np.ndarray) -> dict[str, float]:
    """How realistic the suggested values are, over every value a method changed directly (derived ones aside):

    ``share_inside_experts`` — inside the experts' 5th–95th percentile of the training data (whatever range the
    method searched); ``share_on_edge`` — exactly on an edge of the range the method searched; and
    ``median_change_iqr`` — the median |change| in units of the experts' inter-quartile range of that metric.
    NaN when the model records no expert strokes or nothing changed.
    """
    c = problem.constraints
    nan = float("nan")
    if c.expert_quantiles is None:
        return {"share_inside_experts": nan, "share_on_edge": nan, "median_change_iqr": nan}
    q = c.expert_quantiles
    levels = np.linspace(0.0, 1.0, q.shape[0])

    def at(level: float) -> np.ndarray:
        return np.array([np.interp(level, levels, q[:, j]) for j in range(q.shape[1])])

    lo, hi, iqr = at(0.05), at(0.95), at(0.75) - at(0.25)
    changed = changed_mask(problem.X, X_f) & ~c.derived[None, :] & valid[:, None]
    rows, cols = np.nonzero(changed)
    if rows.size == 0:
        return {"share_inside_experts": nan, "share_on_edge": nan, "median_change_iqr": nan}
    values = X_f[rows, cols]
    tol = 1e-9 * np.maximum(1.0, np.abs(values))
    inside = (values >= lo[cols] - tol) & (values <= hi[cols] + tol)
    size = np.abs(values - problem.X[rows, cols]) / np.where(iqr[cols] > 0, iqr[cols], np.nan)
    return {
        "share_inside_experts": float(inside.mean()),
        "share_on_edge": share_on_edge(problem, X_f, valid),  # the number each bundle chooses its β by
        "median_change_iqr": float(np.nanmedian(size)) if np.isfinite(size).any() else nan,
    }


def _single_stroke_latency(
    method: FeedbackMethod, model: Any, problem: FeedbackProblem, seed: int, k: int
) -> np.ndarray:
    """Wall-clock seconds of searching each of the first ``k`` strokes alone (what a trainee waits in real time)."""
    times: list[float] = []
    rng = method_rng(seed + 1, method.name)
    for i in range(min(k, problem.n_strokes)):
        started = time.perf_counter()
        method.search(model, problem.take(slice(i, i + 1)), rng)
        times.append(time.perf_counter() - started)
    return np.asarray(times)
