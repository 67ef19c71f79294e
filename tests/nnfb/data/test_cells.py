"""The tally every cell problem is counted with (nnfb.data.cells._BadCells): how many, and the first one."""

from __future__ import annotations

import numpy as np

from nnfb.data.cells import _BadCells, _LabelProblems


def test_bad_cells_are_counted_over_every_chunk_and_the_first_is_kept():
    tally = _BadCells()
    read: list[int] = []

    def text(row: int) -> str:
        read.append(row)
        return f"row {row}"

    tally.note(np.array([False, False]), np.array([2, 3]), lambda row: "never")  # nothing bad: nothing kept
    assert (tally.count, tally.line, tally.value) == (0, 0, "")
    tally.note(np.array([False, True, True]), np.array([4, 5, 6]), text)
    tally.note(np.array([True, False]), np.array([7, 8]), text)
    assert (tally.count, tally.line, tally.value) == (3, 5, "row 1")
    assert read == [1]  # the text of the first bad cell only


def test_a_tally_without_text_keeps_the_line_only():
    tally = _BadCells()
    tally.note(np.array([True, True]), np.array([9, 10]))
    assert (tally.count, tally.line, tally.value) == (2, 9, "")


def test_label_problems_are_a_tally_with_the_spellings_seen():
    problems = _LabelProblems()
    problems.note(np.array([True]), np.array([3]), lambda row: "maybe")
    assert (problems.count, problems.line, problems.value, problems.seen) == (1, 3, "maybe", set())
