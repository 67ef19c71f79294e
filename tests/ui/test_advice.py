"""ui.advice: the frames and words the advice is shown with, built from the library's records."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from nnfb import FeedbackSettings, generate_feedback
from ui.advice import (
    ALLOWED_BAND,
    REACHES,
    advice_band,
    alternatives_frame,
    consequence_lines,
    drivers_frame,
    expert_spreads,
    headline,
    keep_by_reach,
    percentile_words,
    ranges_frame,
    reach_label,
    relation_words,
)
from ui.widgets import column_title, markdown_or_none, markdown_safe


@pytest.fixture(scope="module")
def run(small_table, small_bundle):
    return generate_feedback(
        small_bundle,
        small_table,
        settings=FeedbackSettings.create(max_changes=1),
        rows=list(range(60)),
        only_novice=True,
    )


def test_percentiles_are_written_as_an_educator_reads_them():
    assert percentile_words(0.05) == "5th–95th percentile"
    assert percentile_words(0.01) == "1st–99th percentile"
    assert percentile_words(0.025) == "2.5th–97.5th percentile"
    assert percentile_words(0.12) == "12th–88th percentile"


def test_the_outcome_box_is_green_only_when_the_suggestion_reaches_expert(run):
    lam = 0.0
    for result in run.results:
        kind, _, words = headline(result, lam)
        if not result.predicted_novice:
            assert kind == "info" and words.startswith("Already expert-like")
        elif result.outcome == "reached":
            assert kind == "success" and result.reached_expert
        elif result.outcome in ("not_reached", "smaller_preferred"):
            assert kind == "warning" and not result.reached_expert
        else:
            assert kind == "info"
        assert reach_label(result) == ("" if not result.predicted_novice else REACHES[result.outcome])


def test_the_session_filter_splits_enough_from_not_enough():
    labels = list(REACHES.values())
    assert [keep_by_reach(label, "reached") for label in labels] == [True, False, False, False, False]
    assert [keep_by_reach(label, "not_enough") for label in labels] == [False, True, True, True, False]
    assert all(keep_by_reach(label, "all") for label in labels)


def test_drivers_list_every_metric_in_the_records_order_with_frozen_ones_marked(run, small_bundle):
    result = next(r for r in run.results if r.predicted_novice)
    frame = drivers_frame(result, small_bundle, frozen=["drill_force"])
    assert len(frame) == len(small_bundle.feature_names)
    assert list(frame["adds to confidence"]) == [d.effect for d in result.drivers]
    marked = dict(zip(frame["metric"], frame["can it change?"], strict=True))
    assert (
        marked["drill force (N)" if small_bundle.schema["drill_force"].unit else "drill force"]
        == "frozen: never changed"
    )
    assert list(frame.columns) == [
        "metric",
        "adds to confidence",
        "holds it back",
        "this stroke",
        "experts' median",
        "can it change?",
    ]
    strongest = max(d.log_odds for d in result.drivers)
    weights = [100 * max(d.log_odds, 0) / strongest for d in result.drivers]
    assert list(frame["holds it back"]) == pytest.approx(weights)  # in % of the strongest
    assert frame["holds it back"].iloc[0] == pytest.approx(100) and frame["holds it back"].between(0, 100).all()


def test_driver_values_are_rounded_as_the_sentence_rounds_them(run, small_bundle):
    result = next(r for r in run.results if r.outcome == "reached" and r.changes)
    frame = drivers_frame(result, small_bundle, spreads=expert_spreads(run.settings["advice_ranges"]))
    change = result.changes[0]
    row = frame[frame["metric"] == column_title(small_bundle.schema[change.feature])].iloc[0]
    assert f"from {row['this stroke']} to " in result.message, (row["this stroke"], result.message)


def test_alternatives_carry_their_confidence_and_whether_it_is_enough(run):
    result = next(r for r in run.results if r.alternatives)
    frame = alternatives_frame(result)
    assert list(frame["confidence after"]) == [a.p_expert_after for a in result.alternatives]
    assert list(frame["makes it expert-like"]) == [
        "yes" if a.p_expert_after >= 0.5 else "no" for a in result.alternatives
    ]
    for text, alternative in zip(frame["other change"], result.alternatives, strict=True):
        assert "confidence" not in text and text.endswith(".")  # the number is in its own column
        assert alternative.message.startswith(text[:-1])
    assert alternatives_frame(replace(result, alternatives=())).empty


def test_ranges_frame_and_band_are_the_runs_ranges(run, small_bundle):
    ranges = run.settings["advice_ranges"]
    frame = ranges_frame(ranges, small_bundle)
    for (_, row), r in zip(frame.iterrows(), ranges["features"].values(), strict=True):
        assert (row["applied from"], row["applied to"]) == tuple(r["applied"])
        assert (row["valid from"], row["experts to"]) == (r["valid"][0], r["experts"][1])
    (lower, upper), labels = advice_band(ranges, small_bundle.feature_names)
    assert list(lower) == [ranges["features"][f]["applied"][0] for f in small_bundle.feature_names]
    assert labels == ["experts' range (5th–95th percentile)"] * len(labels)

    mixed = {**ranges, "features": {**ranges["features"]}}
    mixed["features"]["drill_force"] = {**ranges["features"]["drill_force"], "source": "experts/educator"}
    _, labels = advice_band(mixed, small_bundle.feature_names)
    assert labels[small_bundle.feature_names.index("drill_force")] == ALLOWED_BAND
    assert ranges_frame(mixed, small_bundle)["set by"].iloc[-1] == "lowest: experts' range; highest: your bound"
    assert advice_band(None, small_bundle.feature_names) == (None, "experts' range (5th–95th percentile)")


def test_consequences_are_written_with_the_relation_that_moves_them(run, small_bundle):
    from nnfb import Change, FeatureSpec, Schema

    schema = Schema(
        tuple(
            FeatureSpec(s.name, unit=s.unit, derived="stroke_length / duration" if s.name == "drill_speed" else None)
            for s in small_bundle.schema.features
        )
    )
    bundle = replace(small_bundle, schema=schema)
    result = replace(
        next(r for r in run.results if r.changes),
        consequences=(Change("drill_speed", 14.04, 19.46, schema["drill_speed"].unit),),
    )
    spreads = expert_spreads(run.settings["advice_ranges"])
    [line] = consequence_lines(result, bundle, spreads)
    speed = column_title(schema["drill_speed"])
    assert line.startswith(f"{speed}: ") and line.endswith(" (it is stroke length / duration)")
    assert " → " in line and "14" in line and "19" in line


def test_relations_are_written_with_metric_labels_in_one_pass(small_bundle):
    assert relation_words(small_bundle, "stroke_length / duration") == "stroke length / duration"


@pytest.mark.parametrize(
    "text, safe",
    [
        ("Sample session novice13_session1", True),
        ("Uploaded: mine.csv", True),
        ("acceleration (mm/s²) · 12.5 %", True),
        ("**bold**", False),
        ("[x](http://e)", False),
        ("www.evil.example", False),
        ("a@b.example", False),
        (":material/home:", False),
        (":smile:", False),
        ("<b>x</b>", False),
        ("line\nbreak", False),
        ("`code`", False),
        ("$x$", False),
    ],
)
def test_only_strings_markdown_cannot_change_go_to_markdown(text, safe):
    assert markdown_safe(text) is safe
    assert (markdown_or_none(text) is not None) is safe


def test_a_nan_effect_or_value_still_builds_a_frame(small_bundle, run):
    result = next(r for r in run.results if r.drivers)
    broken = replace(result.drivers[0], effect=float("nan"), value=float("nan"), expert_median=float("nan"))
    frame = drivers_frame(replace(result, drivers=(broken,)), small_bundle)
    assert len(frame) == 1 and np.isnan(frame["adds to confidence"].iloc[0])


def test_a_whole_number_metric_s_values_and_ranges_are_written_as_the_sentences_write_them(small_bundle):
    from nnfb import Rounding
    from ui.advice import span_text, value_text

    counting = replace(small_bundle, training={**small_bundle.training, "integer_features": ["straightness"]})
    spreads = {"straightness": 4.0, "drill_force": 0.6}
    assert value_text(counting, "straightness", 3.0, spreads) == "3"  # was "3.0", with the spread's decimals
    assert value_text(counting, "straightness", 3.0, spreads) == Rounding.for_spread(4.0, "", whole=True).quantity(3)
    assert value_text(counting, "straightness", 3.0, {}) == "3"  # no spread known: still no decimals
    assert span_text(counting, "straightness", 0.0, 4.0) == "0–4"
    assert span_text(small_bundle, "straightness", 0.0, 4.0) == "0.0–4.0"  # a measured metric as before
    assert value_text(counting, "drill_force", 0.48, spreads) == value_text(small_bundle, "drill_force", 0.48, spreads)


def test_the_outcome_box_writes_the_confidence_as_the_sentence_does(run):
    """The box above the sentence wrote two decimals of its own: "(confidence 0.00 → 0.00)" over a sentence saying
    "0.0002 → 0.004", and "0.50" in a "not enough" warning for a stroke at 0.4996. It uses the library's one way."""
    from nnfb import confidence_text

    result = next(r for r in run.results if r.predicted_novice and r.outcome in ("not_reached", "reached"))
    tiny = replace(result, p_expert_before=0.0002, p_expert_after=0.004, outcome="not_reached")
    kind, _, words = headline(tiny, 0.0)
    assert kind == "warning" and "0.0002 → 0.004" in words and "0.00 →" not in words
    short = replace(tiny, p_expert_after=0.4996)
    _, _, words = headline(short, 0.0)
    assert f"→ {confidence_text(0.4996)}" in words and "0.50" not in words
