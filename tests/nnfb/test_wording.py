"""Sentences: rounded to fit the metric, the experts' range alongside, consequences said, plain text."""

from __future__ import annotations

import pytest

from nnfb.schema import FeatureSpec, Schema
from nnfb.wording import Phrase, Rounding, Wording, not_reached_message, sentence


@pytest.mark.parametrize(
    ("spread", "value", "text"),
    [
        (0.3, 0.4512, "0.45"),
        (20.0, 19.4, "19"),
        (1000.0, 418.0, "420"),
        (0.004, 0.01234, "0.0123"),
        (1000.0, 4.0, "4"),
        (0.3, -0.0001, "0.00"),
    ],
)
def test_values_round_to_two_significant_digits_of_the_experts_spread(spread, value, text):
    assert Rounding.for_spread(spread).number(value) == text


def test_sentence_with_experts_range_and_a_consequence():
    specs = {
        "duration": FeatureSpec("duration", "s"),
        "drill_speed": FeatureSpec("drill_speed", "mm/s"),
        "stroke_length": FeatureSpec("stroke_length", "mm"),
    }
    wording = Wording(specs, {"duration": 0.3, "drill_speed": 20.0, "stroke_length": 10.0})
    text = sentence(
        wording.changes(
            [Phrase("duration", 0.34, 0.45, (0.23, 0.53))], [Phrase("drill_speed", 25.0, 19.0)], ["stroke_length"]
        )
    )
    assert text == (
        "Increase duration from 0.34 s to 0.45 s (experts: 0.23–0.53 s); at the same stroke length, "
        "drill speed then becomes 19 mm/s."
    )


def test_units_from_column_names_render_without_a_schema():
    specs = {f.name: f for f in Schema.infer(["acceleration_mm_s2"]).features}
    text = Wording(specs, {"acceleration_mm_s2": 800.0}).change(Phrase("acceleration_mm_s2", 418.0, 250.0))
    assert text == "decrease acceleration from 420 mm/s² to 250 mm/s²"


def test_a_change_that_rounds_away_shows_more_digits():
    wording = Wording({"f": FeatureSpec("f", "N")}, {"f": 1.0})
    assert wording.change(Phrase("f", 0.501, 0.503)) == "increase f from 0.501 N to 0.503 N"


def test_not_reached_says_so_and_what_one_more_change_would_do():
    text = not_reached_message(
        "increase duration from 0.34 s to 0.53 s",
        0.2,
        0.41,
        1,
        "increase duration to 0.45 s and decrease acceleration to 250 mm/s²",
        False,
    )
    assert text.startswith("No single change within the experts' range makes this stroke expert-like")
    assert "Changing 2 metrics would: increase duration" in text and "0.20 → 0.41" in text
