"""The records of a batch are built in vectorised passes (targets, masks, drivers, alternatives, ratings by block of
rows): every record must be the one a smaller batch gives, and every rating the single product's.

Before/after on the sample data (records of 3,000 strokes by nnfb and nnfb-paper, byte for byte):
``benchmarks/bench_latency.py --records OUT.json`` on both checkouts, then compare the files."""

from __future__ import annotations

import numpy as np
import pytest

from nnfb import generate_feedback
from nnfb.data import NOVICE
from nnfb.models.network import TrainedNetwork


def _same(a, b) -> bool:
    """Equal records, numbers to 1e-6: BLAS may round differently sized products apart in the last digit, and the
    alternatives' confidences come from the search's float32 ratings."""
    if isinstance(a, dict) and isinstance(b, dict):
        return a.keys() == b.keys() and all(_same(a[k], b[k]) for k in a if k != "seconds")
    if isinstance(a, (list, tuple)) and isinstance(b, (list, tuple)):
        return len(a) == len(b) and all(_same(x, y) for x, y in zip(a, b, strict=True))
    if isinstance(a, float) and isinstance(b, float):
        return abs(a - b) <= 1e-6 * max(1.0, abs(a))
    return a == b


def test_the_records_of_a_batch_are_those_of_its_parts(small_bundle, small_table):
    # (Not the paper's NNFB: the strokes of its chunk share the update's iteration count, see NNFB.batch_block.)
    method = "nnfb"
    rows = np.flatnonzero(small_table.labels == NOVICE)[:60]
    batch = generate_feedback(small_bundle, small_table, methods=method, rows=rows, only_novice=False).results
    assert any(r.alternatives for r in batch) and any(r.changes for r in batch) and any(r.drivers for r in batch)
    pieces = [
        r
        for part in (rows[:7], rows[7:31], rows[31:])
        for r in generate_feedback(small_bundle, small_table, methods=method, rows=part, only_novice=False).results
    ]
    assert all(_same(a.to_dict(), b.to_dict()) for a, b in zip(batch, pieces, strict=True))
    assert all(_same(a.target, b.target) for a, b in zip(batch, pieces, strict=True))


@pytest.mark.parametrize("n", [5, 700, 1100, 1500])
def test_margins_in_blocks_are_the_single_product(n):
    rng = np.random.default_rng(0)
    net = TrainedNetwork(rng.normal(size=(24, 5)), rng.normal(size=24), rng.normal(size=(2, 24)), rng.normal(size=2))
    X = rng.random((n, 5))  # one block; a block and a tail joined to it; three blocks
    for dtype in (np.float64, np.float32):
        W1, b1, W2, b2 = (a.astype(dtype) for a in (net.W1, net.b1, net.W2, net.b2))
        hidden = np.maximum(X.astype(dtype) @ W1.T + b1, 0.0)
        reference = (hidden @ (W2[1] - W2[0]) + (b2[1] - b2[0])).astype(np.float64)
        assert _same(net.decision_margin(X, dtype=dtype).tolist(), reference.tolist())
