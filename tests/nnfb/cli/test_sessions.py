"""``python -m nnfb sessions``: import, list and show as JSON and tables, delete only with --yes, the database from
--db or $NNFB_DB, and one-line errors with exit status 2."""

from __future__ import annotations

import json
from pathlib import Path

import pandas as pd
import pytest

from nnfb.cli import main
from nnfb.store import SessionStore
from tests.nnfb.store.conftest import NOVICE_FILES, counts


@pytest.fixture
def db(tmp_path: Path) -> Path:
    return tmp_path / "library" / "sessions.db"


def test_cli_list_and_show_json(db, capsys):
    assert main(["sessions", "import", *map(str, NOVICE_FILES[:2]), "--db", str(db)]) == 0
    assert capsys.readouterr().out.count("Stored") == 2
    assert main(["sessions", "list", "--db", str(db), "--format", "json"]) == 0
    listed = json.loads(capsys.readouterr().out)
    assert [(r["trainee"], r["session"], r["strokes"]) for r in listed] == [
        ("N13", "N13-S1", 320),
        ("N13", "N13-S2", 300),
    ]
    assert main(["sessions", "--db", str(db), "list"]) == 0  # --db is accepted before the action too
    text = capsys.readouterr().out
    assert text.splitlines()[0].split()[:3] == ["id", "trainee", "session"] and "N13-S2" in text
    assert main(["sessions", "show", str(listed[0]["id"]), "--db", str(db), "--format", "json"]) == 0
    shown = json.loads(capsys.readouterr().out)
    assert shown["strokes"] == 320 and shown["novice_share"] == 1.0 and shown["feedback_runs"] == []
    assert main(["sessions", "show", str(listed[0]["id"]), "--db", str(db)]) == 0
    assert "320" in capsys.readouterr().out


def test_cli_delete_needs_yes(db, capsys):
    (s,) = SessionStore(db).import_file(NOVICE_FILES[1]).sessions
    assert main(["sessions", "delete", str(s.id), "--db", str(db)]) == 2
    err = capsys.readouterr().err
    assert "--yes" in err and len(err.strip().splitlines()) == 1
    assert counts(db)[1] == 1
    assert main(["sessions", "delete", str(s.id), "--db", str(db), "--yes"]) == 0
    # Schema version 3: the session is in the bin (hidden, restorable), not gone.
    assert SessionStore(db).list_sessions() == [] and [d.id for d in SessionStore(db).deleted_sessions()] == [s.id]


def test_cli_uses_the_environment_variable(tmp_path, monkeypatch, capsys):
    monkeypatch.setenv("NNFB_DB", str(tmp_path / "env.db"))
    assert main(["sessions", "import", str(NOVICE_FILES[2])]) == 0
    assert SessionStore(tmp_path / "env.db").list_sessions()[0].session == "N13-S3"


@pytest.mark.parametrize(
    "argv, match",
    [
        (["sessions"], "needs an action"),
        (["sessions", "show", "99"], "no stored session 99"),
        (["sessions", "show", "abc"], "invalid int"),
        (["sessions", "export", "99", "--out", "x.csv"], "no stored session 99"),
        (["sessions", "delete", "99", "--yes"], "no stored session 99"),
        (["sessions", "import", "missing.csv"], "does not exist"),
        (["sessions", "import", str(NOVICE_FILES[0]), "--date", "yesterday"], "YYYY-MM-DD"),
        (["sessions", "list", "--format", "xml"], "invalid choice"),
    ],
)
def test_cli_bad_input_exits_2_with_one_line(db, capsys, argv, match):
    assert main([*argv, "--db", str(db)]) == 2
    err = capsys.readouterr().err
    assert match in err and len(err.strip().splitlines()) == 1


def test_cli_refuses_a_database_that_is_not_ours(tmp_path, capsys):
    other = tmp_path / "other.db"
    other.write_bytes(b"not sqlite" * 100)
    assert main(["sessions", "list", "--db", str(other)]) == 2
    assert "not an SQLite database" in capsys.readouterr().err


# -- schema version 3: outputs, owners, the bin, erasure, audit, decisions, terminal safety ----------------------


