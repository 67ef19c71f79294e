"""The session library (nnfb.store.SessionStore) on real database files in tmp_path: import, split, list, rebuild
and export exactly; idempotent and atomic imports; concurrent threads and processes; stored feedback runs."""

from __future__ import annotations

import json
import subprocess
import sys
import threading

import numpy as np
import pandas as pd
import pytest

import nnfb.store.rows as rows_module
from nnfb import FeedbackSettings, InputError, generate_feedback, load_strokes
from nnfb.cli import main
from nnfb.export import restore_cell
from nnfb.store import SessionStore
from tests.conftest import ROOT
from tests.nnfb.store.conftest import FEATURES, NOVICE_FILES, counts, session_csv

# -- import, list, show, export -----------------------------------------------------------------------------------


def test_import_list_export_round_trip(db, tmp_path):
    store = SessionStore(db)
    results = [store.import_file(path) for path in NOVICE_FILES]
    assert all(r.created and len(r.sessions) == 1 for r in results)
    listed = store.list_sessions()
    assert [s.session for s in listed] == ["N13-S1", "N13-S2", "N13-S3", "N13-S4"]
    assert store.trainees() == ["N13"] and store.list_sessions(trainee="N13") == listed
    assert store.list_sessions(trainee="nobody") == []
    for path, result in zip(NOVICE_FILES, results, strict=True):
        original = load_strokes(path)
        stored = result.sessions[0]
        assert stored.n_strokes == len(original) and stored.source_name == path.name
        expected_share = None if original.labels is None else float(np.mean(original.labels == 0))
        assert stored.novice_share == expected_share
        rebuilt = store.session_table(stored.id)
        pd.testing.assert_frame_equal(rebuilt.frame, original.frame)
        out = tmp_path / f"export_{stored.id}.csv"
        assert main(["sessions", "export", str(stored.id), "--db", str(db), "--out", str(out)]) == 0
        again = load_strokes(out)
        pd.testing.assert_frame_equal(again.frame, original.frame)  # exact: floats are written as repr()
        assert (again.labels is None) == (original.labels is None)


def test_a_file_with_several_participants_and_sessions_is_split(db, tmp_path):
    raw = session_csv(3, participants=("A1", "B2"), sessions=("S1", "S2"), n=5)
    result = SessionStore(db).import_bytes(raw, "course_2024-05-06.csv")
    assert [(s.trainee, s.session, s.n_strokes) for s in result.sessions] == [
        ("A1", "S1", 5),
        ("A1", "S2", 5),
        ("B2", "S1", 5),
        ("B2", "S2", 5),
    ]
    assert {s.date for s in result.sessions} == {"2024-05-06"}
    assert SessionStore(db).trainees() == ["A1", "B2"]
    original = load_strokes(raw)
    for s in result.sessions:
        rows = ((original.frame["participant"] == s.trainee) & (original.frame["session"] == s.session)).to_numpy()
        expected = original.frame[rows].reset_index(drop=True)
        pd.testing.assert_frame_equal(SessionStore(db).session_frame(s.id), expected)


def test_file_without_id_columns_is_one_session_named_after_the_file(db):
    frame = pd.read_csv(pd.io.common.BytesIO(session_csv(4, n=6, labels=False)))
    raw = frame.drop(columns=["participant", "session"]).to_csv(index=False).encode()
    store = SessionStore(db)
    result = store.import_bytes(raw, "trainee_x.csv", trainee="X9", date="2024-02-29")
    (s,) = result.sessions
    assert (s.trainee, s.session, s.date, s.novice_share) == ("X9", "trainee_x", "2024-02-29", None)
    assert list(store.session_frame(s.id).columns) == ["stroke", "time", *FEATURES]
    with pytest.raises(InputError, match="YYYY-MM-DD"):
        store.import_bytes(session_csv(5), "y.csv", date="29/02/2024")


def test_reimport_is_recognised_by_content_and_not_duplicated(db):
    store = SessionStore(db)
    first = store.import_file(NOVICE_FILES[0])
    before = counts(db)
    again = store.import_file(NOVICE_FILES[0])
    renamed = store.import_bytes(NOVICE_FILES[0].read_bytes(), "renamed copy.csv")
    assert not again.created and not renamed.created
    assert again.session_ids == renamed.session_ids == first.session_ids
    assert "already stored" in again.message and str(first.session_ids[0]) in again.message
    assert counts(db) == before
    assert main(["sessions", "import", str(NOVICE_FILES[0]), "--db", str(db)]) == 0
    assert counts(db) == before


def test_failed_import_leaves_the_database_as_it_was(db, monkeypatch):
    store = SessionStore(db)
    store.import_file(NOVICE_FILES[0])
    before = counts(db)
    real = rows_module.insert_strokes
    calls = []

    def fail_on_second_session(conn, session_id, data, rows):
        calls.append(session_id)
        real(conn, session_id, data, rows)  # the first session's strokes are written, then the import breaks
        if len(calls) == 2:
            raise RuntimeError("disk pulled out half-way")

    monkeypatch.setattr(rows_module, "insert_strokes", fail_on_second_session)
    raw = session_csv(6, participants=("F1", "F2"), n=4)
    with pytest.raises(RuntimeError, match="half-way"):
        store.import_bytes(raw, "broken.csv")
    assert len(calls) == 2
    assert counts(db) == before
    assert "F1" not in store.trainees()
    monkeypatch.setattr(rows_module, "insert_strokes", real)
    assert store.import_bytes(raw, "broken.csv").created  # nothing half-stored blocks a retry
    assert counts(db)[1] == before[1] + 2


