"""nnfb.export: a text cell a spreadsheet would run as a formula is quoted, and the quoting can be undone."""

from __future__ import annotations

import json

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from nnfb.export import JSON_DIGITS, plain_floats, restore_cell, safe_cell, to_json


@settings(max_examples=200, derandomize=True, deadline=None)
@given(st.text(max_size=20))
def test_safe_cell_is_inert_and_restore_cell_undoes_it(text):
    cell = safe_cell(text)
    assert not cell.startswith(("=", "+", "-", "@", "\t", "\r", "\n"))
    assert restore_cell(cell) == text


@pytest.mark.parametrize(
    "text", ["＝1+1", "﹦1+1", "＋cmd|' /C calc'!A0", "－2+3", "＠SUM(A1)", "\u22121+1", "＇quoted", "=\u0338x"]
)
def test_unicode_look_alikes_of_formula_characters_are_quoted_too(text):
    cell = safe_cell(text)
    assert cell == "'" + text  # the original text is kept, only quoted
    assert restore_cell(cell) == text


@settings(max_examples=300, derandomize=True, deadline=None)
@given(st.text(alphabet=st.sampled_from("=+-@'＝＋－＠﹦﹢﹣﹫＇\u2212\u0338\u0301 a1"), max_size=6))
def test_look_alike_cells_round_trip(text):
    assert restore_cell(safe_cell(text)) == text
    assert restore_cell(text) == text or safe_cell(restore_cell(text)) == text


@settings(max_examples=300, derandomize=True, deadline=None)
@given(st.floats(allow_nan=False, allow_infinity=False))
def test_json_floats_lose_only_binary_noise_and_read_back_as_the_same_text(value):
    shown = plain_floats(value)
    assert shown == pytest.approx(value, rel=1e-11, abs=0)
    assert float(f"{shown:.{JSON_DIGITS}g}") == shown and plain_floats(shown) == shown  # at most 12 digits
    text = to_json({"x": [shown, 3, None]})
    assert to_json(json.loads(text)) == text  # read back and written again: the very same text


def test_json_writes_the_numbers_arithmetic_meant():
    assert json.loads(to_json({"to": 625.48 + 1.2e-12, "share": (0.1 + 0.0275 - 1e-17,), "n": 3})) == {
        "to": 625.48,
        "share": [0.1275],
        "n": 3,
    }
    assert "625.4800000000012" not in to_json([625.4800000000012]) and to_json([0.3036397935701719]) == (
        "[\n  0.30363979357\n]"
    )


def test_a_carriage_return_inside_a_text_cell_keeps_the_row_whole():
    """pandas quotes a cell holding a line feed but not one holding a bare carriage return ('x\\ry' went out as
    'x\\ry,1'): a spreadsheet, and nnfb's own loader, broke the row in two there ('line 2 has 1 fields but the
    header has 2'). Written as the loader reads a quoted one, with a line feed; every row reads back whole."""
    import pandas as pd

    from nnfb.data import load_strokes
    from nnfb.export import frame_to_csv

    frame = pd.DataFrame({"participant": ["x\ry", "a\r\nb", "=c\rd"], "v": [1.0, 2.0, 3.0]})
    text = frame_to_csv(frame)
    assert "\r" not in text
    back = load_strokes(text.encode(), name="t.csv")
    assert [restore_cell(p) for p in back.frame["participant"]] == ["x\ny", "a\nb", "=c\nd"]
    assert list(back.frame["v"]) == [1.0, 2.0, 3.0]