def test_export_onto_the_library_is_refused_and_the_library_survives(db, capsys):
    # Reported: `sessions export 1 --db v.db --out v.db` replaced the whole library with one CSV (exit 0).
    (s,) = SessionStore(db).import_file(NOVICE_FILES[0]).sessions
    before = db.read_bytes()
    for out in (db, f"{db}-wal", db.parent / "." / db.name):
        assert main(["sessions", "export", str(s.id), "--db", str(db), "--out", str(out)]) == 2
        err = capsys.readouterr().err
        assert "is the session library" in err and len(err.strip().splitlines()) == 1
    assert db.read_bytes() == before
    assert [x.id for x in SessionStore(db).list_sessions()] == [s.id]


def test_outputs_into_a_bundle_or_onto_a_device_are_refused_before_any_work(db, saved_bundle, capsys, monkeypatch):
    (s,) = SessionStore(db).import_file(NOVICE_FILES[0]).sessions
    metadata = (saved_bundle / "metadata.json").read_bytes()
    names = sorted(p.name for p in saved_bundle.iterdir())
    monkeypatch.setattr(SessionStore, "session_frame", lambda *a, **k: pytest.fail("work began"))
    monkeypatch.setattr(SessionStore, "decisions", lambda *a, **k: pytest.fail("work began"))
    for argv in (
        ["export", str(s.id), "--out", str(saved_bundle / "metadata.json")],
        ["export", str(s.id), "--out", str(saved_bundle / "session.csv")],
        ["export", str(s.id), "--out", "/dev/null"],
        ["decisions", str(s.id), "--out", str(db)],
        ["audit", "--out", str(saved_bundle / "audit.txt")],
    ):
        assert main(["sessions", *argv, "--db", str(db)]) == 2, argv
        assert len(capsys.readouterr().err.strip().splitlines()) == 1
    assert (saved_bundle / "metadata.json").read_bytes() == metadata
    assert sorted(p.name for p in saved_bundle.iterdir()) == names


def test_educators_see_and_touch_only_their_own_sessions(db, capsys, fast_hashing, tmp_path):
    store = SessionStore(db)
    for name in ("alice", "bob"):
        store.create_account(name, "a long password")
    assert main(["sessions", "import", str(NOVICE_FILES[0]), "--educator", "alice", "--db", str(db)]) == 0
    assert main(["sessions", "import", str(NOVICE_FILES[0]), "--educator", "bob", "--db", str(db)]) == 0
    out = capsys.readouterr().out
    assert out.count("Stored") == 2 and "already" not in out  # Bob is not told that Alice has these strokes
    alice_id = store.list_sessions(actor=store.actor_for("alice"))[0].id
    assert main(["sessions", "list", "--educator", "bob", "--format", "json", "--db", str(db)]) == 0
    assert [r["owner"] for r in json.loads(capsys.readouterr().out)] == ["bob"]
    for argv in (
        ["show", str(alice_id)],
        ["export", str(alice_id), "--out", str(tmp_path / "x.csv")],
        ["delete", str(alice_id), "--yes"],
        ["decisions", str(alice_id)],
    ):
        assert main(["sessions", *argv, "--educator", "bob", "--db", str(db)]) == 2
        assert f"no stored session {alice_id}" in capsys.readouterr().err
    assert not (tmp_path / "x.csv").exists()
    assert main(["sessions", "audit", "--educator", "bob", "--format", "json", "--db", str(db)]) == 0
    assert {r["educator"] for r in json.loads(capsys.readouterr().out)} == {"bob"}
    assert main(["sessions", "list", "--educator", "mallory", "--db", str(db)]) == 2
    assert "not an educator" in capsys.readouterr().err


def test_delete_restore_and_purge(db, capsys):
    (s,) = SessionStore(db).import_file(NOVICE_FILES[1]).sessions
    assert main(["sessions", "delete", str(s.id), "--yes", "--db", str(db)]) == 0
    assert "restore" in capsys.readouterr().out
    assert main(["sessions", "list", "--deleted", "--db", str(db)]) == 0
    listed = capsys.readouterr().out
    assert "purged after" in listed and "N13-S2" in listed
    assert main(["sessions", "restore", str(s.id), "--db", str(db)]) == 0
    assert SessionStore(db).get_session(s.id).deleted_at is None
    capsys.readouterr()
    assert main(["sessions", "purge", "--db", str(db)]) == 2
    assert "--all-expired" in capsys.readouterr().err
    assert main(["sessions", "delete", str(s.id), "--yes", "--db", str(db)]) == 0
    assert main(["sessions", "purge", str(s.id), "--db", str(db)]) == 2  # needs --yes
    assert main(["sessions", "purge", "--all-expired", "--db", str(db)]) == 0  # not expired yet: kept
    assert counts(db)[1] == 1
    assert main(["sessions", "purge", str(s.id), "--yes", "--db", str(db)]) == 0
    assert counts(db) == (0, 0, 0, 0)


