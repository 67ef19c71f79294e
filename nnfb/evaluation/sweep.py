"""λ curves: the paper's Figure 3 (λ in NNFB's update) and the shipped advice's λ (preference for small changes)."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any, cast

import numpy as np
import pandas as pd

from nnfb.bundle import ModelBundle
from nnfb.constraints import FeedbackProblem, FeedbackSettings, changed_mask
from nnfb.data import StrokeTable
from nnfb.errors import InputError
from nnfb.methods.nnfb import LAMBDA_GRID, NNFB, PAPER_LAMBDA_GRID
from nnfb.models.network import TrainedNetwork
from nnfb.params import check_param
from nnfb.results import NOVICE_THRESHOLD

DEFAULT_LAMBDAS = PAPER_LAMBDA_GRID
SWEEP_PARAMS = ("eps", "max_iter", "tol", "min_change")  # NNFB's parameters the sweep takes (λ is swept)


def lambda_sweep(
    bundle: ModelBundle,
    table_or_X: StrokeTable | np.ndarray,
    settings: FeedbackSettings | None = None,
    lams: Sequence[float] = DEFAULT_LAMBDAS,
    method_params: Mapping[str, Any] | None = None,
    *,
    only_novice: bool = True,
) -> pd.DataFrame:
    """NNFB's regularised update at each λ, all features allowed to move: the paper's Figure 3.

    ``table_or_X`` is a stroke table or an array in original units; with ``only_novice`` only the strokes the
    network rates novice (H < 0.5) are searched. ``settings`` supplies bounds and frozen features (its C is not
    used: every mutable feature may move, so that λ alone controls sparsity, as in the paper). ``method_params`` are
    NNFB's other parameters (``eps``, ``max_iter``, ``tol``, ``min_change``).

    x_f is the end of NNFB's search path with every feature that moved less than ``min_change`` put back, i.e. the
    update's own answer before post-selection: with C = all features, post-selection over feature subsets would let
    the subset choice rather than λ decide the sparsity (and it costs ~63 model evaluations per checkpoint).
    Returns one row per λ with columns ``lam``, ``mean_changes``, ``mean_p_after`` (mean H(x_f)), ``share_expert``
    (share with H(x_f) ≥ 0.5) and ``n_strokes``. Each λ is one batched search: a few hundred strokes and eight λ
    take well under a second on an idle core.
    """
    X = table_or_X.X if isinstance(table_or_X, StrokeTable) else np.asarray(table_or_X, dtype=np.float64)
    if X.ndim != 2 or X.shape[1] != len(bundle.feature_names):
        raise InputError(
            f"X has shape {X.shape}, but the model expects (n, {len(bundle.feature_names)}) in original units."
        )
    grid = [float(v) for v in lams]
    check_param(bool(grid) and all(np.isfinite(v) and v >= 0 for v in grid), "λ values", "finite and ≥ 0", grid)
    params = {k: v for k, v in (method_params or {}).items() if k in SWEEP_PARAMS}
    NNFB(**params).validate_params()  # NNFB's own checks, before any work
    settings = settings or FeedbackSettings()
    settings = FeedbackSettings(len(bundle.feature_names), settings.bounds, settings.frozen, "data")
    model = cast(TrainedNetwork, bundle.model("nn"))
    X_scaled = bundle.scale(X)
    if only_novice:
        X_scaled = X_scaled[model.expert_probability(X_scaled) < NOVICE_THRESHOLD]
    problem = FeedbackProblem(X_scaled, bundle.constraints(settings, advice_range="data"))
    rows: list[dict[str, float]] = []
    for lam in grid:
        if problem.n_strokes == 0:
            rows.append(
                {"lam": lam, "mean_changes": np.nan, "mean_p_after": np.nan, "share_expert": np.nan, "n_strokes": 0}
            )
            continue
        method = NNFB(lam=lam, **params)
        end = method.search_path(model, problem)[-1]
        X_f = np.where(np.abs(end - problem.X) >= method.min_change, end, problem.X)
        p_after = model.expert_probability(X_f)
        rows.append(
            {
                "lam": lam,
                "mean_changes": float(changed_mask(problem.X, X_f).sum(axis=1).mean()),
                "mean_p_after": float(p_after.mean()),
                "share_expert": float((p_after >= NOVICE_THRESHOLD).mean()),
                "n_strokes": problem.n_strokes,
            }
        )
    return pd.DataFrame(rows, columns=["lam", "mean_changes", "mean_p_after", "share_expert", "n_strokes"])


ADVICE_CURVE_COLUMNS = ["lam", "median_change_iqr", "share_reached", "mean_p_after", "n_strokes"]


def advice_curve(
    bundle: ModelBundle,
    table_or_X: StrokeTable | np.ndarray,
    settings: FeedbackSettings | None = None,
    lams: Sequence[float] = LAMBDA_GRID,
    method_params: Mapping[str, Any] | None = None,
) -> pd.DataFrame:
    """What the preference for small changes does to the advice: one row per λ with the median size of the
    suggested change (in experts' inter-quartile ranges), the share of suggestions that make the stroke
    expert-like, and the mean confidence after — on the strokes the network rates novice, with ``settings``
    (C, ranges, frozen metrics) as the educator set them. Raising λ can only shrink the median (see
    :mod:`nnfb.advice`); the dashboard's Tuning page draws this."""
    X = table_or_X.X if isinstance(table_or_X, StrokeTable) else np.asarray(table_or_X, dtype=np.float64)
    grid = [float(v) for v in lams]
    check_param(bool(grid) and all(np.isfinite(v) and v >= 0 for v in grid), "λ values", "finite and ≥ 0", grid)
    settings = settings or FeedbackSettings()
    model = cast(TrainedNetwork, bundle.model("nn"))
    X_scaled = bundle.scale(X)
    X_scaled = X_scaled[model.expert_probability(X_scaled) < NOVICE_THRESHOLD]
    problem = FeedbackProblem(X_scaled, bundle.constraints(settings))
    c = problem.constraints
    rows: list[dict[str, float]] = []
    params = {k: v for k, v in (method_params or {}).items() if k != "lam"}
    if c.expert_quantiles is None or problem.n_strokes == 0:
        return pd.DataFrame(
            [
                {
                    "lam": lam,
                    "median_change_iqr": np.nan,
                    "share_reached": np.nan,
                    "mean_p_after": np.nan,
                    "n_strokes": problem.n_strokes,
                }
                for lam in grid
            ],
            columns=ADVICE_CURVE_COLUMNS,
        )
    levels = np.linspace(0.0, 1.0, c.expert_quantiles.shape[0])
    iqr = np.array([np.interp(0.75, levels, col) - np.interp(0.25, levels, col) for col in c.expert_quantiles.T])
    iqr = np.where(iqr > 0, iqr, np.nan)
    for lam in grid:
        output = NNFB(lam=lam, **params).search(model, problem, np.random.default_rng(0))
        X_f = problem.finalise(output.X_f)
        direct = changed_mask(problem.X, X_f) & ~c.derived[None, :]
        size = np.nansum(np.abs(X_f - problem.X) * direct / iqr[None, :], axis=1)
        p_after = model.expert_probability(X_f)
        rows.append(
            {
                "lam": lam,
                "median_change_iqr": float(np.median(size)),
                "share_reached": float((p_after >= NOVICE_THRESHOLD).mean()),
                "mean_p_after": float(p_after.mean()),
                "n_strokes": problem.n_strokes,
            }
        )
    return pd.DataFrame(rows, columns=ADVICE_CURVE_COLUMNS)


__all__ = ["ADVICE_CURVE_COLUMNS", "DEFAULT_LAMBDAS", "advice_curve", "lambda_sweep"]
