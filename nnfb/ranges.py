"""Where a suggestion may go: the *advice* range of every metric, kept apart from its *valid* range.

* **valid** — what the simulator can produce: the schema's ``lower``/``upper``, or the training data's min/max
  where the schema gives none. Values outside it are flagged when a table is loaded.
* **experts** — where expert strokes are: the experts' ``q``–``(1−q)`` quantiles of the training table
  (``q = 0.05`` by default), inside the valid range.
* **applied** — the range a suggestion must stay in. Per side, the first of: the educator's bound (``--bound``,
  the Tuning page); the schema's ``advice_lower``/``advice_upper``; the policy's range — the experts' range
  (the default) or, with ``--data-range`` (the paper's behaviour), the valid range.

Every run records the ranges as applied (:meth:`AdviceRanges.to_dict`), so a report can say which range a
suggestion was kept in and why.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from nnfb.errors import InputError
from nnfb.schema import Schema
from nnfb.text import names_text, quote

POLICIES = ("experts", "data")
DEFAULT_POLICY = "experts"
DEFAULT_EXPERT_QUANTILE = 0.05
# The expert quantile table a bundle keeps: 101 levels, so any q in steps of 0.01 is read off exactly.
QUANTILE_LEVELS = np.linspace(0.0, 1.0, 101)


def check_expert_quantile(q: Any) -> float:
    """``q`` as a float in [0, 0.5); the one check, with the one message."""
    try:
        value = float(q)
    except (TypeError, ValueError):
        raise InputError(f"The experts' range quantile must be a number in [0, 0.5), got {quote(q)}.") from None
    if not 0.0 <= value < 0.5 or value != value:
        raise InputError(
            f"The experts' range quantile must be in [0, 0.5) (0.05 keeps the experts' 5th–95th percentile), "
            f"got {quote(q)}."
        )
    return value


def whole_number_ends(lower: np.ndarray | float, upper: np.ndarray | float) -> tuple[np.ndarray, np.ndarray]:
    """The smallest and largest whole numbers inside ``[lower, upper]`` (original units; a bound a hair off a whole
    number counts as on it); the range holds none where the first is above the second."""
    return np.ceil(np.asarray(lower) - 1e-9), np.floor(np.asarray(upper) + 1e-9)


def nearest_whole_numbers(
    values: np.ndarray, lower: np.ndarray | float, upper: np.ndarray | float
) -> tuple[np.ndarray, np.ndarray]:
    """``(nearest, inside)``: the whole number nearest each of ``values`` inside ``[lower, upper]`` (original units,
    broadcast together), and whether the range holds one; where it holds none, ``nearest`` is the value rounded."""
    lo, hi = whole_number_ends(lower, upper)
    inside = lo <= hi
    rounded = np.round(values)
    return np.where(inside, np.clip(rounded, lo, hi), rounded), inside


def expert_quantile_table(X_expert: np.ndarray, whole: np.ndarray | None = None) -> np.ndarray:
    """Quantiles of the expert strokes at :data:`QUANTILE_LEVELS`, shape (101, m), original units.

    Columns ``whole`` marks (whole-number metrics: counts, zoom steps) take the nearest recorded value instead of
    interpolating, so that their experts' range and median are values experts use ("0–4", not "0.66–4")."""
    X_expert = np.asarray(X_expert, dtype=np.float64)
    if X_expert.ndim != 2 or len(X_expert) == 0:
        raise InputError("The expert range needs at least one expert stroke.")
    table = np.quantile(X_expert, QUANTILE_LEVELS, axis=0)
    if whole is not None and np.any(whole):
        columns = np.flatnonzero(whole)
        table[:, columns] = np.quantile(X_expert[:, columns], QUANTILE_LEVELS, axis=0, method="inverted_cdf")
    return table


def quantile_from_table(table: np.ndarray, q: float) -> np.ndarray:
    """The ``q`` quantile per feature, interpolated from a (101, m) table."""
    table = np.asarray(table, dtype=np.float64)
    step = q * (table.shape[0] - 1)
    if abs(step - round(step)) < 1e-9:
        # q is one of the table's levels (0.95 = level 95): its row exactly. Interpolating against linspace's
        # 0.9500000000000001 read a whole-number metric's 4 as 3.999999999999989.
        return table[int(round(step))].copy()
    levels = np.linspace(0.0, 1.0, table.shape[0])
    return np.array([np.interp(q, levels, table[:, j]) for j in range(table.shape[1])])


@dataclass(frozen=True, eq=False)
class AdviceRanges:
    """Per-feature ranges in original units (arrays of shape (m,)) and where each applied bound came from."""

    feature_names: tuple[str, ...]
    valid_lower: np.ndarray
    valid_upper: np.ndarray
    expert_lower: np.ndarray
    expert_upper: np.ndarray
    lower: np.ndarray
    upper: np.ndarray
    source_lower: tuple[str, ...]
    source_upper: tuple[str, ...]
    policy: str
    quantile: float
    warnings: tuple[str, ...] = ()

    def to_dict(self) -> dict[str, Any]:
        """``{feature: {"valid": [lo, hi], "experts": [lo, hi], "applied": [lo, hi], "source": ...}}``."""
        out = {}
        for j, name in enumerate(self.feature_names):
            sources = {self.source_lower[j], self.source_upper[j]}
            out[name] = {
                "valid": [float(self.valid_lower[j]), float(self.valid_upper[j])],
                "experts": [float(self.expert_lower[j]), float(self.expert_upper[j])],
                "applied": [float(self.lower[j]), float(self.upper[j])],
                "source": sources.pop() if len(sources) == 1 else f"{self.source_lower[j]}/{self.source_upper[j]}",
            }
        return {"policy": self.policy, "expert_quantile": self.quantile, "features": out}


