"""The selection on wide tables: the same answer as whole-stroke candidates, in memory linear in the metrics.

:func:`reference_select` is the selection as it was written before candidates were kept as their changed
columns: every candidate a whole stroke (K, n, m), blocks concatenated, the multi-metric extension rated over
every column. It is the brute force :func:`nnfb.advice.select` must agree with number for number. Both rate a
block of candidates with the library's one :meth:`~nnfb.advice_candidates.Rules.rate`; what is compared is how
the candidates are kept, extended and chosen (the library's slots against whole strokes).
"""

from __future__ import annotations

import tracemalloc

import numpy as np
import pytest

from nnfb import advice, advice_candidates
from nnfb.advice import _MARGIN_FLOOR, AdviceSettings, Choice, ExpertProfile, Network, select
from nnfb.advice_candidates import Rules, strokes_per_block
from nnfb.advice_scoring import RATING_CHUNK
from nnfb.ranges import nearest_whole_numbers


def reference_select(
    network, x0, lower, upper, changeable, max_changes, profile, settings, *, consequences=None, dependants=None,
    frozen_derived=None, min_change=1e-9, whole=None,
):  # fmt: skip
    n, m = x0.shape
    apply = consequences or (lambda base, cand: cand)
    dependants = np.zeros((m, m), dtype=bool) if dependants is None else dependants
    derived = dependants.any(axis=0)
    frozen_derived = np.zeros(m, dtype=bool) if frozen_derived is None else frozen_derived
    fixed = ~changeable & ~derived
    rules = Rules(
        x0, lower, upper, changeable, frozen_derived | fixed, max_changes, min_change, profile, settings.plausibility
    )
    base_margin = network.margin(x0)

    def snap(cands, cols):
        if whole is None:
            return cands
        mask, minimum, span = whole
        cands = cands.copy()
        for j in [j for j in cols if mask[j]]:
            values = cands[:, :, j]
            changed = np.abs(values - x0[None, :, j]) > min_change
            snapped, _ = nearest_whole_numbers(
                minimum[j] + values * span[j], minimum[j] + lower[:, j] * span[j], minimum[j] + upper[:, j] * span[j]
            )
            cands[:, :, j] = np.where(changed, (snapped - minimum[j]) / span[j], values)
        return cands

    def evaluate(cands, cols):
        cands = snap(cands, cols)
        moved = sorted(set(cols) | {int(d) for c in cols for d in np.flatnonzero(dependants[c])})
        if derived.any():
            cands = apply(x0, cands)
        margin = network.margins(x0, cands, cols=moved)
        ok, quality, size, keys = rules.rate(moved, cands[:, :, moved], margin)
        return [cands, margin, quality, size, ok, keys]

    def join(blocks):
        return [np.concatenate([b[f] for b in blocks]) for f in range(6)]

    fractions = np.linspace(0.0, 1.0, settings.grid_size)
    blocks = []
    rows = np.arange(n)
    for j in np.flatnonzero(changeable):
        values = lower[None, :, j] + fractions[:, None] * (upper[:, j] - lower[:, j])[None]
        block = np.repeat(x0[None], len(values), axis=0)
        block[:, :, j] = values
        coarse = evaluate(block, [int(j)])
        blocks.append(coarse)
        G = settings.grid_size
        quality = np.where(coarse[4][:G], coarse[2][:G], -np.inf)
        best = quality.argmax(axis=0)
        low, high = values[np.maximum(best - 1, 0), rows], values[np.minimum(best + 1, G - 1), rows]
        inner = np.linspace(0.0, 1.0, settings.refine + 2)[1:-1]
        block = np.repeat(x0[None], settings.refine, axis=0)
        block[:, :, j] = low[None] + inner[:, None] * (high - low)[None]
        blocks.append(evaluate(block, [int(j)]))
    frontier = join(blocks)
    every = [int(j) for j in np.flatnonzero(changeable | derived)]
    for _ in range(max_changes - 1):
        masked = np.where(frontier[4], frontier[2], -np.inf)
        order = np.argsort(-masked, axis=0, kind="stable")[: settings.beam]
        out = []
        for b in range(order.shape[0]):
            start = frontier[0][order[b], rows]
            keys = frontier[5][order[b], rows]
            valid = np.isfinite(masked[order[b], rows])
            for j in np.flatnonzero(changeable):
                block = np.repeat(start[None], len(fractions), axis=0)
                block[:, :, j] = lower[None, :, j] + fractions[:, None] * (upper[:, j] - lower[:, j])[None]
                keep = ((keys >> j) & 1 == 0) & valid
                out.append(np.where(keep[None, :, None], block, x0[None]))
        frontier = evaluate(np.concatenate(out), every)
        blocks.append(frontier)
    cands, margin, quality, size, ok, keys = join(blocks)
    improves = ok & (margin > base_margin[None] + 1e-9)
    reaches = improves & (margin >= _MARGIN_FLOOR)
    score = np.where(improves, quality - settings.lam * size - 1e-9 * size, -np.inf)
    best = score.argmax(axis=0)
    reach_best = np.where(reaches, score, -np.inf).argmax(axis=0)
    any_improves, any_reaches = improves.any(axis=0), reaches.any(axis=0)
    switch = any_reaches & ((settings.lam == 0) | (size[reach_best, rows] <= size[best, rows]))
    best = np.where(switch, reach_best, best)
    closest = np.where(improves, quality, -np.inf).argmax(axis=0)
    pick = np.where(any_reaches, best, closest if settings.lam == 0 else best)
    target = np.where(any_improves[:, None], cands[pick, rows], x0)
    outcome = np.where(
        ~any_improves,
        "no_change",
        np.where(reaches[pick, rows], "reached", np.where(any_reaches, "smaller_preferred", "not_reached")),
    )
    own = keys[pick, rows]
    masked = np.where(improves & (keys != own[None]), score, -np.inf)
    alternatives: list[list] = [[] for _ in range(n)]
    for _ in range(3):
        k = masked.argmax(axis=0)
        found = np.isfinite(masked[k, rows]) & any_improves
        for i in np.flatnonzero(found):
            alternatives[i].append((cands[k[i], i].copy(), float(margin[k[i], i])))
        masked = np.where(keys == np.where(found, keys[k, rows], -1)[None], -np.inf, masked)
    smaller = outcome == "smaller_preferred"
    smaller_step = (outcome == "not_reached") & (pick != closest)
    return {
        "target": target,
        "margin": np.where(any_improves, margin[pick, rows], base_margin),
        "outcome": outcome,
        "reaching": np.where(smaller[:, None], cands[reach_best, rows], np.nan),
        "closest": np.where(smaller_step[:, None], cands[closest, rows], np.nan),
        "alternatives": alternatives,
        "scores": (ok, margin, quality, size, keys),
    }


