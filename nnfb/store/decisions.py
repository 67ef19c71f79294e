"""Educator decisions on suggestions: accept, reject or edit the suggestion for one stroke, with a note.

Every decision is a new row (history is kept); the current decision of a stroke is its latest. An ``edit``
stores the educator's own change — (feature, from, to) in original units — and is marked as the educator's
advice, not a method's (:attr:`Decision.suggested_by` is ``"educator"``). :func:`decisions_csv` and
``[d.to_dict() for d in ...]`` are the CSV and JSON forms for reports and exports.
"""

from __future__ import annotations

import json
import math
import numbers
import re
import sqlite3
from collections.abc import Iterable, Mapping, Sequence
from typing import Any

import pandas as pd

from nnfb.errors import InputError
from nnfb.export import frame_to_csv
from nnfb.store.access import Actor, who
from nnfb.store.base import StoreBase
from nnfb.store.connection import inserted_id, named_rows
from nnfb.store.records import Decision, EditedChange, StoredSession
from nnfb.text import names_text, quote

ACTIONS = ("accept", "reject", "edit")
MAX_NOTE = 4000
_METHOD = re.compile(r"[a-z][a-z0-9_-]{0,31}")
_COLUMNS = (
    "d.id AS id, d.session_id AS session_id, d.position AS position, st.stroke AS stroke, d.method AS method, "
    "d.action AS action, d.changes_json AS changes, d.note AS note, d.educator AS educator, d.created_at AS created_at"
)


def _change(value: Any, session: StoredSession) -> EditedChange:
    """One edited change from an :class:`EditedChange`, a ``Change`` (nnfb.results), a dict with feature/from/to,
    or a (feature, from, to) tuple; checked against the session's features."""
    feature: Any
    old: Any
    new: Any
    if isinstance(value, EditedChange):
        feature, old, new = value.feature, value.from_value, value.to_value
    elif hasattr(value, "feature") and hasattr(value, "from_value") and hasattr(value, "to_value"):
        feature, old, new = value.feature, value.from_value, value.to_value
    elif isinstance(value, Mapping):
        feature, old, new = value.get("feature"), value.get("from"), value.get("to")
    elif isinstance(value, Sequence) and not isinstance(value, str) and len(value) == 3:
        feature, old, new = value
    else:
        raise InputError(
            f"Change {quote(value)} is not (feature, from, to); give e.g. "
            "{'feature': 'drill_force', 'from': 0.22, 'to': 0.48}."
        )
    if feature not in session.feature_names:
        raise InputError(
            f"Feature {quote(feature)} is not one of the session's features "
            f"{names_text(session.feature_names)}; give one of them."
        )
    try:
        numbers = float(old), float(new)
    except (TypeError, ValueError):
        raise InputError(
            f"The change of {quote(feature)} needs numbers for from and to; got {quote(old)} and {quote(new)}."
        ) from None
    if not all(math.isfinite(x) for x in numbers):
        raise InputError(f"The change of {quote(feature)} needs finite numbers; got {quote(old)} to {quote(new)}.")
    return EditedChange(str(feature), *numbers)


def _decision(row: dict[str, Any]) -> Decision:
    edited = json.loads(row["changes"] or "[]")
    changes = tuple(EditedChange(c["feature"], float(c["from"]), float(c["to"])) for c in edited)
    return Decision(**{**row, "changes": changes})


def select_decisions(conn: sqlite3.Connection, session_id: int, history: bool) -> list[Decision]:
    latest = (
        ""
        if history
        else (
            "AND d.id = (SELECT MAX(x.id) FROM decisions x WHERE x.session_id = d.session_id "
            "AND x.position = d.position)"
        )
    )
    order = "d.id" if history else "d.position"
    rows = named_rows(
        conn,
        f"SELECT {_COLUMNS} FROM decisions d LEFT JOIN strokes st ON st.session_id = d.session_id "
        f"AND st.position = d.position WHERE d.session_id = ? {latest} ORDER BY {order}",
        (session_id,),
    )
    return [_decision(r) for r in rows]


