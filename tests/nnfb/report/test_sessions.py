"""The sessions of a stroke table and picking one (or all of one trainee's) for a report."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

from nnfb.data import validate_frame
from nnfb.errors import InputError
from nnfb.report import select_sessions, table_sessions


@pytest.fixture(scope="module")
def course():
    """Two trainees: P1 with sessions A and B, P2 with session A (interleaved rows)."""
    frame = pd.DataFrame(
        {
            "participant": ["P1", "P2", "P1", "P1", "P2", "P1"],
            "session": ["A", "A", "B", "A", "A", "B"],
            "stroke": list(range(1, 7)),
            "force": [0.1, 0.2, 0.3, 0.4, 0.5, 0.6],
        }
    )
    return validate_frame(frame, name="course.csv", content_hash="course")


def test_sessions_in_order_of_first_appearance(course):
    groups = table_sessions(course)
    assert [(g.participant, g.session, g.rows.tolist()) for g in groups] == [
        ("P1", "A", [0, 3]),
        ("P2", "A", [1, 4]),
        ("P1", "B", [2, 5]),
    ]
    assert groups[0].label == "P1 · A"


def test_a_table_without_id_columns_is_one_session():
    table = validate_frame(pd.DataFrame({"force": [0.1, 0.2]}), name="plain.csv")
    (group,) = table_sessions(table)
    assert group.participant is None and group.session is None and group.label == "(no participant) · (no session)"
    assert select_sessions(table) is table


@pytest.mark.parametrize(
    ("kwargs", "rows"),
    [
        ({"participant": "P1", "session": "B"}, [2, 5]),
        ({"participant": "P2"}, [1, 4]),
        ({"session": "B"}, [2, 5]),
        ({"participant": "P1", "all_sessions": True}, [0, 2, 3, 5]),
    ],
)
def test_picking_a_session(course, kwargs, rows):
    picked = select_sessions(course, **kwargs)
    assert picked.X[:, 0].tolist() == course.X[rows, 0].tolist()
    assert picked.fingerprint != course.fingerprint


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({}, r"holds 3 sessions \('P1 · A', 'P2 · A', 'P1 · B'\); a report covers one session"),
        ({"session": "A"}, r"holds 2 sessions"),
        ({"participant": "P1"}, r"holds 2 sessions"),
        ({"participant": "P9"}, r"has no participant 'P9'; it holds 3 sessions"),
        ({"participant": "P1", "session": "C"}, r"has no participant 'P1' session 'C'"),
        ({"all_sessions": True}, r"sessions of 2 trainees \('P1', 'P2'\)"),
        ({"participant": "P9", "all_sessions": True}, r"no participant 'P9'"),
        ({"session": "A", "all_sessions": True}, "not both"),
    ],
)
def test_a_choice_that_names_no_single_session_is_refused(course, kwargs, match):
    with pytest.raises(InputError, match=match):
        select_sessions(course, **kwargs)


def test_every_session_is_one_of_the_groups(course):
    rows = np.sort(np.concatenate([g.rows for g in table_sessions(course)]))
    assert rows.tolist() == list(range(len(course)))


def test_sessions_whose_long_names_differ_at_the_end_are_told_apart_in_the_refusal():
    """A trainee code of 25 characters and sessions '<code>-S1', '<code>-S2': the message listed both as
    '…· Dr. Anna Maria Gonzalez-Ri…', the same text twice, so the educator could not tell which to pick."""
    code = "Dr. Anna Maria Gonzalez-Rivera"
    frame = pd.DataFrame(
        {"participant": [code] * 4, "session": [f"{code}-S1"] * 2 + [f"{code}-S2"] * 2, "force": [0.1, 0.2, 0.3, 0.4]}
    )
    table = validate_frame(frame, name="long.csv", content_hash="long")
    with pytest.raises(InputError) as err:
        select_sessions(table, session=None, participant=code)
    shown = str(err.value)
    assert "S1'" in shown and "S2'" in shown, shown
