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


@pytest.mark.parametrize("decimals", [-1, 0, 2])
def test_float_noise_around_zero_is_written_as_zero_and_a_small_true_value_is_not(decimals):
    # The paper's NNFB said "decrease acceleration to -2.7e-14 mm/s²" for a target of 0 (tens of mm/s²).
    rounding = Rounding(decimals, "mm/s²")
    assert rounding.number(-2.7e-14) == "0" if decimals <= 0 else rounding.number(-2.7e-14) == "0.00"
    assert rounding.number(3.0 * 10.0**-decimals / 10) not in ("0", "0.00")


def test_sentence_with_experts_range_and_a_consequence():
    specs = {
        "duration": FeatureSpec("duration", "s"),
        "drill_speed": FeatureSpec("drill_speed", "mm/s"),
        "stroke_length": FeatureSpec("stroke_length", "mm"),
    }
    wording = Wording(specs, {"duration": 0.3, "drill_speed": 20.0, "stroke_length": 10.0})
    text = sentence(
        wording.changes(
            [Phrase("duration", 0.18, 0.45, (0.23, 0.53))], [Phrase("drill_speed", 25.0, 19.0)], ["stroke_length"]
        )
    )
    assert text == (
        "Increase duration from 0.18 s to 0.45 s (experts: 0.23–0.53 s); at the same stroke length, "
        "drill speed then becomes 19 mm/s."
    )


ACCELERATION = {"acceleration": FeatureSpec("acceleration", "mm/s²")}


@pytest.mark.parametrize(
    ("old", "new", "says"),
    [(470.0, 160.0, "less"), (120.0, 400.0, "more"), (100.0, 300.0, "more"), (630.0, 200.0, "less")],
)
def test_a_value_already_inside_the_experts_range_is_said_to_be(old, new, says):
    # Novice13's "Decrease acceleration from 470 to 160 (experts: 100–630)" read as a contradiction: the value is
    # one experts use; it is the combination with the stroke's other metrics that experts do not.
    text = sentence(Wording(ACCELERATION, {"acceleration": 530.0}).change(Phrase("acceleration", old, new, (100, 630))))
    assert text.startswith(("Decrease acceleration from ", "Increase acceleration from "))
    assert text.endswith(
        f"(experts: 100–630 mm/s²; yours is within it, but with your other metrics experts use {says})."
    )


@pytest.mark.parametrize(("old", "new"), [(900.0, 400.0), (40.0, 200.0)])
def test_a_value_outside_the_experts_range_keeps_the_plain_sentence(old, new):
    text = Wording(ACCELERATION, {"acceleration": 530.0}).change(Phrase("acceleration", old, new, (100, 630)))
    assert text.endswith("(experts: 100–630 mm/s²)") and "within" not in text


@pytest.mark.parametrize(
    ("old", "new", "ends"),
    [
        (900.0, 1800.0, "(experts: 100–630 mm/s²; allowed: 0–3000 mm/s²)"),
        (
            470.0,
            900.0,
            "(experts: 100–630 mm/s²; yours is within it, but with your other metrics experts use more; "
            "allowed: 0–3000 mm/s²)",
        ),
    ],
)
def test_a_range_other_than_the_experts_is_said_beside_theirs(old, new, ends):
    # "Increase acceleration to 1800 mm/s² (experts: 100–630 mm/s²)" under an educator's wider range read as a
    # target the method should never have given: the range it was kept in says why it may be there.
    wording = Wording(ACCELERATION, {"acceleration": 530.0})
    assert wording.change(Phrase("acceleration", old, new, (100, 630), (0, 3000))).endswith(ends)


def test_an_allowed_range_that_reads_as_the_experts_is_not_written_twice():
    wording = Wording(ACCELERATION, {"acceleration": 530.0})
    text = wording.change(Phrase("acceleration", 900.0, 400.0, (100.0, 630.0), (100.4, 629.6)))
    assert text.endswith("(experts: 100–630 mm/s²)")


def test_an_allowed_range_alone_is_said_when_the_experts_is_unknown():
    text = Wording(ACCELERATION, {"acceleration": 530.0}).change(Phrase("acceleration", 900.0, 400.0, None, (0, 3000)))
    assert text.endswith("(allowed: 0–3000 mm/s²)")


def test_a_target_alone_says_nothing_about_the_start():
    # "to make it expert-like, decrease acceleration to 160 mm/s²" names no start, so nothing to reconcile.
    text = Wording(ACCELERATION, {"acceleration": 530.0}).change(
        Phrase("acceleration", 470.0, 160.0, (100, 630)), with_from=False
    )
    assert text == "decrease acceleration to 160 mm/s² (experts: 100–630 mm/s²)"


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


def test_a_tiny_confidence_keeps_a_significant_digit_so_a_rise_does_not_read_as_nothing():
    """ "(confidence 0.00 → 0.00)" was written for a change that multiplied the odds by twenty: two decimals keep
    nothing of 0.0002 or 0.004. Such values keep one significant digit; two decimals everywhere else."""
    from nnfb.wording import confidence_text

    assert [confidence_text(p) for p in (0.0002, 0.004, 0.00096, 0.0049)] == ["0.0002", "0.004", "0.001", "0.005"]
    assert [confidence_text(p) for p in (0.0, 0.005, 0.44, 0.999)] == ["0.00", "0.01", "0.44", "1.00"]
    assert confidence_text(3e-7) == "< 0.0001"
    text = not_reached_message("increase grip force from 1.0 N to 1.5 N", 0.0002, 0.004, 1, None, False)
    assert "0.0002 → 0.004" in text and "0.00 → 0.00" not in text