def wide_problem(m: int, n: int = 24, seed: int = 0, hidden: int = 16):
    rng = np.random.default_rng(seed)
    W1 = rng.normal(size=(hidden, m)) * 2.0
    network = Network(W1, rng.normal(size=hidden), rng.normal(size=hidden), -1.0, temperature=1.3)
    experts = np.clip(rng.normal(0.6, 0.12, size=(400, m)), 0, 1)
    profile = ExpertProfile.from_table(np.quantile(experts, np.linspace(0, 1, 101), axis=0))
    x0 = np.clip(rng.normal(0.35, 0.2, size=(n, m)), 0, 1)
    lower = np.clip(x0 - 0.5, 0, 1)
    upper = np.clip(x0 + 0.5, 0, 1)
    return network, profile, x0, lower, upper


def relations(m: int):
    """Column m−1 = column 0 + column 1 (a stand-in for a derived metric; never changed directly)."""

    def consequences(base, cand):
        out = cand.copy()
        out[..., m - 1] = base[..., m - 1] + (cand[..., 0] - base[..., 0]) + 0.3 * (cand[..., 1] - base[..., 1])
        return out

    dependants = np.zeros((m, m), dtype=bool)
    dependants[[0, 1], m - 1] = True
    changeable = np.ones(m, dtype=bool)
    changeable[m - 1] = False
    return {"consequences": consequences, "dependants": dependants}, changeable


def scored(monkeypatch, *args, **kwargs) -> tuple[Choice, tuple]:
    """:func:`select`'s answer and the scores of every candidate it chose among: (ok, margin, quality, size, keys)."""
    seen = []

    def decide(pool, *rest):
        seen.append((pool.ok, pool.margin, pool.quality, pool.size, pool.keys))
        return real(pool, *rest)

    real = advice._decide
    monkeypatch.setattr(advice, "_decide", decide)
    return select(*args, **kwargs), seen[0]


