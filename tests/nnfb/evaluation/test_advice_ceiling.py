"""benchmarks/advice_ceiling.py: on a toy problem the oracle equals a brute force over the same candidates, one
candidate at a time through the protocol's own finalise and check, and is never below a target it is given."""

from __future__ import annotations

import importlib.util
import sys
from itertools import product

import numpy as np
import pytest

from nnfb.constraints import FeedbackProblem, FeedbackSettings, check_targets, resolve_constraints
from nnfb.data import EXPERT, NOVICE
from nnfb.scaling import RangeScaler
from tests.conftest import ROOT
from tests.schemas import speed_relation_schema

SCHEMA = speed_relation_schema()
NAMES = ("stroke_length", "drill_speed", "duration", "force")


@pytest.fixture(scope="module")
def ceiling():
    name = "benchmarks_advice_ceiling"
    spec = importlib.util.spec_from_file_location(name, ROOT / "benchmarks" / "advice_ceiling.py")
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    sys.modules[name] = module  # its dataclasses look their module up while the file runs
    spec.loader.exec_module(module)
    return module


class Threshold:
    """A stand-in classifier: expert when column ``column`` (scaled) is above (or below) ``cut``."""

    def __init__(self, column: int, cut: float, above: bool) -> None:
        self.column, self.cut, self.above = column, cut, above

    def predict(self, X: np.ndarray) -> np.ndarray:
        return np.where((X[:, self.column] > self.cut) == self.above, EXPERT, NOVICE)


CLASSIFIERS = {
    "long": Threshold(0, 0.6, True),
    "fast": Threshold(1, 0.55, True),  # the derived metric: only a change of length or duration moves it
    "short_time": Threshold(2, 0.35, False),
    "force": Threshold(3, 0.7, True),
    "not_too_long": Threshold(0, 0.85, False),
}


def toy_problem(max_changes: int = 1) -> FeedbackProblem:
    rng = np.random.default_rng(4)
    n = 30
    length, duration, force = rng.uniform(1, 10, n), rng.uniform(0.2, 2.0, n), rng.uniform(0, 1, n)
    speed = length / duration * rng.normal(1, 0.05, n)
    X = np.column_stack([length, speed, duration, force])
    scaler = RangeScaler.fit(X, NAMES)
    # A narrow advice range for the derived speed: some changes of length or duration are refused by finalise.
    lo, hi = np.quantile(speed, [0.2, 0.9])
    settings = FeedbackSettings.create(
        max_changes, bounds={"drill_speed": (lo, hi), "force": (0.1, 0.9)}, advice_range="data"
    )
    return FeedbackProblem(scaler.transform(X), resolve_constraints(SCHEMA, scaler, settings))


@pytest.fixture(scope="module")
def problem() -> FeedbackProblem:
    return toy_problem()


def brute_force(problem: FeedbackProblem, grid: int, extra: np.ndarray, classifier: str | None = None):
    """Per stroke, every candidate alone (the stroke, ``extra``'s target, each mutable metric × each level):
    finalised and checked one at a time; most expert labels (of ``classifier``, or all), ties to the smallest
    L1 change, then the first."""
    lower, upper = problem.stroke_bounds()
    names = [classifier] if classifier else list(CLASSIFIERS)
    out = problem.X.copy()
    for i in range(problem.n_strokes):
        one = problem.take(slice(i, i + 1))
        x = problem.X[i]
        candidates = [x.copy(), extra[i].copy()]
        for j, level in product(np.flatnonzero(problem.mutable), np.linspace(0, 1, grid)):
            candidate = x.copy()
            candidate[j] = lower[i, j] + level * (upper[i, j] - lower[i, j])
            candidates.append(candidate)
        best, best_key = None, None
        for number, candidate in enumerate(candidates):
            final = one.finalise(candidate[None, :])
            valid = check_targets(one, final)[0] is None
            votes = sum(int(valid and CLASSIFIERS[n].predict(final)[0] == EXPERT) for n in names)
            size = 0.0 if number == 0 else (np.abs(final[0] - x).sum() if valid else np.inf)
            key = (-votes, size)
            if best_key is None or key < best_key:
                best, best_key = candidate, key
        out[i] = best
    return out


def test_the_oracle_equals_brute_force_and_is_never_below_a_given_target(ceiling, problem):
    grid = 7
    # An "extra" target: force set to a value off the grid (a method's own suggestion).
    extra = problem.X.copy()
    extra[:, 3] = problem.constraints.lower[3] + 0.61 * (problem.constraints.upper[3] - problem.constraints.lower[3])
    # Few candidate rows per chunk: the chunking must not change a target.
    oracle = ceiling.oracle_targets(problem, CLASSIFIERS, grid=grid, extra=[extra], candidate_rows=50)
    assert np.array_equal(oracle.votes, brute_force(problem, grid, extra))
    for name in CLASSIFIERS:
        assert np.array_equal(oracle.per_classifier[name], brute_force(problem, grid, extra, name)), name

    def votes(X_raw: np.ndarray) -> np.ndarray:
        final = problem.finalise(X_raw)
        valid = np.array([r is None for r in check_targets(problem, final)])
        return sum((c.predict(final) == EXPERT) & valid for c in CLASSIFIERS.values())

    assert np.array_equal(oracle.n_votes, votes(oracle.votes))
    assert (oracle.n_votes >= votes(extra)).all() and (oracle.n_votes >= votes(problem.X)).all()
    assert (votes(oracle.grid_only) <= oracle.n_votes).all()
    # The toy case exercises what it is meant to: candidates whose consequence is refused (finalise falls back to
    # the stroke), strokes a change improves, and strokes kept unchanged (no change gets more votes).
    raw = ceiling.candidates_for(problem, ceiling.candidate_groups(problem, grid), [extra])
    k = raw.shape[1]
    flat, base = raw.reshape(-1, 4), np.repeat(problem.X, k, axis=0)
    refused = (flat != base).any(axis=1) & (FeedbackProblem(base, problem.constraints).finalise(flat) == base).all(
        axis=1
    )
    assert refused.any()
    assert (oracle.n_votes > votes(problem.X)).any()
    assert (oracle.votes == problem.X).all(axis=1).any()


def test_a_restricted_oracle_changes_only_allowed_metrics(ceiling, problem):
    allowed = np.zeros(problem.X.shape, dtype=bool)
    allowed[:, 3] = True  # force only
    oracle = ceiling.oracle_targets(problem, CLASSIFIERS, grid=9, allowed={"force": allowed})
    moved = problem.finalise(oracle.restricted["force"]) != problem.X
    assert not moved[:, [0, 1, 2]].any() and moved[:, 3].any()
    forced = np.where(np.isin(np.arange(4), [3])[None, :], oracle.restricted["force"], problem.X)
    assert np.array_equal(oracle.restricted["force"], forced)
    assert (problem.finalise(oracle.must_change) != problem.X).any(axis=1).all()  # every stroke changes one metric


def test_the_pair_grid_reaches_two_changes_and_at_least_the_single_ones(ceiling, problem):
    two = toy_problem(max_changes=2)
    single = ceiling.oracle_targets(problem, CLASSIFIERS, grid=5)
    pairs = ceiling.oracle_targets(two, CLASSIFIERS, grid=5, pair_grid=5)
    assert (pairs.n_votes >= single.n_votes).all() and (pairs.n_votes > single.n_votes).any()
    assert all(r is None for r in check_targets(two, two.finalise(pairs.votes)))
