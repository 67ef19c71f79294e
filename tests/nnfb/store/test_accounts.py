"""Accounts in the library: local accounts (create, list, remove, change password, verify a login) and educators
an identity provider signed in; who may manage them."""

from __future__ import annotations

import sqlite3

import pytest

from nnfb import InputError
from nnfb.store import Actor, SessionStore

ADMIN = Actor("root", "admin")


def test_local_accounts_are_created_listed_verified_and_removed(db, fast_hashing):
    store = SessionStore(db)
    made = store.create_account("Alice", "a long password", display_name="  Alice  Smith ")
    assert (made.username, made.role, made.display_name, made.local) == ("alice", "educator", "Alice Smith", True)
    store.create_account("root", "another long one", role="admin", actor=None)
    with pytest.raises(InputError, match="already"):
        store.create_account("ALICE", "a long password")
    assert [(a.username, a.role) for a in store.list_accounts(actor=ADMIN)] == [
        ("alice", "educator"),
        ("root", "admin"),
    ]
    assert store.verify_login("alice", "a long password") == Actor("alice", "educator")
    assert store.verify_login("ALICE ", "a long password") == Actor("alice")
    assert store.verify_login("root", "another long one") == Actor("root", "admin")
    assert store.verify_login("alice", "a long passwore") is None
    assert store.verify_login("nobody", "a long password") is None
    assert store.verify_login("bad name!", "a long password") is None
    with sqlite3.connect(db) as conn:
        hashes = [r[0] for r in conn.execute("SELECT password_hash FROM educators")]
    assert all(h.startswith("scrypt$") and "long" not in h for h in hashes)
    store.set_password("alice", "a new long password", actor=Actor("alice"))  # educators change their own
    assert store.verify_login("alice", "a new long password") and not store.verify_login("alice", "a long password")
    with pytest.raises(InputError, match="Only an administrator"):
        store.set_password("root", "hijacked password", actor=Actor("alice"))
    assert store.remove_account("alice", actor=ADMIN).username == "alice"
    assert store.verify_login("alice", "a new long password") is None
    with pytest.raises(InputError, match="no account 'alice'"):
        store.remove_account("alice")


def test_an_identity_provider_login_is_recorded_once_with_its_role(db, fast_hashing):
    store = SessionStore(db)
    first = store.actor_for("J.Smith@centre.org", display_name="J. Smith")
    assert first == Actor("j.smith@centre.org", "educator")
    account = store.account("j.smith@centre.org")
    assert account is not None and not account.local and account.display_name == "J. Smith"
    with sqlite3.connect(db) as conn:
        conn.execute("UPDATE educators SET role = 'admin' WHERE username = 'j.smith@centre.org'")
    assert store.actor_for("j.smith@centre.org").is_admin  # the role recorded in the library
    assert store.verify_login("j.smith@centre.org", "any password at all") is None  # no local password
    assert len(store.list_accounts()) == 1
