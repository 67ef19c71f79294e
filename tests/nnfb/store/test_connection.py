"""The library file itself unusable: read-only (the file or its folder), a damaged page, not a database — one
clear line each, from the store and from the command line (exit 2)."""

from __future__ import annotations

import os
import sqlite3
import subprocess
from pathlib import Path

import pytest

from nnfb import InputError
from nnfb.cli import main
from nnfb.store import SessionStore
from tests.nnfb.store.conftest import NOVICE_FILES, session_csv


def read_only(path: Path):
    """Make ``path`` read-only for this process, even as root (the immutable attribute); returns the undo."""
    if os.geteuid() == 0:
        subprocess.run(["chattr", "+i", str(path)], check=True)
        return lambda: subprocess.run(["chattr", "-i", str(path)], check=True)
    mode = path.stat().st_mode
    path.chmod(0o555 if path.is_dir() else 0o444)
    return lambda: path.chmod(mode)


@pytest.fixture
def stored(db):
    store = SessionStore(db)
    store.import_file(NOVICE_FILES[0])
    return db


@pytest.mark.parametrize("which", ["folder", "file"])
def test_a_read_only_library_is_one_clear_line(stored, which, capsys):
    # Reported: a valid library in a read-only folder was called "not an SQLite database".
    undo = read_only(stored.parent if which == "folder" else stored)
    try:
        with pytest.raises(InputError, match="is read-only") as err:
            store = SessionStore(stored)
            store.list_sessions()
            store.import_bytes(session_csv(1, n=3), "new.csv")  # a read-only file can be read, not written
        assert "not an SQLite database" not in str(err.value)
        for argv in (["sessions", "list"], ["sessions", "import", str(NOVICE_FILES[1])]):
            code = main([*argv, "--db", str(stored)])
            out = capsys.readouterr()
            if code == 0:  # listing a read-only file works
                assert which == "file" and argv[1] == "list"
                continue
            assert code == 2 and "read-only" in out.err and len(out.err.strip().splitlines()) == 1
    finally:
        undo()
    assert SessionStore(stored).import_file(NOVICE_FILES[1]).created  # writable again: nothing was damaged


def test_a_damaged_page_is_one_clear_line(db, capsys):
    store = SessionStore(db)
    for i in range(12):
        store.import_bytes(session_csv(i, participants=(f"P{i}",), n=40), f"f{i}.csv")
    with sqlite3.connect(db) as conn:
        conn.execute("PRAGMA wal_checkpoint(TRUNCATE)")
        page = conn.execute("PRAGMA page_size").fetchone()[0]
    data = bytearray(db.read_bytes())
    middle = (len(data) // page // 2) * page
    data[middle : middle + page] = b"\xa5" * page
    db.write_bytes(bytes(data))
    with pytest.raises(InputError, match="is damaged"):
        SessionStore(db).list_sessions()
    for argv in (
        ["sessions", "list"],
        ["sessions", "show", "1"],
        ["sessions", "export", "1", "--out", str(db.parent / "x.csv")],
    ):
        assert main([*argv, "--db", str(db)]) == 2
        err = capsys.readouterr().err
        assert "is damaged" in err and "restore it from a backup" in err and len(err.strip().splitlines()) == 1


def test_a_file_that_is_not_a_database_and_a_device_are_refused(tmp_path):
    text = tmp_path / "notes.db"
    text.write_text("hello " * 200)
    with pytest.raises(InputError, match="not an SQLite database"):
        SessionStore(text).list_sessions()
    with pytest.raises(InputError, match="not a regular file"):
        SessionStore("/dev/null").list_sessions()
