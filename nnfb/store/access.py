"""Who is acting on the library, and what they may see.

Every :class:`~nnfb.store.SessionStore` method that reads or changes sessions, models, tables, decisions or the
audit takes ``actor``:

* ``None`` — the single-user install without login (the command line, a dashboard on this machine only): it
  sees and may do everything, as before schema version 3. What it imports has the owner ``NULL`` ("local").
* ``Actor(username, "educator")`` — sees, opens, exports, deletes and decides only on the sessions it owns
  (imported with it as the actor); models and training tables it stored; its own audit rows.
* ``Actor(username, "admin")`` — sees everything, including the local (owner ``NULL``) sessions imported before
  v3 or without an educator, manages accounts and may purge or erase on demand.

A session, model or table the actor may not see is reported exactly like one that does not exist, so nothing
tells one educator what another has stored.
"""

from __future__ import annotations

import sqlite3
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

from nnfb.accounts import check_role, check_username
from nnfb.errors import InputError
from nnfb.store.connection import first_column, named_rows


class AccessDenied(InputError):
    """The actor may not do this at all (an administrator's operation); a session, model or table the actor may
    not see is reported as missing instead, never with this error."""


@dataclass(frozen=True)
class Actor:
    """The acting educator: a username (stored in lower case) and a role, ``educator`` or ``admin``.

    The store trusts it: the caller (the dashboard after its login, the CLI's ``--educator``) has authenticated
    the person. :meth:`SessionStore.verify_login` and :meth:`SessionStore.actor_for` build one with the role
    recorded in the library.
    """

    username: str
    role: str = "educator"

    def __post_init__(self) -> None:
        object.__setattr__(self, "username", check_username(self.username))
        check_role(self.role)

    @property
    def is_admin(self) -> bool:
        return self.role == "admin"


def sees_all(actor: Actor | None) -> bool:
    """The local install and administrators see every owner's data."""
    return actor is None or actor.is_admin


def owner_of(actor: Actor | None) -> str | None:
    """The owner recorded for what ``actor`` stores: its username, or ``None`` (local) for the local install."""
    return None if actor is None else actor.username


def who(actor: Actor | None) -> str | None:
    """The educator recorded in audit rows and decisions (``None`` = the local install)."""
    return None if actor is None else actor.username


def session_filter(actor: Actor | None, alias: str = "s") -> tuple[str, list[Any]]:
    """SQL condition (and its parameters) on the sessions table ``alias`` that keeps what ``actor`` may see."""
    if sees_all(actor):
        return "1 = 1", []
    assert actor is not None
    return f"{alias}.owner = ?", [actor.username]


def visible_sessions_column(
    conn: sqlite3.Connection, actor: Actor | None, select: str, condition: str, params: Sequence[Any] = ()
) -> list[Any]:
    """The first column of every row of ``select WHERE condition`` (``condition``'s ``?`` bound to ``params``)
    among the sessions ``s`` that ``actor`` may see (:func:`session_filter`): the ids or codes a query lists."""
    where, access = session_filter(actor)
    return first_column(conn, f"{select} WHERE {condition} AND {where}", [*params, *access])


# A stored model and a stored training table: (the table, its alias in queries, its key column).
_OWNED = {"model": ("models", "m", "hash"), "table": ("training_tables", "t", "table_key")}


def owned_filter(actor: Actor | None, alias: str, kind: str) -> tuple[str, list[Any]]:
    """SQL condition on a ``models`` or ``training_tables`` row ``alias``: owned by the actor, or stored by it
    (the same content stored by two educators is kept once, owned by the first; the second one's ``store_*``
    audit row is its record of having stored it, so it may use it without learning that the other did)."""
    if sees_all(actor):
        return "1 = 1", []
    assert actor is not None
    key = _OWNED[kind][2]
    action = "store_model" if kind == "model" else "store_table"
    return (
        f"({alias}.owner = ? OR EXISTS (SELECT 1 FROM audit a WHERE a.action = '{action}' AND "
        f"a.object = '{kind}:' || {alias}.{key} AND a.educator = ?))",
        [actor.username, actor.username],
    )


def as_seen_by(
    conn: sqlite3.Connection, actor: Actor | None, kind: str, key: str, owner: str | None, created_at: str | None
) -> tuple[str | None, str | None]:
    """(owner, stored at) of a model or table row as ``actor`` may see it: the truth for the local install,
    administrators and the owner; for an educator who stored the same content after its owner, itself and the
    time it stored it (so nothing says that, or when, someone else did)."""
    if sees_all(actor) or owner == owner_of(actor):
        return owner, created_at
    assert actor is not None
    action = "store_model" if kind == "model" else "store_table"
    row = conn.execute(
        "SELECT MIN(at) FROM audit WHERE action = ? AND object = ? AND educator = ?",
        (action, f"{kind}:{key}", actor.username),
    ).fetchone()
    return actor.username, row[0] if row else None


def select_owned(
    conn: sqlite3.Connection, actor: Actor | None, kind: str, columns: str, where: str, params: Sequence[Any]
) -> list[dict[str, Any]]:
    """The stored models (``kind`` ``"model"``, queried as ``models m``) or training tables (``"table"``, as
    ``training_tables t``) ``actor`` may use that match ``where`` (SQL starting with AND), newest first: the rows
    of ``columns`` by name (:func:`named_rows`; they name the key, ``owner`` and ``created_at``), with the owner
    and the time ``actor`` may see (:func:`as_seen_by`)."""
    table, alias, key = _OWNED[kind]
    access, access_params = owned_filter(actor, alias, kind)
    rows = named_rows(
        conn,
        f"SELECT {columns} FROM {table} {alias} WHERE {access} {where} ORDER BY {alias}.created_at DESC, {alias}.{key}",
        [*access_params, *params],
    )
    for row in rows:
        owner, created_at = as_seen_by(conn, actor, kind, row[key], row["owner"], row["created_at"])
        row.update(owner=owner, created_at=created_at or "")
    return rows


def require_admin(actor: Actor | None, what: str) -> None:
    """:class:`InputError` unless ``actor`` is the local install or an administrator."""
    if not sees_all(actor):
        raise AccessDenied(f"Only an administrator may {what}; ask one, or sign in with an admin account.")
