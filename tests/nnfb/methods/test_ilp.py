"""The ILP baseline against brute force: every combination of threshold cells, for C = 1, 2 and 3."""

from __future__ import annotations

import itertools

import numpy as np
import pytest
from sklearn.ensemble import RandomForestClassifier

from nnfb.constraints import Constraints, FeedbackProblem, check_targets
from nnfb.errors import InputError
from nnfb.methods.forest_search import cell_of, cell_values, feasible_range
from nnfb.methods.ilp import ILP
from nnfb.models.forest import RandomForestModel

M = 4


@pytest.fixture(scope="module")
def forest() -> RandomForestModel:
    rng = np.random.default_rng(11)
    X = rng.random((1500, M))
    y = ((X[:, 0] + 0.5 * X[:, 1] - 0.7 * X[:, 2] + 0.3 * X[:, 3] + rng.normal(0, 0.3, 1500)) > 0.5).astype(int)
    sk = RandomForestClassifier(n_estimators=10, max_depth=4, min_samples_leaf=10, random_state=0, n_jobs=1)
    return RandomForestModel.from_sklearn(sk.fit(X, y))


def brute_force(model: RandomForestModel, x, lower, upper, mutable, max_changes) -> float:
    """Best H over every combination of the forest's threshold cells (all thresholds, no pruning) with ≤ C
    changed features, values inside [a, b]; x's own value where a feature does not change."""
    low, high = feasible_range(lower, upper)
    options = []
    for f in range(M):
        values = [x[f]]
        if mutable[f] and low[f] <= high[f]:
            t = model.feature_thresholds_[f]
            own = cell_of(t, np.float32(x[f]))
            values += [v for k, v in enumerate(cell_values(t, low[f], high[f])) if k != own and not np.isnan(v)]
        options.append(values)
    # Every combination with at most C features off their own value (index 0): for each set of at most C changed
    # features, every choice of one of their other values; the same rows as filtering the whole product, without
    # walking the millions of combinations that change more.
    changeable = [f for f in range(M) if len(options[f]) > 1]
    blocks = []
    for c in range(min(max_changes, len(changeable)) + 1):
        for changed in itertools.combinations(changeable, c):
            grids = np.meshgrid(*(options[f][1:] for f in changed), indexing="ij")
            block = np.tile(np.array([o[0] for o in options]), (grids[0].size if grids else 1, 1))
            for f, grid in zip(changed, grids, strict=True):
                block[:, f] = grid.ravel()
            blocks.append(block)
    return float(model.expert_probability(np.concatenate(blocks)).max())


def random_case(rng: np.random.Generator):
    x = rng.random(M) * 1.2 - 0.1  # sometimes outside the training range
    lower, upper = np.zeros(M), np.ones(M)
    if rng.random() < 0.5:  # narrowed bounds, often excluding x itself
        lower = rng.random(M) * 0.6
        upper = lower + rng.random(M) * 0.5
    mutable = rng.random(M) > 0.25
    return x, np.where(mutable, lower, x), np.where(mutable, upper, x), mutable


@pytest.mark.parametrize("max_changes", [1, 2, 3])
@pytest.mark.parametrize("solver", ["auto", "milp"])
def test_optimum_equals_brute_force(forest, max_changes, solver) -> None:
    rng = np.random.default_rng(100 + max_changes)
    method = ILP(solver=solver)
    for _ in range(12 if max_changes == 1 else 8):
        x, lower, upper, mutable = random_case(rng)
        solution = method.solve(forest, x, lower, upper, mutable, max_changes)
        expected = brute_force(forest, x, lower, upper, mutable, max_changes)
        assert solution.optimal
        assert solution.value == pytest.approx(expected, abs=1e-9)
        assert forest.expert_probability(solution.x_f[None])[0] == solution.value
        problem = FeedbackProblem(x[None], Constraints(lower, upper, mutable, max_changes, tuple("abcd")))
        assert check_targets(problem, solution.x_f[None]) == [None]


def test_search_reports_optimal_and_per_stroke_seconds(forest) -> None:
    rng = np.random.default_rng(5)
    X = rng.random((6, M))
    problem = FeedbackProblem(X, Constraints(np.zeros(M), np.ones(M), np.ones(M, bool), 2, tuple("abcd")))
    out = ILP().search(forest, problem, np.random.default_rng(0))
    assert out.X_f.shape == X.shape and out.seconds.shape == (6,) and (out.seconds > 0).all()
    assert out.optimal is not None and out.optimal.all()
    assert (forest.expert_probability(out.X_f) >= forest.expert_probability(X)).all()


def test_time_limit_returns_the_best_found_and_says_so(forest) -> None:
    rng = np.random.default_rng(8)
    hits = 0
    for _ in range(6):
        x, lower, upper, mutable = random_case(rng)
        mutable = np.ones(M, bool)
        lower, upper = np.zeros(M), np.ones(M)
        stopped = ILP(solver="milp", time_limit=1e-6).solve(forest, x, lower, upper, mutable, 3)
        exact = ILP().solve(forest, x, lower, upper, mutable, 2)  # the exact pair optimum is always a floor
        assert stopped.value >= exact.value - 1e-12
        assert forest.expert_probability(stopped.x_f[None])[0] == stopped.value
        hits += not stopped.optimal
    assert hits >= 1  # a microsecond is not enough to prove optimality of every stroke


def test_parameters_are_checked(forest) -> None:
    problem = FeedbackProblem(
        np.zeros((1, M)), Constraints(np.zeros(M), np.ones(M), np.ones(M, bool), 1, tuple("abcd"))
    )
    for params, message in [
        ({"time_limit": 0}, "time_limit"),
        ({"mip_rel_gap": 1}, "mip_rel_gap"),
        ({"solver": "cplex"}, "solver"),
    ]:
        with pytest.raises(InputError, match=message):
            ILP(**params).search(forest, problem, np.random.default_rng(0))
