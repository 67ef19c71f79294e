"""The interface every feedback method implements.

A method receives a :class:`~nnfb.constraints.FeedbackProblem` (novice strokes in scaled units, bounds, frozen
features, C) and the model it works on, and returns target strokes ``X_f`` plus the seconds spent per stroke.
It never converts units, builds sentences or verifies: :mod:`nnfb.feedback` does that once for all methods.
"""

from __future__ import annotations

import time
from abc import ABC, abstractmethod
from collections.abc import Callable
from dataclasses import dataclass
from itertools import combinations
from typing import Any, ClassVar

import numpy as np

from nnfb.constraints import Constraints, FeedbackProblem
from nnfb.params import HasParams
from nnfb.ranges import nearest_whole_numbers, whole_number_ends


@dataclass(frozen=True, eq=False)
class SearchOutput:
    """``X_f`` (n, m) scaled targets; ``seconds`` (n,) time per stroke; ``optimal`` (n,) proven optimum or None;
    ``details``: what a method knows beyond the target (NNFB's outcome, alternatives, ...), per stroke."""

    X_f: np.ndarray
    seconds: np.ndarray
    optimal: np.ndarray | None = None
    details: dict | None = None


@dataclass(frozen=True, eq=False)
class WholeNumbers:
    """The metrics a problem keeps whole (``Constraints.whole``: counts, zoom steps, recorded as whole numbers by
    every training stroke) and the scale between their original units (``minimum + scaled · span``) and the scaled
    units methods search in. Every method sets such a metric only to a whole number inside its bounds."""

    mask: np.ndarray  # (m,)
    minimum: np.ndarray  # (m,)
    span: np.ndarray  # (m,)

    @classmethod
    def of(cls, problem: FeedbackProblem) -> WholeNumbers | None:
        """The problem's whole-number metrics; None when it has none (then every method searches as it always did)."""
        c = problem.constraints
        if c.scaler is None or c.whole is None or not np.any(c.whole):
            return None
        return cls(np.asarray(c.whole, dtype=bool), c.scaler.minimum, c.scaler.span)

    @property
    def columns(self) -> list[int]:
        return np.flatnonzero(self.mask).tolist()

    def original(self, scaled: np.ndarray | float, j: int) -> np.ndarray:
        return self.minimum[j] + np.asarray(scaled) * self.span[j]

    def scaled(self, whole: np.ndarray | float, j: int) -> np.ndarray:
        """Whole numbers of metric ``j`` in scaled units, computed as the scaler does (so a record's whole number,
        scaled again, is the very value searched)."""
        return (np.asarray(whole, dtype=np.float64) - self.minimum[j]) / self.span[j]

    def ends(self, lower: np.ndarray | float, upper: np.ndarray | float, j: int) -> tuple[np.ndarray, np.ndarray]:
        """The smallest and largest whole number (original units) inside scaled bounds of metric ``j``."""
        return whole_number_ends(self.original(lower, j), self.original(upper, j))

    def nearest(
        self, values: np.ndarray, lower: np.ndarray | float, upper: np.ndarray | float, j: int
    ) -> tuple[np.ndarray, np.ndarray]:
        """``(nearest, inside)`` in scaled units: the whole number nearest each scaled value of metric ``j`` inside
        the scaled bounds, and whether they hold one (where not, ``nearest`` is meaningless)."""
        near, inside = nearest_whole_numbers(self.original(values, j), self.original(lower, j), self.original(upper, j))
        return self.scaled(near, j), inside

    def nearest_or_own(
        self, values: np.ndarray, lower: np.ndarray | float, upper: np.ndarray | float, own: np.ndarray, j: int
    ) -> np.ndarray:
        """Each scaled value of metric ``j`` at the whole number nearest it inside the bounds; where the bounds hold
        none, the stroke's ``own`` value (not moved, so no candidate changes the metric)."""
        nearest, inside = self.nearest(values, lower, upper, j)
        return np.where(inside, nearest, own)


