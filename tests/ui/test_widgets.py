"""ui.widgets: the display frames and text helpers the pages share."""

from __future__ import annotations

import re

import numpy as np
import pytest

from nnfb import NOVICE_THRESHOLD
from ui.widgets import column_title, format_feature, literal, strokes_frame, strokes_text


def test_strokes_frame_rates_with_the_novice_threshold(small_table, small_bundle):
    rows = np.arange(4)
    p = np.array([NOVICE_THRESHOLD - 1e-9, NOVICE_THRESHOLD, 0.9, 0.1])
    frame = strokes_frame(small_table, small_bundle, np.concatenate([p, np.zeros(len(small_table) - 4)]), rows)
    assert list(frame["rated"]) == ["novice", "expert-like", "expert-like", "novice"]
    assert list(frame["stroke"]) == small_table.stroke_ids()[:4]
    assert column_title(small_bundle.schema["drill_force"]) in frame.columns


def test_a_novice_confidence_is_never_shown_as_the_threshold(small_table, small_bundle):
    """The tables show confidence with two decimals: a novice stroke at 0.4996 must not read "0.50" (the report's
    rule, nnfb.report.page_words.probability), and an expert-like one stays as it is."""
    p = np.array([NOVICE_THRESHOLD - 4e-4, NOVICE_THRESHOLD - 0.006, NOVICE_THRESHOLD, 0.8765])
    frame = strokes_frame(small_table, small_bundle, np.concatenate([p, np.zeros(len(small_table) - 4)]), range(4))
    shown = [f"{v:.2f}" for v in frame["confidence"]]
    assert float(shown[0]) < NOVICE_THRESHOLD and shown[1] == f"{p[1]:.2f}" and shown[2:] == ["0.50", "0.88"]
    assert list(frame["rated"]) == ["novice", "novice", "expert-like", "expert-like"]


def test_values_carry_their_unit_and_titles_their_unit():
    from nnfb import FeatureSpec

    assert column_title(FeatureSpec("drill_force", unit="N")) == "drill force (N)"
    assert column_title(FeatureSpec("straightness")) == "straightness"


def test_format_feature_uses_the_model_span(small_bundle):
    text = format_feature(small_bundle, "drill_force", 0.48)
    assert text.startswith("0.48")


def test_literal_escapes_markdown():
    assert literal("**bold** _x_ [link](u) <b>") == r"\*\*bold\*\* \_x\_ \[link\]\(u\) \<b\>"


@pytest.mark.parametrize(
    "hostile",
    [
        "![p](http://127.0.0.1:9/t.png)",
        "<img src=x onerror=alert(1)>",
        "[link](http://evil.example)",
        "a@evil.example",
        "www.evil.example",
        ":material/home: :smile:",
        "x\x1b[31m\u202ey",
    ],
)
def test_inline_text_leaves_markdown_nothing_to_interpret(hostile):
    from ui.widgets import inline_text

    shown = inline_text(hostile)
    plain = re.sub(r"\\(.)", r"\1", shown).replace("\u2060", "")  # what the reader sees
    assert "\x1b" not in shown and "\u202e" not in shown
    assert plain == hostile.replace("\x1b", "\\x1b").replace("\u202e", "\\u202e")
    assert not re.search(r"(?<!\\)[\[\]()<>!]", shown)  # every bracket escaped: no link, image or tag
    assert "://" not in shown and "www." not in shown.lower() and not re.search(r"[\w.]@", shown)
    assert not re.search(r":[a-z]", shown)  # no icon or emoji short code


def test_inline_text_keeps_plain_words_as_they_are():
    from ui.widgets import inline_text

    assert inline_text("Sample: mastoidectomy") == "Sample\\: mastoidectomy"


def test_a_confidence_change_reads_from_before_and_is_grey_when_it_rounds_to_nothing():
    from ui.widgets import confidence_change

    assert confidence_change(0.09, 0.69) == {"delta": "+0.60 from 0.09", "delta_color": "normal"}
    assert confidence_change(0.5, 0.501)["delta"] == "unchanged from 0.50"
    assert confidence_change(0.5, 0.501, unchanged="as performed: 0.50")["delta"] == "as performed: 0.50"


def _counting(bundle, feature: str):
    """``bundle`` with ``feature`` recorded as a whole-number metric (as train_bundle records a count)."""
    from dataclasses import replace

    return replace(bundle, training={**bundle.training, "integer_features": [feature]})


def test_a_whole_number_metric_is_written_without_decimals_as_the_sentences_write_it(small_bundle, small_table):
    from ui.widgets import whole_number

    counting = _counting(small_bundle, "straightness")
    assert whole_number(counting, "straightness") and not whole_number(counting, "drill_force")
    assert format_feature(small_bundle, "straightness", 1.0) == "1.000"  # as before, a measured metric
    assert format_feature(counting, "straightness", 1.0) == "1"
    assert format_feature(counting, "drill_force", 0.4) == format_feature(small_bundle, "drill_force", 0.4)
    rows = np.arange(3)
    frame = strokes_frame(small_table, counting, np.zeros(len(small_table)), rows)
    title = column_title(counting.schema["straightness"])
    assert list(frame[title]) == list(small_table.frame["straightness"].iloc[:3])  # not whole here: kept as is
    from nnfb import validate_frame

    counts = small_table.frame.copy()
    counts["straightness"] = np.round(counts["straightness"] * 10)  # a whole number in every stroke
    whole_table = validate_frame(counts, name="counts.csv", features=small_table.feature_names)
    frame = strokes_frame(whole_table, counting, np.zeros(len(whole_table)), rows)
    assert frame[title].dtype.kind == "i" and list(frame[title]) == [int(v) for v in counts["straightness"][:3]]


def test_strokes_are_counted_as_a_sentence_says_it():
    assert strokes_text(1, "novice") == "1 novice stroke" and strokes_text(3) == "3 strokes"
