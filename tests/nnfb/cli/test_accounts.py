"""``python -m nnfb accounts``: add, list, remove and passwd local accounts; passwords only from a prompt or
standard input, never from the command line."""

from __future__ import annotations

import io
import json
import sys

import pytest

import nnfb.accounts
import nnfb.errors
import nnfb.store
from nnfb.cli import main
from nnfb.store import Actor, SessionStore


@pytest.fixture(autouse=True)
def fast(fast_hashing):
    """Every test here hashes passwords cheaply."""


@pytest.fixture
def db(tmp_path):
    return tmp_path / "library" / "sessions.db"


def stdin(monkeypatch, text: str) -> None:
    monkeypatch.setattr(sys, "stdin", io.StringIO(text))


def test_add_list_passwd_remove(db, monkeypatch, capsys):
    stdin(monkeypatch, "correct horse battery\n")
    assert main(["accounts", "add", "Alice", "--db", str(db)]) == 0
    stdin(monkeypatch, "another long password\r\n")
    assert main(["accounts", "add", "root", "--role", "admin", "--display-name", "Centre admin", "--db", str(db)]) == 0
    assert "Added admin root" in capsys.readouterr().out
    store = SessionStore(db)
    assert store.verify_login("alice", "correct horse battery") == Actor("alice")
    assert store.verify_login("root", "another long password") == Actor("root", "admin")
    assert main(["accounts", "list", "--format", "json", "--db", str(db)]) == 0
    listed = json.loads(capsys.readouterr().out)
    assert [(a["username"], a["role"], a["local"]) for a in listed] == [
        ("alice", "educator", True),
        ("root", "admin", True),
    ]
    assert "hash" not in str(listed) and "scrypt" not in str(listed)
    assert main(["accounts", "list", "--db", str(db)]) == 0
    assert capsys.readouterr().out.split()[:5] == ["username", "role", "sign-in", "display", "name"]
    stdin(monkeypatch, "a brand new password\n")
    assert main(["accounts", "passwd", "alice", "--db", str(db)]) == 0
    assert store.verify_login("alice", "a brand new password") and not store.verify_login(
        "alice", "correct horse battery"
    )
    assert main(["accounts", "remove", "alice", "--db", str(db)]) == 2
    assert "--yes" in capsys.readouterr().err
    assert main(["accounts", "remove", "alice", "--yes", "--db", str(db)]) == 0
    assert [a.username for a in store.list_accounts()] == ["root"]


def test_a_password_is_never_taken_from_the_command_line(db, monkeypatch, capsys):
    stdin(monkeypatch, "")
    for argv in (
        ["accounts", "add", "bob", "--password", "hunter22hunter22"],
        ["accounts", "add", "bob", "hunter22hunter22"],
    ):
        assert main([*argv, "--db", str(db)]) == 2
        err = capsys.readouterr().err
        assert "unrecognized arguments" in err
    assert main(["accounts", "add", "bob", "--db", str(db)]) == 2  # empty standard input: nothing to read
    assert "No password on standard input" in capsys.readouterr().err
    assert SessionStore(db).list_accounts() == []


def test_the_prompt_asks_twice_at_a_terminal(db, monkeypatch, capsys):
    class Tty(io.StringIO):
        def isatty(self) -> bool:
            return True

    monkeypatch.setattr(sys, "stdin", Tty())
    answers = iter(["first long password", "second long password"])
    monkeypatch.setattr("getpass.getpass", lambda prompt="": next(answers))
    assert main(["accounts", "add", "carol", "--db", str(db)]) == 2
    assert "differ" in capsys.readouterr().err and SessionStore(db).list_accounts() == []
    answers = iter(["same long password", "same long password"])
    assert main(["accounts", "add", "carol", "--db", str(db)]) == 0
    assert SessionStore(db).verify_login("carol", "same long password") == Actor("carol")


