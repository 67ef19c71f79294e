"""nnfb.export: a text cell a spreadsheet would run as a formula is quoted, and the quoting can be undone."""

from __future__ import annotations

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from nnfb.export import restore_cell, safe_cell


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
