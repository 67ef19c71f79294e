"""What a feedback may change: at most C metrics, each within its advice range, frozen metrics never.

Users give bounds in original units; methods search in scaled units. :func:`resolve_constraints` converts once
(the ranges themselves are resolved by :mod:`nnfb.ranges`), and :func:`check_targets` is the single verification
every method's output passes before it leaves the library.

Derived metrics (``drill_speed = stroke_length / duration``, see :mod:`nnfb.relations`) are never a method's
direct change: :meth:`Constraints.with_consequences` recomputes them from a target's changed inputs, they are
not counted against C, and they too must stay in their advice range; a frozen derived metric forbids every
change that would move it.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping
from dataclasses import dataclass, field, replace
from functools import cached_property

import numpy as np

from nnfb.errors import ConstraintViolation, InputError
from nnfb.ranges import (
    DEFAULT_EXPERT_QUANTILE,
    DEFAULT_POLICY,
    POLICIES,
    AdviceRanges,
    check_expert_quantile,
    resolve_ranges,
    whole_number_ends,
)
from nnfb.relations import Relations
from nnfb.scaling import RangeScaler
from nnfb.schema import Schema
from nnfb.text import names_text, quote

# A change smaller than this (in scaled units, i.e. 1e-9 of the training range) is float noise, not a change.
CHANGE_ATOL = 1e-9
BOUND_ATOL = 1e-9
# A recomputed derived value may differ from the verifier's own recomputation by float noise only.
CONSEQUENCE_RTOL = 1e-6


@dataclass(frozen=True)
class FeedbackSettings:
    """User-facing constraints, hashable so that caches can key on them.

    ``bounds`` maps a feature to ``(lower, upper)`` in original units (``None`` keeps that side's default);
    ``frozen`` names features that must not change. ``advice_range`` is where suggestions may go where neither
    the educator nor the schema says: ``"experts"`` (the experts' ``expert_quantile``–``1 − expert_quantile``
    range of the training table, the default) or ``"data"`` (the valid range: the paper's behaviour).
    """

    max_changes: int = 1
    bounds: tuple[tuple[str, float | None, float | None], ...] = ()
    frozen: frozenset[str] = field(default_factory=frozenset)
    advice_range: str = DEFAULT_POLICY
    expert_quantile: float = DEFAULT_EXPERT_QUANTILE

    def __post_init__(self) -> None:
        if self.advice_range not in POLICIES:
            raise InputError(
                f"advice_range must be one of {names_text(POLICIES, last='or')}, got {quote(self.advice_range)}."
            )
        object.__setattr__(self, "expert_quantile", check_expert_quantile(self.expert_quantile))

    @classmethod
    def create(
        cls,
        max_changes: int = 1,
        bounds: Mapping[str, tuple[float | None, float | None]] | None = None,
        frozen: Iterable[str] = (),
        advice_range: str = DEFAULT_POLICY,
        expert_quantile: float = DEFAULT_EXPERT_QUANTILE,
    ) -> FeedbackSettings:
        items = tuple(sorted((name, lo, hi) for name, (lo, hi) in (bounds or {}).items()))
        return cls(int(max_changes), items, frozenset(frozen), advice_range, float(expert_quantile))

    @property
    def bounds_dict(self) -> dict[str, tuple[float | None, float | None]]:
        return {name: (lo, hi) for name, lo, hi in self.bounds}

    def to_dict(self) -> dict:
        return {
            "max_changes": self.max_changes,
            "bounds": {name: [lo, hi] for name, lo, hi in self.bounds},
            "frozen": sorted(self.frozen),
            "advice_range": self.advice_range,
            "expert_quantile": self.expert_quantile,
        }


@dataclass(frozen=True, eq=False)
class Constraints:
    """Scaled per-feature bounds ``lower``/``upper`` (m,), the ``mutable`` mask, C, and what advice needs.

    ``mutable`` marks what a method may set directly (never a derived metric). ``dependants[i, d]`` says that
    changing column i moves derived column d; ``frozen_derived`` marks derived metrics that must not move.
    ``expert_quantiles`` (101, m, scaled) is the experts' quantile table; ``ranges`` the ranges as applied, in
    original units.
    """

    lower: np.ndarray
    upper: np.ndarray
    mutable: np.ndarray
    max_changes: int
    feature_names: tuple[str, ...]
    ranges: AdviceRanges | None = None
    scaler: RangeScaler | None = None
    relations: Relations | None = None
    frozen_derived: np.ndarray | None = None
    expert_quantiles: np.ndarray | None = None
    whole: np.ndarray | None = None  # (m,) whole-number metrics (counts, zoom steps): advice keeps them whole
    plausibility: float | None = None  # β the bundle chose for NNFB at training (nnfb.plausibility); None: default

    @property
    def dependants(self) -> np.ndarray:
        m = len(self.feature_names)
        return self.relations.dependants(m) if self.relations else np.zeros((m, m), dtype=bool)

    @property
    def derived(self) -> np.ndarray:
        return np.asarray(self.dependants.any(axis=0))

    def with_consequences(self, X: np.ndarray, X_f: np.ndarray) -> np.ndarray:
        """``X_f`` (scaled, any leading shape) with every derived metric recomputed from its inputs' change."""
        if not self.relations or self.scaler is None:
            return np.asarray(X_f, dtype=np.float64)
        X_f = np.asarray(X_f, dtype=np.float64)
        base = self.scaler.inverse_transform(np.asarray(X).reshape(-1, X.shape[-1])).reshape(X.shape)
        target = self.scaler.inverse_transform(X_f.reshape(-1, X_f.shape[-1])).reshape(X_f.shape)
        moved = self.relations.apply(base, target)
        out = self.scaler.transform(moved.reshape(-1, X_f.shape[-1])).reshape(X_f.shape)
        # Columns the relations did not touch keep their exact scaled values (no round trip through units).
        derived = self.derived
        return np.where(derived, out, X_f)


def resolve_constraints(
    schema: Schema,
    scaler: RangeScaler,
    settings: FeedbackSettings,
    expert_table: np.ndarray | None = None,
    *,
    advice_range: str | None = None,
    valid_from_data: np.ndarray | None = None,
    whole: np.ndarray | None = None,
    plausibility: float | None = None,
) -> Constraints:
    """Turn the schema and the user's settings into scaled constraints, checking every name and range.

    ``expert_table`` (101, m, original units) is the experts' quantile table of the training data;
    ``advice_range`` overrides the settings' policy (the paper's NNFB always searches the data's range);
    ``plausibility`` is the β the bundle chose for NNFB (:mod:`nnfb.plausibility`), carried to the method.
    """
    names = schema.names
    if settings.max_changes < 1:
        raise InputError(f"max_changes must be at least 1, got {settings.max_changes}.")
    unknown = sorted((set(settings.frozen) | set(settings.bounds_dict)) - set(names))
    if unknown:
        raise InputError(f"Unknown feature {quote(unknown[0])} in bounds/freeze; known features: {names_text(names)}.")
    ranges = resolve_ranges(
        schema,
        scaler.minimum,
        scaler.maximum,
        expert_table,
        bounds=settings.bounds_dict,
        policy=advice_range or settings.advice_range,
        quantile=settings.expert_quantile,
        valid_from_data=valid_from_data,
    )
    lower = np.array([scaler.transform_value(i, v) for i, v in enumerate(ranges.lower)])
    upper = np.array([scaler.transform_value(i, v) for i, v in enumerate(ranges.upper)])
    relations = Relations.from_schema(schema)
    derived = relations.derived_mask(len(names))
    frozen = np.array([(not s.mutable) or s.name in settings.frozen for s in schema.features])
    # A range of one value (every expert records the same setting) is still advice: set it to that value.
    mutable = ~frozen & ~scaler.constant & ~derived
    notes = list(ranges.warnings)
    for j, spec in enumerate(schema.features):
        if spec.name not in settings.bounds_dict:
            continue
        if not spec.mutable or spec.name in settings.frozen:
            why = 'the schema marks it not changeable ("mutable": false)' if not spec.mutable else "it is frozen"
            notes.append(
                f"The allowed range given for {quote(spec.name)} has no effect: {why}, so no suggestion changes it."
            )
        elif whole is not None and whole[j] and np.greater(*whole_number_ends(ranges.lower[j], ranges.upper[j])):
            notes.append(
                f"{quote(spec.name)} is a whole number in every training stroke and its allowed range "
                f"[{ranges.lower[j]:g}, {ranges.upper[j]:g}] holds none, so no suggestion changes it; widen it to "
                "include a whole number."
            )
    if len(notes) > len(ranges.warnings):
        ranges = replace(ranges, warnings=tuple(notes))
    quantiles = None
    if expert_table is not None:
        quantiles = scaler.transform(np.asarray(expert_table, dtype=np.float64))
    return Constraints(
        lower,
        upper,
        mutable,
        settings.max_changes,
        names,
        ranges,
        scaler,
        relations if relations else None,
        derived & frozen,
        quantiles,
        None if whole is None else np.asarray(whole, dtype=bool),
        None if plausibility is None else float(plausibility),
    )


@dataclass(frozen=True, eq=False)
class FeedbackProblem:
    """Novice strokes ``X`` (scaled, shape (n, m)) and the constraints a feedback must respect."""

    X: np.ndarray
    constraints: Constraints

    @property
    def n_strokes(self) -> int:
        return self.X.shape[0]

    @property
    def max_changes(self) -> int:
        return self.constraints.max_changes

    @cached_property
    def mutable(self) -> np.ndarray:
        """What a method may set: the constraints' mutable metrics, less the inputs of a frozen derived metric.
        Changing such an input moves the metric the educator froze (drill speed = length / duration: a new length
        at the same duration is a new speed), so no change of it is allowed — only a change of several inputs in
        exact step would be, which no search finds on a grid. Left in, a method that rates changes without their
        consequences (the paper's NNFB, the exhaustive grid, the forest baselines) chose one and had it refused:
        "no change" for strokes that other metrics could help."""
        c = self.constraints
        if c.frozen_derived is None or not c.frozen_derived.any() or c.relations is None:
            return c.mutable
        return c.mutable & ~c.dependants[:, c.frozen_derived].any(axis=1)

    def take(self, rows: slice | np.ndarray) -> FeedbackProblem:
        """The same problem for a subset of the strokes."""
        return FeedbackProblem(self.X[rows], self.constraints)

    def stroke_bounds(self) -> tuple[np.ndarray, np.ndarray]:
        """Per-stroke bounds (n, m): a metric a method may not set has a = b = x_i (the paper's convention)."""
        c = self.constraints
        lower = np.where(self.mutable, c.lower, self.X)
        upper = np.where(self.mutable, c.upper, self.X)
        return lower, upper

    def advice_bounds(self) -> tuple[np.ndarray, np.ndarray]:
        """Per-stroke bounds for a search that recomputes derived metrics itself (NNFB's advice): as
        :meth:`stroke_bounds`, but a derived metric that is not frozen keeps its advice range, since a change of
        its inputs may move it within that range (a method that cannot follow relations must not use this)."""
        c = self.constraints
        movable = self.mutable | (c.derived & ~self._frozen_derived)
        return np.where(movable, c.lower, self.X), np.where(movable, c.upper, self.X)

    @property
    def _frozen_derived(self) -> np.ndarray:
        c = self.constraints
        return c.frozen_derived if c.frozen_derived is not None else np.zeros(len(c.feature_names), dtype=bool)

    def start(self) -> np.ndarray:
        """Where a search starts: the stroke, with mutable values outside their bounds moved onto them."""
        c = self.constraints
        return np.where(self.mutable, np.clip(self.X, c.lower, c.upper), self.X)

    def finalise(self, X_f: np.ndarray) -> np.ndarray:
        """A method's targets with derived metrics recomputed; a target whose consequence leaves its advice range
        or moves a frozen metric is not allowed and falls back to the stroke itself (no change)."""
        c = self.constraints
        X_f = np.asarray(X_f, dtype=np.float64)
        if c.relations is None or X_f.shape != self.X.shape:
            return X_f
        out = c.with_consequences(self.X, X_f)
        derived = c.derived
        moved = changed_mask(self.X, out) & derived[None, :]
        bad = moved & ((out < c.lower - BOUND_ATOL) | (out > c.upper + BOUND_ATOL))
        if c.frozen_derived is not None:
            bad |= moved & c.frozen_derived[None, :]
        refused = bad.any(axis=1)
        return np.where(refused[:, None], self.X, out)


def changed_mask(X: np.ndarray, X_f: np.ndarray) -> np.ndarray:
    return np.abs(np.asarray(X_f) - np.asarray(X)) > CHANGE_ATOL


def check_targets(problem: FeedbackProblem, X_f: np.ndarray) -> list[str | None]:
    """For each stroke, ``None`` if the target obeys every constraint, else the reason it does not.

    Counted against C: the metrics changed directly. Derived metrics must equal their recomputation from the
    target's inputs, stay in range when they move, and never move when frozen. Vectorised: the reasons are only
    spelled out for the (normally no) strokes that break something.
    """
    X_f = np.asarray(X_f, dtype=np.float64)
    c = problem.constraints
    if X_f.shape != problem.X.shape:
        return [f"target has shape {X_f.shape}, expected {problem.X.shape}"] * problem.n_strokes
    changed = changed_mask(problem.X, X_f)
    derived = c.derived[None, :]
    frozen_derived = (c.frozen_derived if c.frozen_derived is not None else np.zeros_like(c.derived))[None, :]
    direct = changed & ~derived
    finite = np.isfinite(X_f)
    too_many = direct.sum(axis=1) > c.max_changes
    frozen_moved = (direct & ~c.mutable[None, :]) | (changed & frozen_derived)
    with np.errstate(invalid="ignore"):
        outside = changed & ((X_f < c.lower - BOUND_ATOL) | (X_f > c.upper + BOUND_ATOL))
    if c.relations is not None:
        expected = c.with_consequences(problem.X, X_f)
        inconsistent = derived & ~np.isclose(X_f, expected, rtol=CONSEQUENCE_RTOL, atol=CHANGE_ATOL)
    else:
        inconsistent = np.zeros_like(changed)
    bad = ~finite.all(axis=1) | too_many | frozen_moved.any(axis=1) | outside.any(axis=1) | inconsistent.any(axis=1)
    reasons: list[str | None] = [None] * problem.n_strokes
    names = c.feature_names
    for i in np.flatnonzero(bad):
        problems = []
        if not finite[i].all():
            problems.append("non-finite value")
        if too_many[i]:
            problems.append(f"{int(direct[i].sum())} changes > C = {c.max_changes}")
        if frozen_moved[i].any():
            problems.append(f"frozen {[names[j] for j in np.flatnonzero(frozen_moved[i])]} changed")
        if outside[i].any():
            problems.append(f"{[names[j] for j in np.flatnonzero(outside[i])]} outside bounds")
        if inconsistent[i].any():
            problems.append(f"{[names[j] for j in np.flatnonzero(inconsistent[i])]} not recomputed")
        reasons[i] = "; ".join(problems)
    return reasons


def verify_targets(problem: FeedbackProblem, X_f: np.ndarray, method: str) -> None:
    """Raise :class:`ConstraintViolation` if any target breaks a constraint (a bug in ``method``)."""
    for i, reason in enumerate(check_targets(problem, X_f)):
        if reason is not None:
            raise ConstraintViolation(f"Method {method!r} broke a constraint on stroke {i}: {reason}.")