def test_invalid_file_stores_nothing(db, tmp_path):
    bad = tmp_path / "bad.csv"
    bad.write_text("participant,drill_force\nP1,strong\n")
    store = SessionStore(db)
    with pytest.raises(InputError, match="drill_force"):
        store.import_file(bad)
    assert store.list_sessions() == []


def test_formula_like_ids_are_neutralised_in_the_export_and_restorable(db, tmp_path):
    raw = session_csv(7, participants=("=HYPERLINK(1)",), n=3)
    (s,) = SessionStore(db).import_bytes(raw, "evil.csv").sessions
    out = tmp_path / "evil.csv"
    assert main(["sessions", "export", str(s.id), "--db", str(db), "--out", str(out)]) == 0
    cells = pd.read_csv(out, dtype=str)["participant"]
    assert set(cells) == {"'=HYPERLINK(1)"} and {restore_cell(c) for c in cells} == {"=HYPERLINK(1)"}


# -- concurrency --------------------------------------------------------------------------------------------------


def test_concurrent_threads_lose_nothing(db):
    store = SessionStore(db)  # one object shared by every thread, on a database none of them has created yet
    errors: list[BaseException] = []
    barrier = threading.Barrier(8)

    def work(i: int) -> None:
        try:
            barrier.wait()
            for j in range(3):
                store.import_bytes(
                    session_csv(100 + 10 * i + j, participants=(f"T{i}",), sessions=(f"S{j}",)), f"t{i}_{j}.csv"
                )
        except BaseException as err:  # reported below: a thread's exception is otherwise lost
            errors.append(err)

    threads = [threading.Thread(target=work, args=(i,)) for i in range(8)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    assert not errors, errors
    assert counts(db)[:3] == (8, 24, 24 * 12)
    assert store.list_sessions(trainee="T5")[2].session == "S2"


# A writer process. It loads nnfb.store without the package's __init__ (which imports torch: ~7 s per process on a
# busy machine) and waits for the gate file, so that every process writes at the same time.
WRITER = """
import sys, time, types
from pathlib import Path
root, db, gate, *files = sys.argv[1:]
package = types.ModuleType("nnfb")
package.__path__ = [str(Path(root) / "nnfb")]
sys.modules["nnfb"] = package
from nnfb.store import SessionStore
store = SessionStore(db)
print("ready", flush=True)
while not Path(gate).exists():
    time.sleep(0.005)
for name in files:
    result = store.import_file(name)
    print(("created " if result.created else "found ") + Path(name).name, flush=True)
"""


def test_concurrent_processes_lose_nothing(db, tmp_path):
    gate = tmp_path / "go"
    shared = tmp_path / "shared.csv"  # every process also imports this one file: it must be stored once
    shared.write_bytes(session_csv(199, participants=("SH",)))
    procs = []
    for i in range(4):
        batch = []
        for j in range(5):
            path = tmp_path / f"p{i}_{j}.csv"
            path.write_bytes(session_csv(200 + 10 * i + j, participants=(f"P{i}",), sessions=(f"S{j}",)))
            batch.append(str(path))
        batch.insert(2, str(shared))
        procs.append(
            subprocess.Popen(
                [sys.executable, "-c", WRITER, str(ROOT), str(db), str(gate), *batch],
                stdout=subprocess.PIPE,
                stderr=subprocess.PIPE,
                text=True,
            )
        )
    try:
        for p in procs:
            first = p.stdout.readline().strip()
            assert first == "ready", (first, p.stderr.read() if p.poll() is not None else "")
    finally:
        gate.touch()  # always: a writer must never be left waiting
        outputs = [p.communicate(timeout=120) for p in procs]
    assert [p.returncode for p in procs] == [0, 0, 0, 0], outputs
    assert counts(db)[:3] == (5, 21, 21 * 12), outputs
    lines = [line for out, _ in outputs for line in out.splitlines()]
    assert lines.count("created shared.csv") == 1 and lines.count("found shared.csv") == 3, outputs


# -- feedback runs ------------------------------------------------------------------------------------------------


def test_feedback_runs_are_stored_and_rebuilt_exactly(db, small_bundle):
    store = SessionStore(db)
    (s,) = store.import_bytes(session_csv(8, n=30), "run.csv").sessions
    table = store.session_table(s.id)
    settings = FeedbackSettings.create(max_changes=1, frozen=["duration"])
    run = generate_feedback(small_bundle, table, methods=["nnfb"], settings=settings, random_state=4)
    run_id = store.save_run(s.id, run)
    loaded = store.load_run(run_id)
    assert loaded.results == run.results
    assert loaded.to_records() == run.to_records()
    assert loaded.settings == json.loads(json.dumps(run.settings))
    assert store.find_run(s.id, run.settings) == run_id
    assert store.find_run(s.id, {**run.settings, "random_state": 5}) is None
    lam = run.settings["method_params"]["nnfb"]["lam"]
    assert store.find_run(s.id, {"model_id": small_bundle.model_id, "method_params": {"nnfb": {"lam": lam}}}) == run_id
    assert store.find_run(s.id, {"method_params": {"nnfb": {"lam": lam + 1}}}) is None
    assert store.find_run(s.id, {"method_params": {"sv": {}}}) is None
    (stored,) = store.runs(s.id)
    assert (stored.methods, stored.model_id, stored.seed, stored.n_results) == (
        ("nnfb",),
        small_bundle.model_id,
        4,
        len(run),
    )
    assert store.get_session(s.id).n_runs == 1
    # Schema version 3: delete moves the session to the bin; purging removes it with its strokes and runs.
    store.delete_session(s.id)
    assert store.list_sessions() == [] and counts(db) == (1, 1, 30, 1)
    store.purge_sessions([s.id])
    assert counts(db) == (0, 0, 0, 0)
