"""StrokeTable's per-row accessors: asking for some rows gives exactly those rows of the whole answer."""

from __future__ import annotations

import io

from hypothesis import given, settings
from hypothesis import strategies as st

from nnfb.data import load_strokes

CSV = "participant,session,stroke,duration,force\nN01,S1,a,0.4,0.2\n,S1,b,0.5,0.3\nN02,,c,0.6,0.4\nN02,S2,d,0.7,0.5\n"
NO_IDS = "duration,force\n0.4,0.2\n0.5,0.3\n0.6,0.4\n0.7,0.5\n"


@settings(max_examples=50, deadline=None)
@given(rows=st.lists(st.integers(0, 3), max_size=8), with_ids=st.booleans())
def test_rows_of_an_accessor_are_those_rows_of_the_whole_column(rows, with_ids):
    table = load_strokes(io.BytesIO((CSV if with_ids else NO_IDS).encode()), name="t.csv")
    assert table.stroke_ids(rows) == [table.stroke_ids()[r] for r in rows]
    for name in ("participant", "session", "absent"):
        assert table.column_or_none(name, rows) == [table.column_or_none(name)[r] for r in rows]


def test_row_numbers_are_one_based_and_absent_columns_are_none():
    table = load_strokes(io.BytesIO(NO_IDS.encode()), name="t.csv")
    assert table.stroke_ids([3, 0]) == ["4", "1"]
    assert table.column_or_none("participant", [3, 0]) == [None, None]
    with_ids = load_strokes(io.BytesIO(CSV.encode()), name="t.csv")
    assert with_ids.stroke_ids([3, 0]) == ["d", "a"]
    assert with_ids.column_or_none("participant", [3, 2]) == ["N02", "N02"]
