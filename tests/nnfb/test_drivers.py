"""Why a stroke is novice (``drivers``): the log-odds measure next to the confidence one, and the sentence that
names a metric the suggestions may not change when it is what holds the stroke back."""

from __future__ import annotations

import json
import math
import re

import numpy as np
import pandas as pd
import pytest

from nnfb import LAMBDA_GRID, FeedbackSettings, generate_feedback
from nnfb.bundle import train_bundle
from nnfb.data import validate_frame
from nnfb.evaluation import advice_curve
from nnfb.export import to_json
from nnfb.feedback_records import single_moves
from nnfb.results import HOLDS_BACK_LOG_ODDS, Driver, FeedbackResult
from nnfb.wording import confidence_text
from tests.conftest import make_table


def _logit(p: float) -> float:
    return math.log(p) - math.log1p(-p)


def test_log_odds_rank_like_the_confidence_and_equal_the_move_to_the_experts_median(small_bundle, small_table):
    run = generate_feedback(small_bundle, small_table, rows=range(200))
    novices = [r for r in run.results if r.predicted_novice]
    assert novices
    X = small_table.X
    names = list(small_bundle.feature_names)
    for result in novices[:20]:
        log_odds = [d.log_odds for d in result.drivers]
        assert all(math.isfinite(v) for v in log_odds)
        assert log_odds == sorted(log_odds, reverse=True)  # the records' order (by confidence) is the same
        for driver in result.drivers:
            assert np.sign(driver.log_odds) == np.sign(driver.effect) or abs(driver.effect) < 1e-12
            # Brute force: the stroke with this one metric at the experts' median, rated by the bundle itself.
            moved = X[result.row].copy()
            moved[names.index(driver.feature)] = driver.expert_median
            p_moved = float(small_bundle.expert_probability(moved[None])[0])
            expected = _logit(p_moved) - _logit(result.p_expert_before)
            assert driver.log_odds == pytest.approx(expected, rel=1e-4, abs=1e-4)


def test_a_record_without_log_odds_reads_as_nan_and_writes_strict_json():
    old = {"feature": "duration", "effect": 0.2, "value": 0.4, "expert_median": 0.3}
    driver = Driver.from_dict(old)
    assert math.isnan(driver.log_odds)
    assert driver.to_dict()["log_odds"] is None
    back = Driver.from_dict(json.loads(to_json(driver.to_dict())))  # strict JSON: no NaN token
    assert math.isnan(back.log_odds) and back.to_dict() == driver.to_dict()
    new = Driver("duration", 0.2, 0.4, 0.3, log_odds=1.5)
    assert Driver.from_dict(json.loads(to_json(new.to_dict()))) == new


@pytest.fixture(scope="module")
def setting_model():
    """A table where a simulator setting separates experts from novices (experts never use magnification 6) and
    the six metrics overlap a lot, and a network trained on it: with the setting frozen, a novice stroke at 6
    cannot be made expert-like."""
    table = make_table(n=1600, seed=3)
    frame = table.frame.copy()
    rng = np.random.default_rng(3)
    expert = (frame["label"] == "expert").to_numpy()
    frame["magnification"] = np.where(expert, rng.choice([10, 16], len(frame)), rng.choice([6, 6, 10], len(frame)))
    table = validate_frame(frame.astype({"magnification": float}), name="setting.csv", content_hash="setting-3")
    bundle = train_bundle(table, kinds=("nn",), params={"nn": {"hidden_size": 32, "max_epochs": 40}}, random_state=0)
    return table, bundle


@pytest.fixture(scope="module")
def setting_held_back(setting_model):
    table, bundle = setting_model
    novices = np.flatnonzero(table.frame["label"].to_numpy() == "novice")[:300]
    settings = FeedbackSettings.create(frozen=["magnification"])
    return table, generate_feedback(bundle, table, settings=settings, rows=novices)


def test_a_frozen_metric_that_holds_the_stroke_back_most_is_named_in_the_message(setting_held_back):
    _, run = setting_held_back
    named = 0
    for result in run.results:
        top = max(result.drivers, key=lambda d: d.log_odds, default=None)
        says = "What holds it back most is magnification" in result.message
        unchangeable = top is not None and top.feature == "magnification" and top.log_odds >= HOLDS_BACK_LOG_ODDS
        if result.outcome in ("not_reached", "no_change") and unchangeable:
            assert top.frozen
            assert says, result.message
            assert "which the suggestions may not change" in result.message
            named += 1
        else:
            assert not says, result.message  # never said where a suggestion is enough, or something else holds back
    assert named > 0  # the case happens on this table


def test_the_named_driver_carries_the_strokes_value_and_the_experts_median(setting_held_back):
    table, run = setting_held_back
    result = next(r for r in run.results if "What holds it back most" in r.message)
    top = max(result.drivers, key=lambda d: d.log_odds)
    assert top.value == pytest.approx(table.frame["magnification"].iloc[result.row])
    assert top.value == 6.0
    assert re.search(r"magnification \(6(\.0*)?; experts' median (10|13|16)(\.0*)?\)", result.message), result.message