def same(choice: Choice, expected: dict, scores: tuple) -> None:
    # Every candidate, in the same order, with the same numbers (a candidate not allowed is never looked at).
    ok, *numbers = scores
    want_ok, *want_numbers = expected["scores"]
    np.testing.assert_array_equal(ok, want_ok)
    for got, want in zip(numbers, want_numbers, strict=True):
        np.testing.assert_array_equal(got[ok], want[ok])
    np.testing.assert_array_equal(choice.target, expected["target"])
    np.testing.assert_array_equal(choice.margin, expected["margin"])
    np.testing.assert_array_equal(choice.outcome, expected["outcome"])
    np.testing.assert_array_equal(choice.reaching, expected["reaching"])
    np.testing.assert_array_equal(choice.closest, expected["closest"])
    assert len(choice.alternatives) == len(expected["alternatives"])
    for got, want in zip(choice.alternatives, expected["alternatives"], strict=True):
        assert [m for _, m in got] == [m for _, m in want]
        for (a, _), (b, _) in zip(got, want, strict=True):
            np.testing.assert_array_equal(a, b)


@pytest.mark.parametrize("max_changes", [1, 2, 3])
@pytest.mark.parametrize("lam", [0.0, 0.3])
def test_a_wide_selection_equals_whole_stroke_candidates(monkeypatch, max_changes, lam):
    m = 40
    network, profile, x0, lower, upper = wide_problem(m, seed=max_changes)
    settings = AdviceSettings(lam=lam, grid_size=6, refine=3)
    changeable = np.ones(m, dtype=bool)
    changeable[[5, 17]] = False  # fixed metrics: never among a candidate's columns
    args = (network, x0, lower, upper, changeable, max_changes, profile, settings)
    choice, scores = scored(monkeypatch, *args)
    same(choice, reference_select(*args), scores)
    assert set(choice.outcome) - {"no_change"}, "the problem should give advice to compare"


@pytest.mark.parametrize("max_changes", [2, 3])
def test_derived_metrics_and_whole_numbers_give_the_same_selection(monkeypatch, max_changes):
    m = 12
    network, profile, x0, lower, upper = wide_problem(m, seed=10)
    relation, changeable = relations(m)
    # metrics 0 and 3 are counts: whole numbers in original units (0..20)
    mask = np.zeros(m, dtype=bool)
    mask[[0, 3]] = True
    whole = (mask, np.zeros(m), np.full(m, 20.0))
    lower[:, m - 1], upper[:, m - 1] = -5, 5
    settings = AdviceSettings(lam=0.1, grid_size=7, refine=2)
    args = (network, x0, lower, upper, changeable, max_changes, profile, settings)
    choice, scores = scored(monkeypatch, *args, **relation, whole=whole)
    same(choice, reference_select(*args, **relation, whole=whole), scores)
    moved = np.abs(choice.target - x0) > 1e-9
    assert moved[:, [0, 1]].any() and moved[:, m - 1].any(), "some targets should move the derived metric"
    assert moved[:, 3].any(), "some targets should set a whole-number metric"


def peak_bytes(m: int, max_changes: int) -> int:
    network, profile, x0, lower, upper = wide_problem(m, n=200, hidden=32)
    settings = AdviceSettings(grid_size=12, refine=8)
    tracemalloc.start()
    try:
        select(network, x0, lower, upper, np.ones(m, dtype=bool), max_changes, profile, settings)
        return tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()


def test_peak_memory_grows_linearly_with_the_metrics():
    # Whole-stroke candidates held (K, n, m) per block and (beam·m·grid, n, m) in the extension: doubling m
    # quadrupled the peak. Kept as changed columns, doubling m about doubles it.
    for max_changes in (1, 2):
        ratio = peak_bytes(48, max_changes) / peak_bytes(24, max_changes)
        assert ratio < 2.6, (max_changes, ratio)


def per_block_of(m: int, derived: int, max_changes: int, settings: AdviceSettings) -> int:
    return strokes_per_block(m, derived, max_changes, settings.grid_size, settings.refine, settings.beam)


def blocks_of(monkeypatch, per_block: int, *, m: int, max_changes: int, settings: AdviceSettings, derived: int = 0):
    """Set the pool budget so that :func:`select` takes ``per_block`` strokes at a time."""
    monkeypatch.setattr(advice_candidates, "_SELECT_BYTES", 2**40)
    per_stroke = 2**40 // per_block_of(m, derived, max_changes, settings)
    monkeypatch.setattr(advice_candidates, "_SELECT_BYTES", per_block * per_stroke)
    if per_block < RATING_CHUNK:
        assert per_block_of(m, derived, max_changes, settings) == per_block


