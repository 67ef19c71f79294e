"""A fold's steps (nnfb.evaluation.protocol): test strokes searched in parts give the numbers of one search."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from nnfb.evaluation.steps import (
    FoldOptions,
    assemble_fold,
    evaluate_fold,
    method_parts,
    resolve_methods,
    score_targets,
    search_part,
    train_fold_classifiers,
    train_fold_models,
)
from nnfb.methods import METHODS
from nnfb.scaling import RangeScaler
from tests.nnfb.evaluation.conftest import FAST, MODEL_PARAMS, without_timings

OPTIONS = FoldOptions(
    model_params=MODEL_PARAMS,
    svm_train_size=FAST["svm_train_size"],
    latency_strokes=FAST["latency_strokes"],
    max_test_strokes=FAST["max_test_strokes"],
    random_state=5,
)


class _Block(METHODS["rr"]):  # only its batch_block matters to method_parts
    batch_block = 4


@given(n=st.integers(0, 500), chunk=st.integers(1, 120), block=st.sampled_from([1, 4, None]))
def test_parts_cover_the_strokes_in_order_cut_only_at_multiples_of_the_block(n, chunk, block):
    method = METHODS["rr"]() if block == 1 else _Block() if block == 4 else METHODS["exhaustive"]()
    parts = method_parts(method, n, chunk)
    assert parts[0][0] == 0 and parts[-1][1] == n
    assert all(a[1] == b[0] for a, b in zip(parts, parts[1:], strict=False))
    if block is None or n <= chunk:
        assert parts == [(0, n)]
    else:
        assert all(start % block == 0 for start, _ in parts)
        assert all(stop - start >= chunk for start, stop in parts[:-1])
        assert all(stop - start < chunk + block for start, stop in parts)
    assert method_parts(method, n, None) == [(0, n)]


@pytest.fixture(scope="module")
def fold(table):
    methods = resolve_methods(["nnfb", "rr", "ri", "sv"])
    return methods, train_fold_models(table, "N06", methods, OPTIONS), train_fold_classifiers(table, "N06", OPTIONS)


def test_scores_of_parts_equal_the_scores_of_one_search(fold, table):
    methods, models, classifiers = fold
    n = models.n_evaluated
    for method in methods:
        one = score_targets(models, classifiers, method, [search_part(models, method, 0, n)], OPTIONS)
        parts = [search_part(models, method, a, b) for a, b in method_parts(method, n, 7)]
        split = score_targets(models, classifiers, method, parts[::-1], OPTIONS)  # any order of arrival
        assert without_timings(split.to_dict()) == without_timings(one.to_dict()), method.name
    reference = evaluate_fold(table, "N06", methods, OPTIONS)
    scores = [score_targets(models, classifiers, m, [search_part(models, m, 0, n)], OPTIONS) for m in methods]
    assembled = assemble_fold(models.facts, classifiers.facts, scores)
    assert without_timings(assembled.to_dict()) == without_timings(reference.to_dict())


def test_parts_that_miss_strokes_are_refused(fold):
    methods, models, classifiers = fold
    method = methods[1]
    parts = [search_part(models, method, 0, 10), search_part(models, method, 11, models.n_evaluated)]
    with pytest.raises(ValueError, match="do not cover"):
        score_targets(models, classifiers, method, parts, OPTIONS)


def test_classifiers_on_another_scaling_are_refused(fold):
    _, models, classifiers = fold
    other = RangeScaler(
        models.facts.scaler.minimum - 1.0, models.facts.scaler.maximum, models.facts.scaler.feature_names
    )
    with pytest.raises(RuntimeError, match="scaling"):
        assemble_fold(models.facts, dataclasses.replace(classifiers.facts, scaler=other), [])


def test_the_classifiers_scaling_is_the_bundles(fold):
    _, models, classifiers = fold
    assert np.array_equal(models.bundle.scaler.minimum, classifiers.facts.scaler.minimum)
    assert np.array_equal(models.bundle.scaler.maximum, classifiers.facts.scaler.maximum)