def test_alternatives_read_as_one_sentence_with_the_confidence_after(setting_held_back):
    _, run = setting_held_back
    alternatives = [a for r in run.results for a in r.alternatives]
    assert alternatives
    for alternative in alternatives:
        assert ". (" not in alternative.message and alternative.message.endswith(".")
        assert f"confidence then {confidence_text(alternative.p_expert_after)}." in alternative.message


def test_records_round_trip_with_their_drivers(setting_held_back):
    _, run = setting_held_back
    for result in run.results[:10]:
        back = FeedbackResult.from_dict(json.loads(to_json(result.to_dict())))
        # The same drivers, their numbers as JSON writes them (12 significant digits): written again, the same text.
        assert [d.feature for d in back.drivers] == [d.feature for d in result.drivers]
        assert to_json(back.to_dict()["drivers"]) == to_json(result.to_dict()["drivers"])


# -- λ on strokes no single change fixes -------------------------------------------------------------------------


def _change_size(result, iqr: dict[str, float]) -> float:
    return sum(abs(c.to_value - c.from_value) / iqr[c.feature] for c in result.changes)


def test_a_larger_lambda_gives_a_smaller_step_to_a_stroke_no_change_fixes_and_says_which_is_closest(setting_model):
    table, bundle = setting_model
    frozen = FeedbackSettings.create(frozen=["magnification"])
    rows = np.flatnonzero(table.frame["label"].to_numpy() == "novice")[:300]
    runs = {
        lam: generate_feedback(bundle, table, settings=frozen, rows=rows, method_params={"nnfb": {"lam": lam}})
        for lam in (0.0, 3.0)
    }
    experts = table.frame[table.frame["label"] == "expert"]
    iqr = {f: float(experts[f].quantile(0.75) - experts[f].quantile(0.25)) for f in bundle.feature_names}
    smaller_steps = 0
    for before, after in zip(runs[0.0].results, runs[3.0].results, strict=True):
        if before.outcome != "not_reached":
            continue
        assert after.outcome == "not_reached"  # λ changes the step, never the verdict
        assert _change_size(after, iqr) <= _change_size(before, iqr) + 1e-9
        if "a smaller step is to" in after.message:
            smaller_steps += 1
            assert _change_size(after, iqr) < _change_size(before, iqr)
            assert "as the preference for small changes asks" in after.message and "the closest is to" in after.message
        else:
            assert after.changes == before.changes
    assert smaller_steps > 0
    assert not any("a smaller step" in r.message for r in runs[0.0].results)


def test_lambda_moves_the_median_change_3x_across_the_slider_on_a_table_where_half_cannot_be_fixed(setting_model):
    table, bundle = setting_model
    curve = advice_curve(bundle, table, FeedbackSettings.create(frozen=["magnification"]), lams=LAMBDA_GRID)
    sizes = curve.set_index("lam")["median_change_iqr"]
    assert sizes.is_monotonic_decreasing
    assert sizes.iloc[0] >= 3 * sizes.iloc[-1], sizes.to_dict()


def _wide_bundle_and_table(n: int = 400, m: int = 600):
    rng = np.random.default_rng(0)
    expert = rng.random(n) < 0.5
    frame = pd.DataFrame(rng.normal(0, 1, (n, m)) + expert[:, None] * 0.3, columns=[f"m{j}" for j in range(m)])
    frame.insert(0, "label", np.where(expert, "expert", "novice"))
    frame.insert(0, "participant", [f"P{i % 8}" for i in range(n)])
    table = validate_frame(frame, name="wide.csv", content_hash="wide-drivers")
    bundle = train_bundle(table, params={"nn": {"hidden_size": 8, "max_epochs": 2}}, plausibility=0.5)
    return bundle, table


def test_drivers_of_a_wide_table_take_memory_linear_in_its_metrics():
    """The drivers rated every stroke with each metric moved, as one (m, n, m) array: 173 MB for 60 strokes of 600
    metrics, 3.9 GB for 120 strokes of 2,008 (feedback peaked at 4.3 GB), 80 GB at the 10,000-column limit."""
    import tracemalloc

    bundle, table = _wide_bundle_and_table()
    tracemalloc.start()
    try:
        run = generate_feedback(bundle, table, rows=range(60))
        peak = tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()
    assert peak < 60 * 2**20, f"{peak / 2**20:.0f} MB"
    assert all(len(r.drivers) == 600 for r in run.results if r.predicted_novice)


@pytest.mark.parametrize("n", [1, 7, 41, 60, 171])  # 41: a short tail (24 rows) after the last whole slice
def test_single_moves_are_the_numbers_of_one_call_over_every_moved_stroke(n):
    """Rated a slice at a time, every moved stroke gets the number rating them all at once gives (the network
    multiplies whole blocks of rows; a slice boundary inside one, or a short tail on its own, could change a last
    digit)."""
    bundle, _ = _wide_bundle_and_table()
    network = bundle.model("nn")
    rng = np.random.default_rng(n)
    m = len(bundle.feature_names)
    X, to = rng.uniform(0, 1, (n, m)), rng.uniform(0, 1, m)
    moved = np.repeat(X[None], m, axis=0)
    for j in range(m):
        moved[j, :, j] = to[j]
    expected = network.expert_probability(moved.reshape(-1, m)).reshape(m, n)
    np.testing.assert_array_equal(single_moves(network.expert_probability, X, to), expected)
