"""Per-stroke random draws (stroke_uniforms) and each method's batch_block: a stroke's target does not depend on
the strokes searched with it, as the protocol's chunked cluster runs and chunked feedback rely on."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from nnfb.bundle import ModelBundle, train_bundle
from nnfb.constraints import FeedbackProblem, FeedbackSettings
from nnfb.methods import METHODS, get_method
from nnfb.methods.base import stroke_uniforms
from tests.conftest import make_table

finite = st.floats(min_value=-1e6, max_value=1e6, allow_nan=False, width=64)


@settings(max_examples=60, deadline=None)
@given(
    X=arrays(np.float64, st.tuples(st.integers(1, 30), st.integers(1, 6)), elements=finite),
    seed=st.integers(0, 2**32),
    data=st.data(),
)
def test_a_stroke_draws_the_same_numbers_in_any_batch(X, seed, data):
    draws = stroke_uniforms(np.random.default_rng(seed), X, 3)
    assert draws.shape == (len(X), 3) and ((draws >= 0) & (draws < 1)).all()
    rows = data.draw(st.lists(st.integers(0, len(X) - 1), min_size=1, max_size=40))
    assert np.array_equal(stroke_uniforms(np.random.default_rng(seed), X[rows], 3), draws[rows])


def test_draws_change_with_the_seed_and_the_stroke_and_look_uniform():
    X = np.random.default_rng(0).random((20_000, 6))
    a = stroke_uniforms(np.random.default_rng(1), X, 2)
    b = stroke_uniforms(np.random.default_rng(2), X, 2)
    assert np.mean(a == b) < 1e-3
    # Uniform enough for a baseline: each decile holds about a tenth; the two draws of a stroke are unrelated.
    counts = np.histogram(a[:, 0], bins=10, range=(0, 1))[0] / len(X)
    assert np.abs(counts - 0.1).max() < 0.01
    assert abs(np.corrcoef(a[:, 0], a[:, 1])[0, 1]) < 0.03
    # -0.0 and 0.0 are the same value, so the same stroke.
    zero = np.zeros((1, 3))
    assert np.array_equal(
        stroke_uniforms(np.random.default_rng(1), -zero, 1), stroke_uniforms(np.random.default_rng(1), zero, 1)
    )


@pytest.fixture(scope="module")
def bundle() -> ModelBundle:
    return train_bundle(
        make_table(n=900, seed=4),
        kinds=("nn", "forest"),
        params={"nn": {"hidden_size": 8, "max_epochs": 3}, "forest": {"n_estimators": 15, "max_depth": 5}},
        random_state=0,
    )


@pytest.mark.parametrize("name", sorted(n for n, cls in METHODS.items() if cls.batch_block is not None))
def test_splitting_at_multiples_of_the_batch_block_changes_no_target(bundle, name):
    method = get_method(name)
    block = method.batch_block
    # Enough strokes for two blocks and a remainder (NNFB's block is 2048 strokes; the others search stroke by
    # stroke, and a few dozen strokes are enough for them).
    n = 2 * block + 37 if block > 1 else 45
    problem = FeedbackProblem(
        np.random.default_rng(3).random((n, len(bundle.feature_names))), bundle.constraints(FeedbackSettings())
    )
    model = bundle.model(method.model_kind)
    whole = method.search(model, problem, np.random.default_rng(11)).X_f
    size = block if block > 1 else 7
    parts = [
        method.search(model, problem.take(slice(start, start + size)), np.random.default_rng(11)).X_f
        for start in range(0, n, size)
    ]
    assert np.array_equal(np.concatenate(parts), whole)


def test_random_methods_do_not_depend_on_the_order_of_the_strokes(bundle):
    problem = FeedbackProblem(np.random.default_rng(5).random((30, 6)), bundle.constraints(FeedbackSettings()))
    order = np.random.default_rng(6).permutation(30)
    for name in ("rr", "ri"):
        method, model = get_method(name), bundle.model("forest")
        whole = method.search(model, problem, np.random.default_rng(8)).X_f
        shuffled = method.search(model, problem.take(order), np.random.default_rng(8)).X_f
        assert np.array_equal(shuffled, whole[order]), name
