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


def test_every_alternative_offered_is_worth_coaching(monkeypatch):
    """An alternative that neither reaches expert nor raises the confidence noticeably ("decrease straightness from
    0.82 to 0.81; confidence then 0.34" on a stroke at 0.337, seen on the sample session) is not a change to coach:
    the records leave it out. The table: experts and novices differ in acceleration only, so a change of another
    metric barely moves the confidence."""
    import nnfb.feedback_records
    from nnfb.bundle import train_bundle
    from nnfb.data import validate_frame
    from nnfb.results import worth_coaching
    from tests.conftest import make_table

    frame = make_table(n=1500, seed=3).frame.copy()
    rng = np.random.default_rng(3)
    for name, low, high in (("straightness", 0.6, 1.0), ("drill_force", 0.1, 1.0), ("drill_speed", 10, 60)):
        frame[name] = rng.uniform(low, high, len(frame)).round(3)
    frame["stroke_length"] = (frame["drill_speed"] * frame["duration"]).round(3)
    table = validate_frame(frame, name="acceleration-only.csv", content_hash="acceleration-only")
    bundle = train_bundle(table, kinds=("nn",), params={"nn": {"hidden_size": 32, "max_epochs": 40}}, random_state=0)
    rows = np.flatnonzero(table.labels == NOVICE)

    def offered() -> list[tuple[float, float]]:
        records = generate_feedback(bundle, table, methods="nnfb", rows=rows).results
        return [(r.p_expert_before, a.p_expert_after) for r in records for a in r.alternatives]

    kept = offered()
    assert kept and all(worth_coaching(before, after) for before, after in kept)
    monkeypatch.setattr(nnfb.feedback_records, "worth_coaching", lambda before, after: True)
    everything = offered()
    assert any(not worth_coaching(before, after) for before, after in everything), "the rule removes something here"
    assert set(kept) <= set(everything)


def test_worth_coaching_is_a_noticeable_gain_or_expert():
    from nnfb.results import NOVICE_THRESHOLD, worth_coaching

    assert worth_coaching(0.30, NOVICE_THRESHOLD)  # reaches expert
    assert worth_coaching(0.30, 0.36)  # + 0.06 in confidence
    assert not worth_coaching(0.337, 0.339)  # + 0.002: within the confidence's own error
    assert worth_coaching(0.0001, 0.002)  # odds × 20 on a stroke far from expert
    assert not worth_coaching(0.0001, 0.00011)
    assert not worth_coaching(0.4, 0.38)  # a loss is never offered


def test_the_garbage_collector_is_paused_while_records_are_built_and_restored_after(
    small_bundle, small_table, monkeypatch
):
    """Records are built with the cyclic collector paused (its collections walked every object of the process,
    ~30 % of a batch), and it is left as it was found: on after a run, still off when the caller had turned it off."""
    import gc

    from nnfb.feedback_records import RecordWriter, collector_paused

    seen: list[bool] = []
    drivers = RecordWriter.drivers  # called while the records are built

    def spy(self, *args):
        seen.append(gc.isenabled())
        return drivers(self, *args)

    monkeypatch.setattr(RecordWriter, "drivers", spy)
    assert gc.isenabled()
    first = generate_feedback(small_bundle, small_table, methods=["nnfb", "nnfb-paper"], rows=range(60)).to_records()
    assert seen == [False, False] and gc.isenabled()

    gc.disable()
    try:
        again = generate_feedback(
            small_bundle, small_table, methods=["nnfb", "nnfb-paper"], rows=range(60)
        ).to_records()
        assert not gc.isenabled()
        with collector_paused():
            assert not gc.isenabled()
        assert not gc.isenabled()
    finally:
        gc.enable()
    assert [_same(a, b) for a, b in zip(first, again, strict=True)] == [True] * len(first)
    with pytest.raises(RuntimeError, match="inside"), collector_paused():
        raise RuntimeError("inside the block")
    assert gc.isenabled()  # restored when the block raises


def test_a_sentence_names_the_range_its_change_was_kept_in_when_it_is_not_the_experts(small_bundle, small_table):
    # Under the paper's data range or an educator's bound a target may lie outside the experts' range; the sentence
    # says the range it was kept in beside the experts', and under the default it stays the experts' alone.
    from nnfb import FeedbackSettings

    rows = np.flatnonzero(small_table.labels == NOVICE)[:40]

    def messages(settings):
        run = generate_feedback(small_bundle, small_table, methods="nnfb", rows=rows, settings=settings)
        return [r for r in run.results if r.changes]

    default = messages(FeedbackSettings())
    assert default and not any("allowed:" in r.message for r in default)
    data = messages(FeedbackSettings(advice_range="data"))
    assert data and all("; allowed: " in r.message for r in data)
    ranges = small_bundle.constraints(FeedbackSettings(advice_range="data")).ranges
    for r in data:
        j = small_bundle.feature_names.index(r.changes[0].feature)
        lo, hi = ranges.lower[j], ranges.upper[j]
        assert lo <= r.changes[0].to_value <= hi


def test_a_target_on_a_bound_is_written_as_the_bound_not_as_float_noise(small_bundle, small_table):
    # The search works on scaled values; a target on a bound comes back a hair off it, and the sentence said
    # "decrease acceleration to -2.7e-14 mm/s²". The record keeps the value the method rated; the sentence rounds it.
    from nnfb import FeedbackSettings

    rows = np.flatnonzero(small_table.labels == NOVICE)[:60]
    run = generate_feedback(small_bundle, small_table, methods="nnfb-paper", rows=rows)
    ranges = small_bundle.constraints(FeedbackSettings(advice_range="data")).ranges
    near_a_bound = 0
    for r in run.results:
        for c in r.changes:
            j = small_bundle.feature_names.index(c.feature)
            span = ranges.valid_upper[j] - ranges.valid_lower[j]
            near_a_bound += any(abs(c.to_value - b) <= 1e-6 * span for b in (ranges.lower[j], ranges.upper[j]))
        assert "e-" not in r.message, r.message
    assert near_a_bound
