"""ui.progress: the Progress page's tables, built from stored sessions without a running app."""

from __future__ import annotations

from collections import Counter

import pandas as pd

from nnfb import StoredSession
from ui.progress import advice_table, distinct_labels


def stored(session_id: int, name: str, n_strokes: int = 10, date: str | None = None) -> StoredSession:
    return StoredSession(
        id=session_id,
        trainee="N01",
        session=name,
        date=date,
        source_name=f"{name}.csv",
        content_sha256="0" * 64,
        imported_at="2026-01-01T00:00:00",
        n_strokes=n_strokes,
        n_labelled=0,
        n_novice=0,
        n_runs=0,
        feature_names=("drill_force",),
    )


def test_two_sessions_with_one_name_get_their_ids_in_the_labels():
    sessions = [stored(1, "S1"), stored(2, "S2"), stored(3, "S1")]
    assert distinct_labels(sessions) == ["S1 (#1)", "S2", "S1 (#3)"]


def test_the_advice_table_names_the_most_frequent_advice_and_its_share_of_novice_strokes():
    sessions = [stored(1, "S1", 30, "2026-01-02"), stored(2, "S2", 20)]
    counts = [Counter({("drill_force", "increase"): 6, ("stroke_length", "decrease"): 2}), Counter()]
    table = advice_table(["S1", "S2"], sessions, counts, [8, 0], {"drill_force": "drill force"})
    first, second = table.iloc[0], table.iloc[1]
    assert first["most frequent advice"] == "increase drill force" and first["of novice strokes"] == 6 / 8
    assert (first["feature"], first["direction"]) == ("drill force", "increase")  # the metric's label, not its column
    assert (first["date"], first["strokes"], first["rated novice"]) == ("2026-01-02", 30, 8)
    # No novice stroke, no advice: blank words and no share, never "None".
    assert second["most frequent advice"] == "" and second["date"] == "" and pd.isna(second["of novice strokes"])