def resolve_ranges(
    schema: Schema,
    data_minimum: np.ndarray,
    data_maximum: np.ndarray,
    expert_table: np.ndarray | None,
    *,
    bounds: Mapping[str, tuple[float | None, float | None]] | None = None,
    policy: str = DEFAULT_POLICY,
    quantile: float = DEFAULT_EXPERT_QUANTILE,
    valid_from_data: np.ndarray | None = None,
) -> AdviceRanges:
    """The valid, experts' and applied range of every feature (original units); see the module docstring.

    ``valid_from_data`` (m, 2) marks valid bounds that come from the training data rather than the schema: an
    educator's bound beyond one of those is allowed with a warning (the simulator may well produce it; the
    model has just never seen it), beyond a schema bound it is refused. Raises :class:`InputError` for an
    unknown feature, a bound outside the schema's valid range, a lower bound above the upper one, or the experts'
    policy on a model that records no expert strokes.
    """
    if policy not in POLICIES:
        raise InputError(f"Unknown advice range {quote(policy)}; use one of {names_text(POLICIES, last='or')}.")
    quantile = check_expert_quantile(quantile)
    names = schema.names
    bounds = dict(bounds or {})
    unknown = sorted(set(bounds) - set(names))
    if unknown:
        raise InputError(f"Unknown feature {quote(unknown[0])} in bounds; known features: {names_text(names)}.")
    m = len(names)
    valid_lower = np.array(
        [s.lower if s.lower is not None else data_minimum[j] for j, s in enumerate(schema.features)], dtype=np.float64
    )
    valid_upper = np.array(
        [s.upper if s.upper is not None else data_maximum[j] for j, s in enumerate(schema.features)], dtype=np.float64
    )
    if expert_table is not None:
        expert_lower = np.clip(quantile_from_table(expert_table, quantile), valid_lower, valid_upper)
        expert_upper = np.clip(quantile_from_table(expert_table, 1.0 - quantile), valid_lower, valid_upper)
    elif policy == "experts":
        raise InputError(
            "This model records no expert strokes, so the experts' range is unknown; retrain it with this "
            "version of nnfb, or use the data's range (--data-range)."
        )
    else:
        expert_lower, expert_upper = valid_lower.copy(), valid_upper.copy()
    lower, upper = np.empty(m), np.empty(m)
    source_lower, source_upper = [], []
    notes: list[str] = []
    from_data = np.zeros((m, 2), dtype=bool) if valid_from_data is None else np.asarray(valid_from_data, dtype=bool)
    for j, spec in enumerate(schema.features):
        lo, hi = (expert_lower[j], expert_upper[j]) if policy == "experts" else (valid_lower[j], valid_upper[j])
        lo_source = hi_source = policy
        if spec.advice_lower is not None:
            lo, lo_source = spec.advice_lower, "schema"
        if spec.advice_upper is not None:
            hi, hi_source = spec.advice_upper, "schema"
        user_lo, user_hi = bounds.get(spec.name, (None, None))
        for value, side in ((user_lo, "lowest"), (user_hi, "highest")):
            if value is None:
                continue
            if not np.isfinite(value):
                raise InputError(f"The {side} allowed {quote(spec.name)} must be a finite number, got {value!r}.")
            value = float(value)
            below, above = value < valid_lower[j], value > valid_upper[j]
            if (below and not from_data[j, 0]) or (above and not from_data[j, 1]):
                raise InputError(
                    f"The {side} allowed {quote(spec.name)} {value:g} is outside what the simulator can "
                    f"produce [{valid_lower[j]:g}, {valid_upper[j]:g}]; choose a value inside it."
                )
            if below or above:
                notes.append(
                    f"The {side} allowed {quote(spec.name)} {value:g} is outside the training data's range "
                    f"[{valid_lower[j]:g}, {valid_upper[j]:g}]; the model has seen no stroke there, so suggestions "
                    "beyond it rest on extrapolation."
                )
        if user_lo is not None:
            lo, lo_source = float(user_lo), "educator"
        if user_hi is not None:
            hi, hi_source = float(user_hi), "educator"
        if lo > hi:
            raise InputError(
                f"Lower bound {lo:g} of {quote(spec.name)} is above its upper bound {hi:g}; swap or widen them."
            )
        lower[j], upper[j] = lo, hi
        source_lower.append(lo_source)
        source_upper.append(hi_source)
    # A bound beyond the data's range widens the valid range the record shows (the educator allowed it).
    valid_lower = np.minimum(valid_lower, lower)
    valid_upper = np.maximum(valid_upper, upper)
    return AdviceRanges(
        names,
        valid_lower,
        valid_upper,
        expert_lower,
        expert_upper,
        lower,
        upper,
        tuple(source_lower),
        tuple(source_upper),
        policy,
        quantile,
        tuple(notes),
    )
