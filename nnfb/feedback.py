"""Generate feedback for a session: the one path from a stroke table to verified, worded results.

For every method: rate the strokes with the method's own model, search the novice-like ones within the advice
ranges (:mod:`nnfb.ranges`), recompute derived metrics (:mod:`nnfb.relations`), verify every target once
(:func:`~nnfb.constraints.verify_targets`), rate the targets again, and turn each into a record that says what to
change (in original units, with the experts' range), whether it is enough (``reached_expert`` / ``outcome``),
why the stroke is novice (``drivers``) and what else could be coached (``alternatives``).
"""

from __future__ import annotations

import hashlib
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from nnfb.bundle import ModelBundle
from nnfb.constraints import Constraints, FeedbackProblem, FeedbackSettings, changed_mask, verify_targets
from nnfb.data import StrokeTable
from nnfb.errors import InputError
from nnfb.feedback_records import RecordWriter
from nnfb.methods import FeedbackMethod, expand_method_names, get_method
from nnfb.results import NOVICE_THRESHOLD, FeedbackResult, FeedbackRun
from nnfb.text import names_text, quote

__all__ = ["NOVICE_THRESHOLD", "check_session", "generate_feedback", "method_rng"]


def method_rng(random_state: int, method: str) -> np.random.Generator:
    """A generator per (seed, method): the same seed gives the same feedback whatever else runs alongside."""
    salt = int.from_bytes(hashlib.sha256(method.encode()).digest()[:4], "little")
    return np.random.default_rng([int(random_state), salt])


def check_session(bundle: ModelBundle, table: StrokeTable) -> None:
    if tuple(table.feature_names) != bundle.feature_names:
        missing = [f for f in bundle.feature_names if f not in table.feature_names]
        detail = f"column {quote(missing[0])} is missing" if missing else "the feature columns differ"
        raise InputError(
            f"{quote(table.name)} does not match the model: {detail}; the model expects features "
            f"{names_text(bundle.feature_names)}. Load the session with the model's features."
        )


def generate_feedback(
    bundle: ModelBundle,
    table: StrokeTable,
    *,
    methods: str | Sequence[str] = ("nnfb",),
    settings: FeedbackSettings | None = None,
    method_params: Mapping[str, Mapping[str, Any]] | None = None,
    rows: Sequence[int] | None = None,
    random_state: int = 0,
    only_novice: bool = True,
) -> FeedbackRun:
    """Feedback for every stroke of ``table`` (or ``rows``) by every method, verified, in original units.

    Strokes the method's own model already rates expert (H ≥ 0.5) get a "no change needed" record unless
    ``only_novice`` is False. Raises :class:`InputError` for a session that does not fit the model.
    """
    settings = settings or FeedbackSettings()
    check_session(bundle, table)
    names = expand_method_names(methods if isinstance(methods, str) else list(methods))
    params = {k: dict(v) for k, v in (method_params or {}).items()}
    positions = np.arange(len(table)) if rows is None else np.asarray(rows, dtype=int)
    if positions.size and (positions.min() < 0 or positions.max() >= len(table)):
        raise InputError(f"Row numbers must be between 0 and {len(table) - 1}.")
    X_orig = table.X[positions]
    X_all = bundle.scale(X_orig)
    results: list[FeedbackResult] = []
    instances: dict[str, FeedbackMethod] = {}
    constraint_sets: dict[str | None, Constraints] = {}
    for name in names:
        method = get_method(name, **params.get(name, {}))
        instances[name] = method
        policy = getattr(method, "advice_range", None)
        if policy not in constraint_sets:
            constraint_sets[policy] = bundle.constraints(settings, advice_range=policy)
        constraints = constraint_sets[policy]
        model = bundle.model(method.model_kind)
        p_before = model.expert_probability(X_all)
        todo = np.flatnonzero(p_before < NOVICE_THRESHOLD) if only_novice else np.arange(len(positions))
        X_f = X_all.copy()
        seconds = np.zeros(len(positions))
        optimal: np.ndarray | None = None
        details: dict | None = None
        if todo.size:
            problem = FeedbackProblem(X_all[todo], constraints)
            output = method.search(model, problem, method_rng(random_state, name))
            targets = problem.finalise(output.X_f)
            verify_targets(problem, targets, name)
            X_f[todo] = targets
            seconds[todo] = output.seconds
            if output.optimal is not None:
                optimal = np.full(len(positions), None, dtype=object)
                optimal[todo] = output.optimal
            details = _expand(output.details, todo, len(positions)) if output.details else None
            # A target whose consequence (a derived metric a relation moves) leaves its range is refused: the
            # method did suggest something, so its record says why nothing is given, not that nothing helps.
            refused = changed_mask(problem.X, output.X_f).any(axis=1) & ~changed_mask(problem.X, targets).any(axis=1)
            if refused.any():
                at_rows = np.zeros(len(positions), dtype=bool)
                at_rows[todo] = refused
                details = {**(details or {}), "refused": at_rows}
        p_after = model.expert_probability(X_f)
        writer = RecordWriter(bundle, constraints, model)
        results.extend(
            writer.results(
                table,
                positions,
                name,
                method,
                X_orig,
                X_all,
                X_f,
                p_before,
                p_after,
                seconds,
                optimal,
                set(todo.tolist()),
                details,
            )
        )
    default = constraint_sets.get(None) or bundle.constraints(settings)
    method_ranges = {
        n: constraint_sets[getattr(m, "advice_range", None)].ranges
        for n, m in instances.items()
        if getattr(m, "advice_range", None) is not None
    }
    record = {
        "methods": list(names),
        "method_params": {
            n: m.applied_params(constraint_sets[getattr(m, "advice_range", None)]) for n, m in instances.items()
        },
        "random_state": random_state,
        "model_id": bundle.model_id,
        "nnfb_version": bundle.version,
        **settings.to_dict(),
        "advice_ranges": default.ranges.to_dict() if default.ranges else None,
        "method_advice_ranges": {n: ranges.to_dict() for n, ranges in method_ranges.items() if ranges},
    }
    range_notes = tuple(dict.fromkeys(w for c in constraint_sets.values() if c.ranges for w in c.ranges.warnings))
    return FeedbackRun(tuple(results), record, tuple(bundle.warnings) + tuple(table.warnings) + range_notes)


def _expand(details: dict, todo: np.ndarray, n: int) -> dict:
    """Per-stroke details of the searched strokes, placed at their rows (others empty)."""
    out: dict = {}
    for key, value in details.items():
        if isinstance(value, list):
            full: list = [[] for _ in range(n)]
            for i, row in enumerate(todo.tolist()):
                full[row] = value[i]
            out[key] = full
        else:
            value = np.asarray(value)
            full_array = np.full((n, *value.shape[1:]), np.nan if value.dtype.kind == "f" else "", dtype=value.dtype)
            full_array[todo] = value
            out[key] = full_array
    return out
