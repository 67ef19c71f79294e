"""RR, RI, SV and ILP: constraints always hold, the exact ILP is never beaten, seeds reproduce, CLI end to end."""

from __future__ import annotations

import json

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from nnfb.bundle import ModelBundle, train_bundle
from nnfb.cli import main
from nnfb.constraints import Constraints, FeedbackProblem, FeedbackSettings, check_targets
from nnfb.feedback import generate_feedback
from nnfb.methods import METHODS, PAPER_METHODS, get_method
from nnfb.methods.forest_search import StrokeGeometry
from nnfb.methods.sv import split_vote
from tests.conftest import cli_files, make_table

FOREST_METHODS = ("rr", "ri", "sv", "ilp")
FOREST_PARAMS = {"n_estimators": 15, "max_depth": 5, "min_samples_leaf": 10}


@pytest.fixture(scope="module")
def table():
    return make_table(n=900, seed=4)


@pytest.fixture(scope="module")
def bundle(table) -> ModelBundle:
    return train_bundle(
        table,
        kinds=("nn", "forest"),
        params={"nn": {"hidden_size": 8, "max_epochs": 3}, "forest": FOREST_PARAMS},
        random_state=0,
    )


@pytest.fixture(scope="module")
def strokes(bundle, table) -> np.ndarray:
    """Scaled strokes the forest calls novice."""
    X = bundle.scale(table.X)
    return X[bundle.model("forest").expert_probability(X) < 0.5]


def test_registry_and_paper_methods() -> None:
    assert all(METHODS[name].model_kind == "forest" for name in FOREST_METHODS)
    assert PAPER_METHODS == ("nnfb", "rr", "ri", "sv", "ilp")


@st.composite
def cases(draw):
    m = 6
    rows = draw(st.lists(st.integers(0, 10**6), min_size=1, max_size=3))
    max_changes = draw(st.integers(1, 3))
    mutable = np.array(draw(st.lists(st.booleans(), min_size=m, max_size=m)))
    lower, upper = np.zeros(m), np.ones(m)
    for f in range(m):
        if draw(st.booleans()):
            a, b = sorted(draw(st.tuples(st.floats(-0.1, 1.1), st.floats(-0.1, 1.1))))
            lower[f], upper[f] = a, b
    mutable &= lower < upper
    return (
        rows,
        Constraints(lower, upper, mutable, max_changes, tuple(f"f{i}" for i in range(m))),
        draw(st.integers(0, 2**32 - 1)),
    )


@settings(max_examples=40, deadline=None, derandomize=True, suppress_health_check=[HealthCheck.too_slow])
@given(case=cases())
def test_constraints_hold_and_ilp_is_never_beaten(bundle, strokes, case) -> None:
    rows, constraints, seed = case
    problem = FeedbackProblem(strokes[[r % len(strokes) for r in rows]], constraints)
    forest = bundle.model("forest")
    before = forest.expert_probability(problem.X)
    after = {}
    for name in FOREST_METHODS:
        out = get_method(name).search(forest, problem, np.random.default_rng(seed))
        assert check_targets(problem, out.X_f) == [None] * problem.n_strokes, name
        assert out.seconds.shape == (problem.n_strokes,)
        after[name] = forest.expert_probability(out.X_f)
        if name != "rr":
            assert (after[name] >= before).all(), name
        if name in ("rr", "ri", "sv"):  # one change at most, whatever C is
            assert (np.abs(out.X_f - problem.X) > 1e-9).sum(axis=1).max() <= 1
    for name in ("rr", "ri", "sv"):
        assert (after["ilp"] >= after[name]).all(), name


def test_ilp_beats_every_method_on_many_strokes(bundle, strokes) -> None:
    forest = bundle.model("forest")
    constraints = bundle.constraints(FeedbackSettings.create(max_changes=1))
    problem = FeedbackProblem(strokes[:60], constraints)
    results = {
        n: forest.expert_probability(get_method(n).search(forest, problem, np.random.default_rng(1)).X_f)
        for n in FOREST_METHODS
    }
    for name in ("rr", "ri", "sv"):
        assert (results["ilp"] >= results[name]).all()
    # SV is a real search, not a no-op: on most novice strokes it finds an improving single change.
    assert (results["sv"] > forest.expert_probability(problem.X)).mean() > 0.5


@pytest.mark.parametrize("name", ["rr", "ri"])
def test_random_methods_reproduce_with_a_seed_and_vary_across_seeds(bundle, strokes, name) -> None:
    forest = bundle.model("forest")
    problem = FeedbackProblem(strokes[:40], bundle.constraints(FeedbackSettings()))
    method = get_method(name)
    first = method.search(forest, problem, np.random.default_rng(7)).X_f
    again = method.search(forest, problem, np.random.default_rng(7)).X_f
    other = method.search(forest, problem, np.random.default_rng(8)).X_f
    assert np.array_equal(first, again)
    assert not np.array_equal(first, other)


@pytest.mark.parametrize("name", ["sv", "ilp"])
def test_deterministic_methods_ignore_the_seed(bundle, strokes, name) -> None:
    forest = bundle.model("forest")
    problem = FeedbackProblem(strokes[:20], bundle.constraints(FeedbackSettings.create(max_changes=2)))
    method = get_method(name)
    a = method.search(forest, problem, np.random.default_rng(1)).X_f
    b = method.search(forest, problem, np.random.default_rng(2)).X_f
    assert np.array_equal(a, b)


def test_sv_follows_the_votes(bundle, strokes) -> None:
    """SV's change must be one that some novice-voting tree proposed: crossing into one of its expert leaves."""
    forest = bundle.model("forest")
    constraints = bundle.constraints(FeedbackSettings())
    lower, upper = FeedbackProblem(strokes, constraints).stroke_bounds()
    checked = 0
    for i in range(40):
        g = StrokeGeometry.of(forest, strokes[i], lower[i], upper[i])
        target = split_vote(forest, g, constraints.mutable)
        changed = np.flatnonzero(target != strokes[i])
        if not changed.size:
            continue
        reached = forest.apply(target[None])[0]
        own = forest.apply(strokes[i][None])[0]
        novice_trees = ~forest.leaf_votes_expert_[own]
        assert (forest.leaf_votes_expert_[reached] & novice_trees).any()
        checked += 1
    assert checked > 10


def test_generate_feedback_runs_every_paper_method(bundle, table) -> None:
    run = generate_feedback(
        bundle,
        table,
        methods="all",
        rows=list(range(40)),
        settings=FeedbackSettings.create(max_changes=2, frozen=["duration"]),
    )
    by_method = {r.method for r in run.results}
    assert by_method == set(PAPER_METHODS)
    for result in run.results:
        assert len(result.changes) <= 2
        assert all(c.feature != "duration" for c in result.changes)
        if result.method == "ilp" and result.predicted_novice:
            assert result.optimal is True
            assert result.p_expert_after >= result.p_expert_before


def test_cli_feedback_with_forest_methods(table, tmp_path, capsys) -> None:
    train, session = cli_files(tmp_path, table, 30)
    code = main(
        [
            "feedback",
            "--train",
            str(train),
            "--session",
            str(session),
            "--method",
            "rr,ri,sv,ilp",
            "--max-changes",
            "2",
            "--bound",
            "drill_force=0.2:0.9",
        ]
    )
    assert code == 0
    records = json.loads(capsys.readouterr().out)
    assert {r["method"] for r in records} == set(FOREST_METHODS)
    for record in records:
        for change in record["changes"]:
            if change["feature"] == "drill_force":
                assert 0.2 - 1e-9 <= change["to"] <= 0.9 + 1e-9
