"""Educators known to the library (the ``educators`` table): local accounts with a password (for a centre
without an identity provider; hashing in :mod:`nnfb.accounts`) and educators who signed in through one.

Only the local install (``actor=None``: the command line) and administrators create, list and remove accounts;
an educator may change their own password. Every change and every login attempt writes an audit row.
"""

from __future__ import annotations

import hashlib
import math
import secrets
import sqlite3
from collections.abc import Sequence
from datetime import datetime
from typing import Any

from nnfb.accounts import (
    LOGIN_WINDOW,
    MAX_FAILED_LOGINS,
    TOKEN_LIFETIME,
    LoginLocked,
    check_password,
    check_role,
    check_username,
    hash_password,
    read_token,
    sign_token,
    verify_password,
)
from nnfb.errors import InputError
from nnfb.store.access import Actor, require_admin, sees_all
from nnfb.store.base import StoreBase
from nnfb.store.records import Account
from nnfb.text import quote

MAX_DISPLAY_NAME = 200


def _account(row: Sequence[Any]) -> Account:
    return Account(username=row[0], display_name=row[1], role=row[2], created_at=row[3], local=row[4] is not None)


def _display(name: str | None) -> str | None:
    if name is None or not str(name).strip():
        return None
    text = " ".join(str(name).split())
    if len(text) > MAX_DISPLAY_NAME:
        raise InputError(f"A display name has at most {MAX_DISPLAY_NAME} characters; shorten it.")
    return text


_SELECT = "SELECT username, display_name, role, created_at, password_hash FROM educators"


def _find(conn: sqlite3.Connection, username: str) -> Account | None:
    row = conn.execute(f"{_SELECT} WHERE username = ?", (username,)).fetchone()
    return _account(row) if row else None