@pytest.mark.parametrize("max_changes", [1, 2])
def test_strokes_taken_a_block_at_a_time_get_the_same_advice(monkeypatch, max_changes):
    m = 12
    network, profile, x0, lower, upper = wide_problem(m, n=23, seed=4)
    relation, changeable = relations(m)
    mask = np.zeros(m, dtype=bool)
    mask[3] = True
    whole = (mask, np.zeros(m), np.full(m, 20.0))
    lower[:, m - 1], upper[:, m - 1] = -5, 5
    extra = np.clip(x0[None] + np.random.default_rng(1).normal(0, 0.1, size=(2, *x0.shape)), 0, 1)
    settings = AdviceSettings(lam=0.1, grid_size=7, refine=2)
    args = (network, x0, lower, upper, changeable, max_changes, profile, settings)
    kwargs = {**relation, "whole": whole, "extra_values": extra}
    whole_chunk = select(*args, **kwargs)

    calls = []
    real = advice._decide
    monkeypatch.setattr(advice, "_decide", lambda pool, *rest: calls.append(len(pool.x0)) or real(pool, *rest))
    blocks_of(monkeypatch, 5, m=int(changeable.sum()), max_changes=max_changes, settings=settings, derived=1)
    in_blocks = select(*args, **kwargs)

    assert calls == [5, 5, 5, 5, 3]
    # The same choice; the network's float32 products of 5 strokes and of 23 may round their last bit apart.
    np.testing.assert_array_equal(in_blocks.outcome, whole_chunk.outcome)
    for name in ("target", "reaching", "closest"):
        np.testing.assert_allclose(getattr(in_blocks, name), getattr(whole_chunk, name), atol=1e-9, err_msg=name)
    for name in ("margin", "reaching_margin", "closest_margin"):
        np.testing.assert_allclose(getattr(in_blocks, name), getattr(whole_chunk, name), rtol=1e-5, err_msg=name)
    assert len(in_blocks.alternatives) == len(x0)
    for got, want in zip(in_blocks.alternatives, whole_chunk.alternatives, strict=True):
        np.testing.assert_allclose([mg for _, mg in got], [mg for _, mg in want], rtol=1e-5)
        for (a, _), (b, _) in zip(got, want, strict=True):
            np.testing.assert_allclose(a, b, atol=1e-9)
    assert set(whole_chunk.outcome) - {"no_change"}, "the problem should give advice to compare"


def test_the_candidate_pool_is_bounded_by_the_block_not_the_strokes(monkeypatch):
    # 2,000 metrics hold ≈ 4 MB of candidates a stroke: without blocks, training's 500-stroke choice of β held
    # 3.5 GB. With blocks the peak stays that of one block, however many strokes come.
    m, settings = 120, AdviceSettings(grid_size=12, refine=8)
    blocks_of(monkeypatch, 40, m=m, max_changes=1, settings=settings)

    def peak(n: int) -> int:
        network, profile, x0, lower, upper = wide_problem(m, n=n, hidden=16)
        tracemalloc.start()
        try:
            select(network, x0, lower, upper, np.ones(m, dtype=bool), 1, profile, settings, alternatives=False)
            return tracemalloc.get_traced_memory()[1]
        finally:
            tracemalloc.stop()

    assert peak(400) / peak(80) < 1.5  # the whole pool at once: ≈ 5×


def test_blocks_of_whole_rating_chunks_give_the_advice_to_the_last_bit(monkeypatch):
    m, settings = 30, AdviceSettings(lam=0.1, grid_size=8, refine=3)
    network, profile, x0, lower, upper = wide_problem(m, n=1100, seed=7)
    args = (network, x0, lower, upper, np.ones(m, dtype=bool), 2, profile, settings)
    whole_chunk = select(*args)
    blocks_of(monkeypatch, 700, m=m, max_changes=2, settings=settings)  # asks for 700 strokes ...
    assert per_block_of(m, 0, 2, settings) == 512  # ... and takes the network's chunk of 512
    in_blocks = select(*args)
    for name in ("target", "margin", "outcome", "reaching", "reaching_margin", "closest", "closest_margin"):
        np.testing.assert_array_equal(getattr(in_blocks, name), getattr(whole_chunk, name), err_msg=name)
    assert [[mg for _, mg in a] for a in in_blocks.alternatives] == [
        [mg for _, mg in a] for a in whole_chunk.alternatives
    ]
