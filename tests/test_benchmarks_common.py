"""benchmarks/_common.py: what several benchmark scripts share."""

from __future__ import annotations

from benchmarks._common import markdown_table


def test_markdown_table_has_header_separator_and_rows():
    lines = markdown_table(("a", "b c"), [["1", "x"], ("2", "")])
    assert lines == ["| a | b c |", "|---|---|", "| 1 | x |", "| 2 |  |"]


def test_markdown_table_without_rows_is_header_and_separator():
    assert markdown_table(["only"], []) == ["| only |", "|---|"]
