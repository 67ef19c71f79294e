"""ui.sessions: the Sessions page's table of stored sessions, its search and the feedback runs of one."""

from __future__ import annotations

import pandas as pd

from nnfb import SessionStore, validate_frame
from tests.conftest import make_table
from ui.sessions import filter_frame, runs_frame, sessions_frame


def test_search_needs_every_word():
    frame = pd.DataFrame(
        {
            "id": [1, 2, 3],
            "trainee": ["N13", "N13", "E03"],
            "session": ["S1", "S2", "S1"],
            "date": ["", "2024-03-01", ""],
            "source file": ["a.csv", "b.csv", "c.csv"],
        }
    )
    assert list(filter_frame(frame, "n13 s1")["id"]) == [1]
    assert list(filter_frame(frame, "2024")["id"]) == [2]
    assert list(filter_frame(frame, "  ")["id"]) == [1, 2, 3]
    assert filter_frame(frame, "nobody").empty


def test_sessions_frame_takes_the_novice_share_from_labels_else_from_the_model(tmp_path):
    store = SessionStore(tmp_path / "s.db")
    table = make_table(n=60)
    frame = make_table(n=40, seed=1).frame.drop(columns="label")
    unlabelled = validate_frame(frame, name="unlabelled.csv", content_hash="unlabelled")
    labelled = store.import_table(table, "labelled.csv").sessions
    rated = store.import_table(unlabelled, "unlabelled.csv").sessions
    ratings = {s.id: (0.25, 0.6) for s in rated}
    frame = sessions_frame([*labelled, *rated], ratings)
    assert not frame.astype(str).isin(["None"]).any().any()  # a missing number is a blank cell, never "None"
    assert len(frame) == len(labelled) + len(rated)
    by_id = frame.set_index("id")
    for s in labelled:
        assert by_id.loc[s.id, "from"] == "labels" and by_id.loc[s.id, "novice share"] == s.novice_share
        assert pd.isna(by_id.loc[s.id, "rated novice (model)"])
    for s in rated:
        assert by_id.loc[s.id, "from"] == "model" and by_id.loc[s.id, "novice share"] == 0.25
        assert by_id.loc[s.id, "confidence (model)"] == 0.6


def test_runs_frame_lists_each_stored_run(tmp_path, small_bundle):
    from nnfb import generate_feedback

    store = SessionStore(tmp_path / "r.db")
    table = make_table(n=30)
    (session,) = store.import_table(table, "one.csv").sessions[:1]
    assert runs_frame([]).empty and list(runs_frame([]).columns)[0] == "run"
    run = generate_feedback(small_bundle, store.session_table(session.id), methods=["nnfb"], random_state=4)
    run_id = store.save_run(session.id, run)
    frame = runs_frame(store.runs(session.id))
    assert list(frame["run"]) == [run_id] and frame["methods"].iloc[0] == "nnfb" and frame["seed"].iloc[0] == 4
    assert "T" not in frame["created (UTC)"].iloc[0]


def test_a_session_the_model_cannot_rate_says_why(tmp_path):
    store = SessionStore(tmp_path / "w.db")
    frame = make_table(n=40, seed=2, n_participants=1).frame.drop(columns="label")
    (session,) = store.import_table(validate_frame(frame, name="x.csv", content_hash="x"), "x.csv").sessions
    table = sessions_frame([session], {}, {session.id: "other metrics (missing: magnification)"})
    row = table.iloc[0]
    assert row["current model"] == "other metrics (missing: magnification)" and row["from"] == ""
    assert pd.isna(row["novice share"]) and pd.isna(row["rated novice (model)"])