def test_erase_trainee_needs_yes_and_removes_them(db, capsys):
    SessionStore(db).import_file(NOVICE_FILES[0])
    assert main(["sessions", "erase-trainee", "N13", "--db", str(db)]) == 2
    assert "--yes" in capsys.readouterr().err and counts(db)[1] == 1
    assert main(["sessions", "erase-trainee", "N13", "--yes", "--db", str(db)]) == 0
    assert "1 session" in capsys.readouterr().out and counts(db) == (0, 0, 0, 0)


def test_decisions_and_audit_as_csv_json_and_files(db, capsys, tmp_path):
    store = SessionStore(db)
    (s,) = store.import_file(NOVICE_FILES[0]).sessions
    store.record_decision(s.id, 4, "edit", changes=[("drill_force", 0.4, 0.6)], note="firmer")
    assert main(["sessions", "decisions", str(s.id), "--db", str(db)]) == 0
    csv_text = capsys.readouterr().out
    assert csv_text.splitlines()[0].startswith("id,session_id,position,stroke,action,suggested_by")
    assert "educator" in csv_text and "drill_force: 0.4 -> 0.6" in csv_text
    out = tmp_path / "decisions.json"
    assert main(["sessions", "decisions", str(s.id), "--format", "json", "--out", str(out), "--db", str(db)]) == 0
    assert json.loads(out.read_text())[0]["note"] == "firmer"
    assert "Wrote 1 decision of" in capsys.readouterr().out
    assert main(["sessions", "audit", "--db", str(db)]) == 0
    audit = capsys.readouterr().out
    assert audit.splitlines()[0].split() == ["id", "at", "educator", "action", "object", "detail"]
    assert "decision" in audit and "import" in audit
    assert main(["sessions", "audit", "--format", "json", "--action", "import", "--db", str(db)]) == 0
    assert [r["action"] for r in json.loads(capsys.readouterr().out)] == ["import"]


def test_ids_with_terminal_escapes_never_reach_the_terminal_raw(db, capsys):
    from tests.nnfb.store.conftest import session_csv

    evil = "N\x1b[2J\x1b]0;owned\x07\u202e1"
    SessionStore(db).import_bytes(session_csv(5, participants=(evil,), sessions=("S\x1b[31m1",), n=3), "e\x1b.csv")
    for argv in (
        ["list"],
        ["list", "--format", "json"],
        ["show", "1"],
        ["show", "1", "--format", "json"],
        ["audit"],
        ["import", str(NOVICE_FILES[0])],
    ):
        assert main(["sessions", *argv, "--db", str(db)]) == 0
        out = capsys.readouterr().out
        assert "\x1b" not in out and "\x07" not in out and "\u202e" not in out, argv
    assert main(["sessions", "list", "--format", "json", "--db", str(db)]) == 0
    listed = json.loads(capsys.readouterr().out)
    assert evil in {r["trainee"] for r in listed}  # escaped for the terminal, exact in the JSON


def test_cli_list_keeps_a_long_trainee_code_from_widening_every_line(db, tmp_path, capsys):
    """A 500-character participant code (a pasted note, a broken export) made every line of 'sessions list' 500+
    characters wide, padded with spaces: the table's cells are cut in the middle at 40 characters (the JSON keeps
    them whole)."""
    long_code = "Z" * 480 + "-trainee-N7"
    path = tmp_path / "long.csv"
    frame = pd.read_csv(NOVICE_FILES[0])
    frame.assign(participant=long_code, session=long_code + "-S1").to_csv(path, index=False)
    assert main(["sessions", "import", str(NOVICE_FILES[1]), str(path), "--db", str(db)]) == 0
    capsys.readouterr()
    assert main(["sessions", "list", "--db", str(db)]) == 0
    lines = capsys.readouterr().out.splitlines()
    assert max(len(line) for line in lines) < 200, max(len(line) for line in lines)
    assert any("-trainee-N7" in line and "…" in line for line in lines), lines
    assert main(["sessions", "list", "--db", str(db), "--format", "json"]) == 0
    assert long_code in {r["trainee"] for r in json.loads(capsys.readouterr().out)}
