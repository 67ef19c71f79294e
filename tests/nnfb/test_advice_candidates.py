"""nnfb.advice_candidates: candidates kept as the columns they change."""

from __future__ import annotations

import numpy as np

from nnfb.advice_candidates import Block, Pool, Rules
from nnfb.advice_scoring import ExpertProfile, log_confidence


def _block(cols, vals):
    cols, vals = np.asarray(cols), np.asarray(vals, dtype=float)
    K, n = cols.shape[:2]
    zeros = np.zeros((K, n))
    return Block(cols, vals, zeros, zeros, zeros, zeros.astype(bool), zeros.astype(np.int64))


def test_a_pool_builds_each_candidate_as_its_stroke_with_its_own_columns_set():
    x0 = np.arange(8.0).reshape(2, 4)  # two strokes, four metrics
    two = _block([[[0, 2], [-1, 1]], [[1, 3], [-1, -1]]], [[[5.0, 6.0], [0.0, 7.0]], [[8.0, 9.0], [0.0, 0.0]]])
    one = _block([[[1], [3]]], [[[10.0], [20.0]]])  # K = 1: stroke 0 sets metric 1, stroke 1 metric 3
    pool = Pool([one, two], x0)
    expected = np.repeat(x0[None], 3, axis=0)
    expected[0, 0, 1], expected[0, 1, 3] = 10.0, 20.0
    expected[1, 0, [0, 2]] = 5.0, 6.0
    expected[1, 1, 1] = 7.0
    expected[2, 0, [1, 3]] = 8.0, 9.0  # stroke 1 of candidate 2 changes nothing (unused slots)
    assert len(pool) == 3
    assert np.array_equal(pool.cands, expected)
    index, rows = np.array([2, 0, 1]), np.array([0, 1, 1])
    assert np.array_equal(pool.rows(index, rows), expected[index, rows])
    cols, vals = pool.slots(index, rows)
    assert cols.tolist() == [[1, 3], [-1, 3], [-1, 1]]  # ascending, unused slots first


def test_rules_allow_a_candidate_within_its_bounds_that_sets_one_to_c_metrics_and_moves_nothing_still():
    x0 = np.full((1, 4), 0.5)  # one stroke, four metrics; metric 3 may not move (frozen derived)
    experts = np.linspace(0.0, 1.0, 101)[:, None] * np.ones(4)  # expert values uniform on [0, 1]: IQR 0.5
    profile = ExpertProfile.from_table(experts)
    changeable = np.array([True, True, False, False])
    still = np.array([False, False, False, True])
    rules = Rules(x0, np.full((1, 4), 0.2), np.full((1, 4), 0.8), changeable, still, 1, 1e-9, profile, 0.0)
    moved = [0, 1, 3]
    sub = np.array(
        [
            [[0.6, 0.5, 0.5]],  # sets metric 0: allowed
            [[0.9, 0.5, 0.5]],  # metric 0 out of its bounds
            [[0.6, 0.7, 0.5]],  # two metrics set, C = 1
            [[0.6, 0.5, 0.6]],  # moves the frozen derived metric 3
            [[0.5, 0.5, 0.5]],  # changes nothing
        ]
    )
    margin = np.zeros((5, 1))
    ok, quality, size, keys = rules.rate(moved, sub, margin)
    assert ok[:, 0].tolist() == [True, False, False, False, False]
    assert np.allclose(size[:, 0], [0.2, 0.8, 0.6, 0.2, 0.0])  # |change| / IQR of the metrics set directly
    assert keys[:, 0].tolist() == [1, 1, 3, 1, 0]
    assert np.allclose(quality, log_confidence(margin))  # plausibility 0: the confidence alone
