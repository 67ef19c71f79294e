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


class Clock:
    """A clock tests move forward by hand."""

    def __init__(self) -> None:
        from datetime import UTC, datetime

        self.now = datetime(2026, 3, 1, 9, 0, tzinfo=UTC)

    def __call__(self):
        return self.now

    def advance(self, **kwargs) -> None:
        from datetime import timedelta

        self.now += timedelta(**kwargs)


def test_five_wrong_passwords_lock_the_username_for_fifteen_minutes(db, fast_hashing):
    from nnfb.accounts import LOGIN_WINDOW, MAX_FAILED_LOGINS, LoginLocked

    clock = Clock()
    store = SessionStore(db, clock=clock)
    store.create_account("alice", "a long password")
    store.create_account("bob", "bobs long password")
    for _ in range(MAX_FAILED_LOGINS):
        clock.advance(seconds=30)
        assert store.verify_login("alice", "not it at all") is None
    with pytest.raises(
        LoginLocked, match=r"Too many wrong passwords \(5 within 15 minutes\); signing in is paused for 13"
    ):
        store.verify_login("alice", "a long password")  # even the right password: not checked while locked
    assert store.verify_login("bob", "bobs long password") == Actor("bob")  # another username is not locked
    rows = [e for e in store.audit_log(action="login") if e.object == "account:alice"]
    assert [e.detail.get("locked", False) for e in reversed(rows)] == [False] * MAX_FAILED_LOGINS + [True]
    clock.advance(minutes=12)
    with pytest.raises(LoginLocked, match="paused for 1 minute"):
        store.verify_login("alice", "a long password")  # refused attempts do not extend the pause
    clock.advance(seconds=LOGIN_WINDOW.total_seconds() - 12 * 60 - MAX_FAILED_LOGINS * 30 + 31)
    assert store.verify_login("alice", "a long password") == Actor("alice")  # the oldest failure left the window


def test_a_success_or_a_new_password_starts_the_count_again(db, fast_hashing):
    from nnfb.accounts import LoginLocked

    clock = Clock()
    store = SessionStore(db, clock=clock)
    store.create_account("alice", "a long password")
    for _ in range(4):
        assert store.verify_login("alice", "wrong one") is None
    assert store.verify_login("alice", "a long password") == Actor("alice")
    for _ in range(4):
        assert store.verify_login("alice", "wrong one") is None
    assert store.verify_login("alice", "a long password") == Actor("alice")  # 4 since the success: not locked
    for _ in range(5):
        assert store.verify_login("alice", "wrong one") is None
    with pytest.raises(LoginLocked):
        store.verify_login("alice", "a long password")
    store.set_password("alice", "a new long password", actor=ADMIN)  # the administrator's way out
    assert store.verify_login("alice", "a new long password") == Actor("alice")


def test_one_browser_session_is_limited_across_usernames(db, fast_hashing):
    from nnfb.accounts import LoginLocked

    store = SessionStore(db, clock=Clock())
    for name in ("alice", "bob", "carol", "dave", "erin", "frank"):
        store.create_account(name, "a long password")
    for name in ("alice", "bob", "carol", "dave", "erin"):
        assert store.verify_login(name, "guess", client="browser-1") is None
    with pytest.raises(LoginLocked):
        store.verify_login("frank", "a long password", client="browser-1")
    assert store.verify_login("frank", "a long password", client="browser-2") == Actor("frank")


def test_sign_in_tokens_expire_are_revoked_and_die_with_a_new_password(db, fast_hashing):
    from nnfb.accounts import TOKEN_LIFETIME

    clock = Clock()
    store = SessionStore(db, clock=clock)
    store.create_account("alice", "a long password")
    alice = store.verify_login("alice", "a long password")
    token = store.issue_login_token(alice)
    assert store.actor_for_token(token) == Actor("alice")
    store.set_role("alice", "admin")
    assert store.actor_for_token(token) == Actor("alice", "admin")  # the role recorded now
    with sqlite3.connect(db) as conn:
        stored = conn.execute("SELECT id_sha256, username FROM login_tokens").fetchall()
    assert stored[0][1] == "alice" and token.split(".")[0] not in repr(stored)  # only a hash of the id is kept
    clock.advance(seconds=TOKEN_LIFETIME.total_seconds() + 1)
    assert store.actor_for_token(token) is None  # expired
    clock.advance(seconds=-TOKEN_LIFETIME.total_seconds())
    assert store.revoke_login_token(token) and store.actor_for_token(token) is None  # signed out
    assert not store.revoke_login_token(token)
    second = store.issue_login_token(Actor("alice", "admin"))
    store.set_password("alice", "a new long password")
    assert store.actor_for_token(second) is None  # a new password signs every browser out
    third = store.issue_login_token(Actor("alice", "admin"))
    store.remove_account("alice")
    assert store.actor_for_token(third) is None
    actions = [e.detail for e in store.audit_log(action="login_token")]
    assert {"issued": True} in actions and {"revoked": True} in actions
