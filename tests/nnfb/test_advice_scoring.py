"""Rating candidates on the network (nnfb.advice_scoring.Network): the same margins however often a stroke is
rated, at a cost that grows with the metric count, not with its square."""

from __future__ import annotations

import numpy as np

from nnfb.advice import AdviceSettings, ExpertProfile, Network, select


class _CountingWeights(np.ndarray):
    """W1ᵀ that counts the products ``X @ W1ᵀ`` of whole strokes X (the hidden layer of the strokes themselves)."""

    products = 0

    def __rmatmul__(self, other):
        type(self).products += 1
        return np.asarray(other) @ np.asarray(self)


def _network(m: int, hidden: int = 16, seed: int = 0) -> Network:
    rng = np.random.default_rng(seed)
    return Network(rng.normal(0, 1, (hidden, m)), rng.normal(0, 1, hidden), rng.normal(0, 1, hidden), 0.3)


def _counting(network: Network) -> Network:
    network.W1T = network.W1T.view(_CountingWeights)
    _CountingWeights.products = 0
    return network


def test_a_wide_tables_selection_computes_the_strokes_hidden_layer_once_not_once_per_metric():
    """On a 2,008-metric table NNFB's selection recomputed x0 · W1ᵀ for every metric it tried (m products of
    n × m × H each, so its cost grew with m²): the training's β choice took 294 of 322 s, and 120 strokes of
    feedback 200 s, over the paper's 1 s per stroke."""
    m, n = 60, 20
    rng = np.random.default_rng(1)
    experts = rng.uniform(0.2, 0.8, (200, m))
    profile = ExpertProfile.from_table(np.quantile(experts, np.linspace(0, 1, 101), axis=0))
    x0 = rng.uniform(0, 1, (n, m))
    lower, upper = np.zeros((n, m)), np.ones((n, m))
    network = _counting(_network(m))
    select(network, x0, lower, upper, np.ones(m, bool), 1, profile, AdviceSettings())
    assert _CountingWeights.products <= 2, _CountingWeights.products


def test_margins_are_the_same_numbers_whatever_was_rated_before():
    """The strokes' hidden layer is kept between calls: a new stroke table, or the same array changed in place,
    is rated afresh, and every margin equals that of a network that rates it for the first time."""
    m = 7
    rng = np.random.default_rng(2)
    kept = _network(m, seed=3)
    x0 = rng.uniform(0, 1, (1100, m))  # more than one chunk of 512 strokes
    for step in range(6):
        if step == 3:
            x0[5, 2] += 0.25  # the same array, changed in place
        elif step == 5:
            x0 = rng.uniform(0, 1, (30, m))
        cols = [step % m, (step + 2) % m]
        values = rng.uniform(0, 1, (4, len(x0), 2))
        fresh = _network(m, seed=3)
        np.testing.assert_array_equal(kept.margins_at(x0, cols, values), fresh.margins_at(x0, cols, values))
        slots = np.where(rng.random((3, len(x0), 2)) < 0.8, np.sort(rng.integers(0, m, (3, len(x0), 2)), axis=2), -1)
        slot_values = rng.uniform(0, 1, slots.shape)
        np.testing.assert_array_equal(
            kept.margins_of_slots(x0, slots, slot_values), fresh.margins_of_slots(x0, slots, slot_values)
        )
        np.testing.assert_array_equal(kept.margin(x0), fresh.margin(x0))