@pytest.mark.parametrize(
    "argv, stdin_text, match",
    [
        (["accounts"], "", "needs an action"),
        (["accounts", "add", "bad name"], "long enough pw\n", "Username"),
        (["accounts", "add", "dave"], "short\n", "8 to 1024"),
        (["accounts", "add", "dave", "--role", "owner"], "long enough pw\n", "invalid choice"),
        (["accounts", "passwd", "nobody"], "long enough pw\n", "no account 'nobody'"),
        (["accounts", "remove", "nobody", "--yes"], "", "no account 'nobody'"),
    ],
)
def test_bad_input_exits_2_with_one_line(db, monkeypatch, capsys, argv, stdin_text, match):
    stdin(monkeypatch, stdin_text)
    assert main([*argv, "--db", str(db)]) == 2
    err = capsys.readouterr().err
    assert match in err and len(err.strip().splitlines()) == 1


def test_an_existing_name_is_refused_before_the_password_is_read(db, monkeypatch, capsys):
    stdin(monkeypatch, "long enough pw\n")
    assert main(["accounts", "add", "erin", "--db", str(db)]) == 0
    stdin(monkeypatch, "")  # nothing to read: the refusal must come first
    assert main(["accounts", "add", "ERIN", "--db", str(db)]) == 2
    assert "already" in capsys.readouterr().err


def test_role_promotes_and_demotes_an_account_and_is_audited(db, monkeypatch, capsys):
    stdin(monkeypatch, "correct horse battery\n")
    assert main(["accounts", "add", "alice", "--db", str(db)]) == 0
    capsys.readouterr()
    assert main(["accounts", "role", "Alice", "admin", "--db", str(db)]) == 0
    assert capsys.readouterr().out == "alice is now an administrator (was an educator).\n"
    store = SessionStore(db)
    assert store.account("alice").role == "admin"
    assert store.verify_login("alice", "correct horse battery") == Actor("alice", "admin")
    assert main(["accounts", "role", "alice", "admin", "--db", str(db)]) == 0
    assert "already an administrator; nothing changed" in capsys.readouterr().out
    assert main(["accounts", "role", "alice", "educator", "--db", str(db)]) == 0
    assert store.account("alice").role == "educator"
    entries = store.audit_log(action="account_role")
    assert [(e.object, e.detail) for e in reversed(entries)] == [
        ("account:alice", {"from": "educator", "to": "admin"}),
        ("account:alice", {"from": "admin", "to": "admin"}),
        ("account:alice", {"from": "admin", "to": "educator"}),
    ]
    assert all(e.educator is None for e in entries)  # the command line: the local install


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (["accounts", "role", "nobody", "admin"], "There is no account 'nobody'"),
        (["accounts", "role", "alice", "root"], "invalid choice"),
        (["accounts", "role", "alice"], "ROLE"),
        (["accounts", "role", "bad name!", "admin"], "is not valid"),
    ],
)
def test_role_refuses_bad_input_with_one_line_and_exit_2(db, monkeypatch, capsys, argv, message):
    stdin(monkeypatch, "correct horse battery\n")
    assert main(["accounts", "add", "alice", "--db", str(db)]) == 0
    capsys.readouterr()
    assert main([*argv, "--db", str(db)]) == 2
    out, err = capsys.readouterr()
    assert out == "" and err.count("\n") == 1 and message in err
    assert SessionStore(db).account("alice").role == "educator"


def test_the_last_administrator_cannot_demote_themselves_from_the_dashboard(db):
    store = SessionStore(db)
    store.create_account("root", "correct horse battery", role="admin")
    store.create_account("alice", "correct horse battery")
    with pytest.raises(nnfb.errors.InputError, match="last administrator"):
        store.set_role("root", "educator", actor=Actor("root", "admin"))
    with pytest.raises(nnfb.store.AccessDenied):
        store.set_role("alice", "admin", actor=Actor("alice"))
    store.set_role("alice", "admin", actor=Actor("root", "admin"))
    assert store.set_role("root", "educator", actor=Actor("alice", "admin")).role == "educator"