def decisions_csv(decisions: Iterable[Decision]) -> str:
    """CSV of decisions for a spreadsheet (text cells made formula-safe): one row per decision, the edited
    changes as "feature: from -> to" joined by "; "."""
    rows = [
        {**d.to_dict(), "changes": "; ".join(f"{c.feature}: {c.from_value!r} -> {c.to_value!r}" for c in d.changes)}
        for d in decisions
    ]
    columns = [
        "id",
        "session_id",
        "position",
        "stroke",
        "action",
        "suggested_by",
        "method",
        "changes",
        "note",
        "educator",
        "created_at",
    ]
    return frame_to_csv(pd.DataFrame(rows, columns=columns))


class DecisionsPart(StoreBase):
    """Recording and listing decisions (see :class:`SessionStore`)."""

    def record_decision(
        self,
        session_id: int,
        position: int,
        action: str,
        *,
        method: str | None = None,
        changes: Sequence[Any] | None = None,
        note: str | None = None,
        actor: Actor | None = None,
    ) -> Decision:
        """Record the educator's decision on the suggestion for stroke ``position`` (0-based row) of a session.

        ``action``: ``accept`` or ``reject`` the suggestion of ``method`` (required), or ``edit`` it: ``changes``
        (one or more (feature, from, to), original units) is then the educator's own advice, and ``method`` (if
        given) the method whose suggestion was edited. ``note``: optional text (up to 4,000 characters). Stored
        with the educator and the time, with a ``decision`` audit row, in one transaction.
        """
        if action not in ACTIONS:
            raise InputError(f"Decision {quote(action)} is not one of {names_text(ACTIONS, last='or')}.")
        if method is not None and not _METHOD.fullmatch(str(method)):
            raise InputError(f"Method {quote(method)} is not a method name such as 'nnfb' or 'sv'.")
        if method is None and action != "edit":
            raise InputError(f"Say which method's suggestion to {action} (method='nnfb', for instance).")
        if note is not None and (not isinstance(note, str) or len(note) > MAX_NOTE or "\x00" in note):
            raise InputError(f"A note is text of at most {MAX_NOTE:,} characters (no NUL); shorten it.")
        note = note.strip() if note and note.strip() else None
        if isinstance(position, bool) or not isinstance(position, numbers.Real) or not float(position).is_integer():
            raise InputError(f"Stroke position {quote(position)} is not a whole number.")
        position = int(position)
        with self._write() as conn:
            info = self._session(conn, session_id, actor)
            if not 0 <= position < info.n_strokes:
                raise InputError(
                    f"Session {info.id} has strokes 0 to {info.n_strokes - 1}; position {position} is not one of them."
                )
            edited: list[EditedChange] = []
            if action == "edit":
                edited = [_change(c, info) for c in (changes or [])]
                if not edited:
                    raise InputError("An edit needs the educator's change: at least one (feature, from, to).")
                if len({c.feature for c in edited}) != len(edited):
                    raise InputError("An edit changes each feature at most once; give one change per feature.")
            elif changes:
                raise InputError(f"Only an edit carries changes; to {action} a suggestion give no changes.")
            cursor = conn.execute(
                "INSERT INTO decisions (session_id, position, method, action, changes_json, note, educator, "
                "created_at) VALUES (?, ?, ?, ?, ?, ?, ?, ?)",
                (
                    info.id,
                    position,
                    method,
                    action,
                    json.dumps([c.to_dict() for c in edited]) if edited else None,
                    note,
                    who(actor),
                    self._now(),
                ),
            )
            decision_id = inserted_id(cursor)
            self._audit(
                conn,
                actor,
                "decision",
                f"session:{info.id}",
                {"decision": decision_id, "position": position, "action": action, "method": method},
            )
            return next(d for d in select_decisions(conn, info.id, history=True) if d.id == decision_id)

    def decisions(self, session_id: int, *, history: bool = False, actor: Actor | None = None) -> list[Decision]:
        """The session's current decisions (the latest per stroke, by position), or with ``history=True`` every
        decision ever recorded, oldest first."""
        with self._connect() as conn:
            info = self._session(conn, session_id, actor)
            return select_decisions(conn, info.id, history)
