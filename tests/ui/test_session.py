"""ui.session: the Session page's strokes table puts the stroke, its rating and NNFB's suggestion first."""

from __future__ import annotations

import pandas as pd

from ui.session import FIRST_COLUMNS, column_order
from ui.widgets import CONFIDENCE


def test_the_stroke_its_rating_and_the_suggestion_come_first_and_no_column_is_lost():
    table = pd.DataFrame(columns=["drill_force", "NNFB suggestion", "stroke", CONFIDENCE, "rated", "length"])
    order = column_order(table)
    assert order == ["stroke", CONFIDENCE, "rated", "NNFB suggestion", "drill_force", "length"]
    assert sorted(order) == sorted(table.columns) and set(FIRST_COLUMNS) - set(table.columns) == {
        "time (s)",
        "makes it expert-like",
    }
