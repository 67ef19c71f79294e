"""The JSON records of results: :func:`nnfb.results.record_dict` writes the keys asked for, in that order, and the
records' ``to_dict`` keep the CLI's contract (``RECORD_KEYS`` first, then the rest, key for key); the report's and the
library's decision records write the fields they share in one order."""

from __future__ import annotations

import json
import math

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from nnfb.report.inputs import StrokeDecision
from nnfb.results import (
    RECORD_KEYS,
    Alternative,
    Change,
    Driver,
    FeedbackResult,
    log_odds,
    record_dict,
    rounds_up_to_threshold,
)
from nnfb.store.records import Decision, EditedChange

CHANGES = (Change("drill_force", 0.2, 0.4, "N"), Change("speed", 3.0, 1.5))


def test_record_dict_writes_the_keys_in_order_and_records_as_their_dicts() -> None:
    alternative = Alternative(CHANGES[:1], 0.7, "slower", ())
    assert list(record_dict(alternative, ("message", "changes", "reached_expert"))) == [
        "message",
        "changes",
        "reached_expert",
    ]
    assert record_dict(alternative, ("changes", "consequences", "p_expert_after")) == {
        "changes": [{"feature": "drill_force", "from": 0.2, "to": 0.4, "unit": "N"}],
        "consequences": [],
        "p_expert_after": 0.7,
    }


def test_a_result_writes_the_cli_record_key_for_key() -> None:
    alternative = Alternative(CHANGES[1:], 0.3, "", CHANGES[:1])
    driver = Driver("speed", 0.25, 3.0, 1.0)
    result = FeedbackResult(
        "nnfb",
        "s7",
        6,
        None,
        "S2",
        True,
        0.1,
        0.9,
        CHANGES,
        "m",
        0.5,
        "abc",
        (("lam", 0.1),),
        (1.0, 2.0),
        optimal=False,
        outcome="reached",
        drivers=(driver,),
        alternatives=(alternative,),
        consequences=CHANGES[1:],
    )
    record = result.to_dict()
    assert tuple(record)[: len(RECORD_KEYS)] == RECORD_KEYS
    expected = {
        "stroke": "s7",
        "participant": None,
        "method": "nnfb",
        "predicted_novice": True,
        "p_expert_before": 0.1,
        "p_expert_after": 0.9,
        "changes": [c.to_dict() for c in CHANGES],
        "message": "m",
        "seconds": 0.5,
        "reached_expert": True,
        "drivers": [driver.to_dict()],
        "alternatives": [
            {
                "changes": [CHANGES[1].to_dict()],
                "p_expert_after": 0.3,
                "reached_expert": False,
                "message": "",
                "consequences": [CHANGES[0].to_dict()],
            }
        ],
        "session": "S2",
        "row": 6,
        "model": "abc",
        "optimal": False,
        "outcome": "reached",
        "consequences": [CHANGES[1].to_dict()],
    }
    assert record == expected and list(record) == list(expected)  # the same keys, in the same order
    again = FeedbackResult.from_dict(json.loads(json.dumps(record)))
    assert again.to_dict() == record and again.alternatives == (alternative,)


def test_both_decision_records_write_the_shared_fields_between_their_own_keys() -> None:
    shared = ["stroke", "action", "suggested_by", "method", "changes", "note", "educator"]
    stored = Decision(1, 2, 3, "s4", "nnfb", "edit", (EditedChange("speed", 3.0, 1.5),), "slower", "alice", "t0")
    assert list(stored.to_dict()) == ["id", "session_id", "position", *shared, "created_at"]
    assert stored.to_dict()["changes"] == [{"feature": "speed", "from": 3.0, "to": 1.5}]
    assert stored.to_dict()["suggested_by"] == "educator" and stored.to_dict()["created_at"] == "t0"
    reported = StrokeDecision(4, "reject", "sv", decided_at="t1", stroke="s5")
    assert reported.to_dict() == {
        "row": 4,
        "stroke": "s5",
        "action": "reject",
        "suggested_by": "sv",
        "method": "sv",
        "changes": [],
        "note": "",
        "educator": None,
        "decided_at": "t1",
    }
    assert list(reported.to_dict()) == ["row", *shared, "decided_at"]


@settings(max_examples=300, deadline=None)
@given(st.floats(min_value=0.0, max_value=1.0))
def test_one_probability_is_rated_as_an_array_of_it_is(p: float) -> None:
    # The records ask these of one value at a time (a faster path than numpy's); they must agree with the arrays'.
    array = np.array([p])
    assert math.isclose(log_odds(p), float(log_odds(array)[0]), rel_tol=1e-12, abs_tol=1e-12)
    assert rounds_up_to_threshold(p) == bool(rounds_up_to_threshold(array)[0])
    assert math.isfinite(log_odds(p))