class AccountsPart(StoreBase):
    """Accounts and logins (see :class:`SessionStore`)."""

    def create_account(
        self,
        username: str,
        password: str,
        *,
        role: str = "educator",
        display_name: str | None = None,
        actor: Actor | None = None,
    ) -> Account:
        """A new local account with a salted scrypt hash of ``password``; refused if the username is taken."""
        require_admin(actor, "create accounts")
        name, role = check_username(username), check_role(role)
        hashed = hash_password(check_password(password))  # slow on purpose: outside the write lock
        with self._write() as conn:
            if _find(conn, name) is not None:
                raise InputError(
                    f"There is an account {quote(name)} already; choose another username, or change "
                    "its password with 'python -m nnfb accounts passwd'."
                )
            conn.execute(
                "INSERT INTO educators (username, display_name, role, password_hash, created_at) "
                "VALUES (?, ?, ?, ?, ?)",
                (name, _display(display_name), role, hashed, self._now()),
            )
            self._audit(conn, actor, "account_add", f"account:{name}", {"role": role, "local": True})
            return _find(conn, name)  # type: ignore[return-value]

    def list_accounts(self, *, actor: Actor | None = None) -> list[Account]:
        """Every educator known to the library, by username (no password hashes)."""
        require_admin(actor, "list accounts")
        with self._connect() as conn:
            return [_account(r) for r in conn.execute(f"{_SELECT} ORDER BY username")]

    def account(self, username: str, *, actor: Actor | None = None) -> Account | None:
        """The educator ``username``, or ``None`` (an educator may look up only themselves)."""
        name = check_username(username)
        if not sees_all(actor) and actor is not None and actor.username != name:
            require_admin(actor, "look up other accounts")
        with self._connect() as conn:
            return _find(conn, name)

    def remove_account(self, username: str, *, actor: Actor | None = None) -> Account:
        """Remove an educator's account. Their sessions stay, owned by their username (administrators see them)."""
        require_admin(actor, "remove accounts")
        name = check_username(username)
        with self._write() as conn:
            found = _find(conn, name)
            if found is None:
                raise InputError(f"There is no account {quote(name)}; 'python -m nnfb accounts list' shows them.")
            conn.execute("DELETE FROM educators WHERE username = ?", (name,))
            conn.execute("DELETE FROM login_tokens WHERE username = ?", (name,))
            self._audit(conn, actor, "account_remove", f"account:{name}", {"role": found.role})
            return found

    def set_role(self, username: str, role: str, *, actor: Actor | None = None) -> Account:
        """Give the account ``username`` the role ``role`` (``educator`` or ``admin``); only the local install and
        administrators may. Refused: an unknown account, and demoting the last administrator (nobody could manage
        accounts from the dashboard any more). Audited as ``account_role`` with the old and new role."""
        require_admin(actor, "change roles")
        name, role = check_username(username), check_role(role)
        with self._write() as conn:
            found = _find(conn, name)
            if found is None:
                raise InputError(f"There is no account {quote(name)}; 'python -m nnfb accounts list' shows them.")
            if found.role == "admin" and role != "admin":
                admins = conn.execute("SELECT COUNT(*) FROM educators WHERE role = 'admin'").fetchone()[0]
                if admins <= 1 and actor is not None:
                    raise InputError(
                        f"{quote(name)} is the last administrator; make another account an administrator first."
                    )
            if found.role != role:
                conn.execute("UPDATE educators SET role = ? WHERE username = ?", (role, name))
            self._audit(conn, actor, "account_role", f"account:{name}", {"from": found.role, "to": role})
            return _find(conn, name)  # type: ignore[return-value]

    def set_password(self, username: str, password: str, *, actor: Actor | None = None) -> None:
        """Give the account a new password (an administrator for anyone, an educator for themselves)."""
        name = check_username(username)
        if actor is not None and not actor.is_admin and actor.username != name:
            require_admin(actor, "change another educator's password")
        hashed = hash_password(check_password(password))
        with self._write() as conn:
            if _find(conn, name) is None:
                raise InputError(f"There is no account {quote(name)}; 'python -m nnfb accounts list' shows them.")
            conn.execute("UPDATE educators SET password_hash = ? WHERE username = ?", (hashed, name))
            conn.execute(  # a new password signs out every browser that kept the old sign-in
                "UPDATE login_tokens SET revoked_at = ? WHERE username = ? AND revoked_at IS NULL", (self._now(), name)
            )
            self._audit(conn, actor, "account_password", f"account:{name}", {})

    def verify_login(self, username: str, password: str, *, client: str | None = None) -> Actor | None:
        """The :class:`Actor` (with its recorded role) when ``password`` is the local account's; else ``None``.

        Unknown usernames take as long as wrong passwords; every attempt writes a ``login`` audit row.
        ``client`` names the browser session the attempt comes from (any text; recorded, never shown).
        After :data:`~nnfb.accounts.MAX_FAILED_LOGINS` failures for the username or from ``client`` within
        :data:`~nnfb.accounts.LOGIN_WINDOW` (counted since its last successful sign-in or new password), the
        attempt is refused with :class:`~nnfb.accounts.LoginLocked` without checking the password, and recorded
        as a ``login`` row with ``locked: true`` (such rows do not count as failures).
        """
        try:
            name = check_username(username)
        except InputError:
            verify_password(password, None)
            return None
        client = None if client is None else str(client)[:200]
        with self._connect() as conn:
            wait = self._locked_for(conn, f"account:{name}", client)
            row = (
                conn.execute("SELECT role, password_hash FROM educators WHERE username = ?", (name,)).fetchone()
                if wait is None
                else None
            )
        detail: dict[str, Any] = {"ok": False, "method": "password"}
        if client is not None:
            detail["client"] = client
        if wait is not None:
            with self._write() as conn:
                self._audit(conn, None, "login", f"account:{name}", {**detail, "locked": True}, educator=name)
            minutes = max(1, math.ceil(wait / 60))
            raise LoginLocked(
                f"Too many wrong passwords ({MAX_FAILED_LOGINS} within {_minutes(LOGIN_WINDOW.total_seconds())}); "
                f"signing in is paused for {minutes} minute{'s' if minutes != 1 else ''}. Try again then, or ask "
                "an administrator to set a new password ('python -m nnfb accounts passwd').",
                wait,
            )
        ok = verify_password(password, row[1] if row else None)
        with self._write() as conn:
            self._audit(conn, None, "login", f"account:{name}", {**detail, "ok": ok}, educator=name)
        return Actor(name, row[0]) if ok and row else None

    def _locked_for(self, conn: sqlite3.Connection, obj: str, client: str | None) -> float | None:
        """Seconds until ``obj`` (``account:NAME``) or ``client`` may try again, or ``None`` if it may now."""
        now = self._time()
        since = (now - LOGIN_WINDOW).isoformat(timespec="milliseconds")
        waits = []
        for column, value in (("object", obj), ("json_extract(detail_json, '$.client')", client)):
            if value is None:
                continue
            reset = conn.execute(
                f"SELECT COALESCE(MAX(id), 0) FROM audit WHERE {column} = ? AND ("
                "(action = 'login' AND json_extract(detail_json, '$.ok') = 1) OR action = 'account_password')",
                (value,),
            ).fetchone()[0]
            failures = conn.execute(
                f"SELECT at FROM audit WHERE {column} = ? AND action = 'login' AND id > ? AND at >= ? "
                "AND json_extract(detail_json, '$.ok') = 0 AND json_extract(detail_json, '$.locked') IS NULL "
                "ORDER BY id DESC LIMIT ?",
                (value, reset, since, MAX_FAILED_LOGINS),
            ).fetchall()
            if len(failures) >= MAX_FAILED_LOGINS:
                oldest = datetime.fromisoformat(failures[-1][0])
                waits.append(max(1.0, (oldest + LOGIN_WINDOW - now).total_seconds()))
        return max(waits) if waits else None

    # -- sign-in tokens (a dashboard sign-in that survives a reload) -------------------------------------------

    def issue_login_token(self, actor: Actor) -> str:
        """A signed token that signs ``actor`` (just verified by :meth:`verify_login`) in again until it expires
        (:data:`~nnfb.accounts.TOKEN_LIFETIME`) or is revoked; audited as ``login_token``."""
        from nnfb.integrity import installation_key

        key = installation_key(create=True)
        assert key is not None
        token_id = secrets.token_hex(16)
        expires = self._time() + TOKEN_LIFETIME
        token = sign_token(token_id, int(expires.timestamp()), key)
        with self._write() as conn:
            if _find(conn, actor.username) is None:
                raise InputError(f"There is no account {quote(actor.username)}; it cannot be signed in.")
            conn.execute(
                "INSERT INTO login_tokens (id_sha256, username, created_at, expires_at) VALUES (?, ?, ?, ?)",
                (_digest(token_id), actor.username, self._now(), expires.isoformat(timespec="milliseconds")),
            )
            self._audit(conn, actor, "login_token", f"account:{actor.username}", {"issued": True})
        return token

    def actor_for_token(self, token: object) -> Actor | None:
        """The :class:`Actor` (with the role recorded now) a token from :meth:`issue_login_token` signs in, or
        ``None``: a token not signed with this installation's key, expired, revoked, unknown, or whose account is
        gone. Nothing is written (a reload is not a sign-in)."""
        from nnfb.integrity import installation_key

        key = installation_key()
        read = None if key is None else read_token(token, key)
        if read is None:
            return None
        token_id, expires = read
        if expires <= self._time().timestamp():
            return None
        with self._connect() as conn:
            row = conn.execute(
                "SELECT e.username, e.role FROM login_tokens t JOIN educators e ON e.username = t.username "
                "WHERE t.id_sha256 = ? AND t.revoked_at IS NULL AND t.expires_at > ?",
                (_digest(token_id), self._now()),
            ).fetchone()
        return Actor(row[0], row[1]) if row else None

    def revoke_login_token(self, token: object) -> bool:
        """Revoke a token (sign-out): it never signs anyone in again. Whether it was a live token of this library."""
        from nnfb.integrity import installation_key

        key = installation_key()
        read = None if key is None else read_token(token, key)
        if read is None:
            return False
        with self._write() as conn:
            row = conn.execute(
                "SELECT username FROM login_tokens WHERE id_sha256 = ? AND revoked_at IS NULL", (_digest(read[0]),)
            ).fetchone()
            if row is None:
                return False
            conn.execute("UPDATE login_tokens SET revoked_at = ? WHERE id_sha256 = ?", (self._now(), _digest(read[0])))
            self._audit(conn, None, "login_token", f"account:{row[0]}", {"revoked": True}, educator=row[0])
        return True

    def actor_for(self, username: str, *, display_name: str | None = None) -> Actor:
        """The :class:`Actor` of someone an identity provider signed in (e.g. Streamlit's ``st.login``): the role
        recorded for them, or ``educator`` for someone new, who is then recorded (without a password)."""
        name = check_username(username)
        with self._write() as conn:
            found = _find(conn, name)
            if found is None:
                conn.execute(
                    "INSERT INTO educators (username, display_name, role, password_hash, created_at) "
                    "VALUES (?, ?, 'educator', NULL, ?)",
                    (name, _display(display_name), self._now()),
                )
                self._audit(
                    conn, None, "account_add", f"account:{name}", {"role": "educator", "local": False}, educator=name
                )
            self._audit(
                conn, None, "login", f"account:{name}", {"ok": True, "method": "identity provider"}, educator=name
            )
            return Actor(name, found.role if found else "educator")


def _digest(token_id: str) -> str:
    return hashlib.sha256(token_id.encode("ascii")).hexdigest()


def _minutes(seconds: float) -> str:
    return f"{round(seconds / 60)} minutes"
