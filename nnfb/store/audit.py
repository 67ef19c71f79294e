"""The audit: one row per change — who (``educator``; ``NULL`` = the local install), when (``at``, UTC), what
(``action``), on which object, with details as JSON — written in the same transaction as the change itself.

Actions: ``import``, ``delete``, ``restore``, ``purge``, ``decision``, ``store_model``, ``store_table``,
``account_add``, ``account_remove``, ``account_password``, ``account_role``, ``login``, ``login_token`` (issued at sign-in, revoked at sign-out) (``detail.ok`` says whether it succeeded)
and ``erase_trainee``. Objects: ``session:ID``, ``sessions:ID,ID``, ``model:HASH``, ``table:KEY``,
``account:USERNAME``, ``trainee``. Details hold ids, counts and names, never strokes or notes.
"""

from __future__ import annotations

import json
import re
import sqlite3
from collections.abc import Sequence
from typing import Any

from nnfb.errors import InputError
from nnfb.store.access import Actor, sees_all
from nnfb.store.base import StoreBase
from nnfb.store.records import AuditEntry

ERASED = "[erased]"
MAX_AUDIT_ROWS = 100_000


def _scrub(value: Any, pattern: re.Pattern[str]) -> Any:
    if isinstance(value, str):
        return ERASED if pattern.search(value) else value
    if isinstance(value, list):
        return [_scrub(v, pattern) for v in value]
    if isinstance(value, dict):
        return {k: _scrub(v, pattern) for k, v in value.items()}
    return value


def trainee_pattern(code: str) -> re.Pattern[str]:
    """Trainee ``code`` as a whole word, any case: "N13" in "N13-S1", not in "N130"."""
    return re.compile(rf"(?<![0-9A-Za-z]){re.escape(code)}(?![0-9A-Za-z])", re.IGNORECASE)


def redact_audit(conn: sqlite3.Connection, code: str, session_ids: Sequence[int]) -> None:
    """Remove trainee ``code`` from every audit row: any text naming it (:func:`trainee_pattern`) becomes
    ``[erased]``, and so does the source file name of an import of one of ``session_ids``."""
    pattern = trainee_pattern(code)
    erased = set(session_ids)
    rows = conn.execute(
        "SELECT id, action, detail_json FROM audit WHERE instr(lower(detail_json), lower(?)) > 0 OR action = 'import'",
        (code,),
    ).fetchall()
    for row_id, action, text in rows:
        detail = json.loads(text or "{}")
        scrubbed = _scrub(detail, pattern)
        if action == "import" and erased & set(detail.get("created", []) + detail.get("existing", [])):
            scrubbed["source"] = ERASED
        if scrubbed != detail:
            conn.execute(
                "UPDATE audit SET detail_json = ? WHERE id = ?", (json.dumps(scrubbed, sort_keys=True), row_id)
            )


class AuditPart(StoreBase):
    """Reading the audit (see :class:`SessionStore`)."""

    def audit_log(
        self, *, actor: Actor | None = None, action: str | None = None, limit: int | None = 1000
    ) -> list[AuditEntry]:
        """Audit rows, newest first: every row for the local install and administrators, an educator's own
        rows for an educator. ``action`` keeps one kind; ``limit`` the newest rows (``None``: up to 100,000)."""
        if limit is not None and (
            isinstance(limit, bool) or not isinstance(limit, int) or not 0 < limit <= MAX_AUDIT_ROWS
        ):
            raise InputError(f"limit={limit!r} is not a whole number from 1 to {MAX_AUDIT_ROWS}.")
        clauses: list[str] = []
        params: list[Any] = []
        if not sees_all(actor):
            assert actor is not None
            clauses.append("educator = ?")
            params.append(actor.username)
        if action is not None:
            clauses.append("action = ?")
            params.append(str(action))
        where = ("WHERE " + " AND ".join(clauses)) if clauses else ""
        with self._connect() as conn:
            rows = conn.execute(
                f"SELECT id, at, educator, action, object, detail_json FROM audit {where} ORDER BY id DESC LIMIT ?",
                [*params, limit or MAX_AUDIT_ROWS],
            ).fetchall()
        return [
            AuditEntry(id=r[0], at=r[1], educator=r[2], action=r[3], object=r[4], detail=json.loads(r[5] or "{}"))
            for r in rows
        ]