class FeedbackMethod(HasParams, ABC):
    """Base class: a method declares what it is in its class statement and its hyper-parameters as fields.

    ``class RandomRandom(FeedbackMethod, name="rr", short_name="RR", model_kind="forest", label="RR — ...")``:
    ``name`` is the registry name (as on the command line), ``short_name`` the tag in tables, ``label`` a few
    words for pickers, ``model_kind`` the bundle model it searches on ("nn" or "forest"). A subclass of a method
    inherits what it does not give. Hyper-parameters are ``@dataclass(kw_only=True, eq=False)`` fields: the
    constructor only stores them, so ``get_params``/``set_params``/``params``/``params_key``
    (:class:`~nnfb.params.HasParams`) read them back, and ``validate_params`` (``search`` calls it first) checks
    their types and ranges.
    """

    name: ClassVar[str]
    short_name: ClassVar[str] = ""
    label: ClassVar[str] = ""
    model_kind: ClassVar[str]
    # A stroke's target depends only on the strokes of its block of this many, counted from the first stroke of
    # the problem: 1 = on the stroke alone, None = on the whole problem. Splitting a problem at multiples of it
    # changes no target (the evaluation protocol splits a method's strokes into tasks only there).
    batch_block: ClassVar[int | None] = None

    def __init_subclass__(
        cls,
        *,
        name: str | None = None,
        short_name: str | None = None,
        label: str | None = None,
        model_kind: str | None = None,
        **kwargs: Any,
    ) -> None:
        super().__init_subclass__(**kwargs)
        declared = {"name": name, "short_name": short_name, "label": label, "model_kind": model_kind}
        for key, value in declared.items():
            if value is not None:
                setattr(cls, key, value)

    def params_name(self) -> str:
        return self.name

    def applied_params(self, constraints: Constraints) -> dict[str, Any]:
        """The hyper-parameters as a search under ``constraints`` applies them (what records say it ran with):
        :meth:`get_params`, unless a method takes a default from the model (NNFB's β)."""
        return self.get_params()

    @abstractmethod
    def search(self, model: Any, problem: FeedbackProblem, rng: np.random.Generator) -> SearchOutput:
        """Targets for every stroke of ``problem``; ``rng`` is the only source of randomness allowed (a method
        that draws per stroke uses :func:`stroke_uniforms`, so that a stroke's draws do not depend on the others)."""


_GOLDEN = np.uint64(0x9E3779B97F4A7C15)


def _mix64(z: np.ndarray) -> np.ndarray:
    """SplitMix64's finaliser: a bijection of 64-bit words whose every output bit depends on every input bit."""
    z = (z ^ (z >> np.uint64(30))) * np.uint64(0xBF58476D1CE4E5B9)
    z = (z ^ (z >> np.uint64(27))) * np.uint64(0x94D049BB133111EB)
    return z ^ (z >> np.uint64(31))


def stroke_uniforms(rng: np.random.Generator, X: np.ndarray, draws: int) -> np.ndarray:
    """``draws`` uniform numbers in [0, 1) per stroke, shape (n, draws), from one draw of ``rng`` and each
    stroke's own values only.

    A stroke gets the same numbers whatever strokes it is searched with — alone, in any batch, in any chunk of a
    larger run — so a random method gives a stroke the same target in the protocol's chunked tasks, in chunked
    feedback and in a stream as in one call; two identical strokes get identical numbers. Counter-based
    (SplitMix64 over the stroke's bits and the draw's number), vectorised, O(n · (m + draws)).
    """
    X = np.ascontiguousarray(X, dtype=np.float64) + 0.0  # + 0.0 turns -0.0 into 0.0: equal values, equal bits
    key = rng.integers(0, np.iinfo(np.uint64).max, dtype=np.uint64, endpoint=True)
    with np.errstate(over="ignore"):  # 64-bit wrap-around is the arithmetic of the mixer
        h = np.full(X.shape[0], key, dtype=np.uint64)
        for column in X.view(np.uint64).T:
            h = _mix64((h ^ column) + _GOLDEN)
        counters = h[:, None] + _GOLDEN * np.arange(1, draws + 1, dtype=np.uint64)[None, :]
        bits = _mix64(counters)
    return (bits >> np.uint64(11)).astype(np.float64) * 2.0**-53


StrokeSearch = Callable[[int, np.ndarray, np.ndarray, np.ndarray], np.ndarray]
"""``target(i, x, lower, upper)``: the target of stroke ``i`` (scaled ``x`` and its per-stroke bounds)."""


def search_each(problem: FeedbackProblem, target: StrokeSearch) -> SearchOutput:
    """Search stroke by stroke with ``target``, timing each stroke alone (the methods that cannot batch)."""
    n = problem.n_strokes
    X_f = problem.X.copy()
    seconds = np.zeros(n)
    lower, upper = problem.stroke_bounds()
    for i in range(n):
        started = time.perf_counter()
        X_f[i] = target(i, problem.X[i], lower[i], upper[i])
        seconds[i] = time.perf_counter() - started
    return SearchOutput(X_f, seconds)


def subset_masks(n_features: int, max_changes: int, allowed: np.ndarray) -> np.ndarray:
    """Boolean masks (k, m) of every non-empty subset of ``allowed`` features with at most ``max_changes``."""
    idx = np.flatnonzero(allowed)
    masks = []
    for size in range(1, min(max_changes, len(idx)) + 1):
        for combo in combinations(idx, size):
            mask = np.zeros(n_features, dtype=bool)
            mask[list(combo)] = True
            masks.append(mask)
    return np.array(masks, dtype=bool).reshape(-1, n_features)
