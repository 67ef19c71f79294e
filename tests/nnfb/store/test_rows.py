"""Tables to rows: dates in file names, and the content id of a table imported without one."""

from __future__ import annotations

import pandas as pd

from nnfb.data import validate_frame
from nnfb.store import SessionStore, date_from_name


def test_dates_found_in_file_names():
    assert date_from_name("n13_2024-03-01.csv") == "2024-03-01"
    assert date_from_name("n13_2024-13-01.csv") is None
    assert date_from_name("novice13_session1.csv") is None


def test_a_table_without_a_source_hash_is_recorded_and_recognised_by_its_fingerprint(db):
    # Schema version 3 replaced the old frame hash: a table handed over without file bytes is identified by
    # StrokeTable.fingerprint, like every other import.
    frame = pd.DataFrame(
        {
            "participant": ["P1", "P1"],
            "stroke": [1, 2],
            "label": ["expert", "novice"],
            "drill_force": [0.25, 0.5],
            "duration": [0.3, 0.4],
        }
    )
    table = validate_frame(frame, name="t.csv")
    assert not table.content_hash
    store = SessionStore(db)
    first = store.import_table(table, "t.csv")
    assert first.content_sha256 == table.fingerprint
    assert first.sessions[0].fingerprint == store.session_table(first.session_ids[0]).fingerprint
    again = store.import_table(table, "again.csv")
    assert not again.created and again.session_ids == first.session_ids
