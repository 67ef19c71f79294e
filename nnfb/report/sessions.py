"""Which sessions a stroke table holds, and picking one of them (or all of one trainee's) for a report.

A report is about one session: one (participant, session) pair of the id columns. A file may hold several (a
trainee's morning and afternoon, or a whole course); :func:`table_sessions` lists them in order of first
appearance and :func:`select_sessions` picks the strokes of one, or of every session of one trainee::

    for group in table_sessions(table):
        print(group.label, len(group.rows))
    one = select_sessions(table, participant="P11", session="P11-S2")
    trainee = select_sessions(table, participant="P11", all_sessions=True)
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from nnfb.data import StrokeTable
from nnfb.errors import InputError
from nnfb.text import quote

_SHOWN = 4  # sessions named in an error message before "…"


@dataclass(frozen=True, eq=False)
class SessionGroup:
    """The strokes of one (participant, session) pair: ``rows`` are positions in the table, in table order.
    ``None`` means the table has no such column (or the cell is empty)."""

    participant: str | None
    session: str | None
    rows: np.ndarray

    @property
    def label(self) -> str:
        """``P11 · P11-S2`` (plain text; ids are shown as they are)."""
        return f"{self.participant if self.participant is not None else '(no participant)'} · " + (
            self.session if self.session is not None else "(no session)"
        )


def table_sessions(table: StrokeTable) -> tuple[SessionGroup, ...]:
    """Every (participant, session) pair of ``table``, in order of first appearance."""
    participants = table.column_or_none("participant")
    sessions = table.column_or_none("session")
    order: dict[tuple[str | None, str | None], list[int]] = {}
    for i, key in enumerate(zip(participants, sessions, strict=True)):
        order.setdefault(key, []).append(i)
    return tuple(SessionGroup(p, s, np.asarray(rows, dtype=np.int64)) for (p, s), rows in order.items())


def trainees(groups: tuple[SessionGroup, ...]) -> tuple[str | None, ...]:
    """The participants of ``groups``, in order of first appearance."""
    return tuple(dict.fromkeys(g.participant for g in groups))


def describe(groups: tuple[SessionGroup, ...]) -> str:
    """``3 sessions (P11 · S1, P11 · S2, P11 · S3)`` for messages (ids quoted and cut short)."""
    names = ", ".join(quote(g.label) for g in groups[:_SHOWN]) + (", …" if len(groups) > _SHOWN else "")
    return f"{len(groups)} sessions ({names})"


def select_sessions(
    table: StrokeTable,
    *,
    participant: str | None = None,
    session: str | None = None,
    all_sessions: bool = False,
) -> StrokeTable:
    """The strokes of one session of ``table`` — or, with ``all_sessions``, of every session of one trainee.

    With nothing given, a table that holds one session is returned as it is. ``participant`` and ``session`` pick
    a pair (either alone is enough when it names one pair). Raises :class:`InputError` when the choice names no
    session, more than one, or (``all_sessions``) more than one trainee, saying which there are.
    """
    groups = table_sessions(table)
    if all_sessions:
        if session is not None:
            raise InputError("Give a session or ask for all sessions of the trainee, not both.")
        people = trainees(groups)
        if participant is None:
            if len(people) > 1:
                shown = ", ".join(quote(p) for p in people[:_SHOWN]) + (", …" if len(people) > _SHOWN else "")
                raise InputError(
                    f"{quote(table.name)} holds the sessions of {len(people)} trainees ({shown}); a report covers "
                    "one trainee: name the participant."
                )
            return table
        chosen = [g for g in groups if g.participant == participant]
        if not chosen:
            raise InputError(
                f"{quote(table.name)} has no participant {quote(participant)}; it holds {describe(groups)}."
            )
        return _subset(table, chosen, groups)
    chosen = [
        g
        for g in groups
        if (participant is None or g.participant == participant) and (session is None or g.session == session)
    ]
    if not chosen:
        wanted = " ".join(f"{k} {quote(v)}" for k, v in (("participant", participant), ("session", session)) if v)
        raise InputError(f"{quote(table.name)} has no {wanted}; it holds {describe(groups)}.")
    if len(chosen) > 1:
        raise InputError(
            f"{quote(table.name)} holds {describe(tuple(chosen))}; a report covers one session: pick one "
            "(participant and session id), or ask for all sessions of the trainee."
        )
    return _subset(table, chosen, groups)


def _subset(table: StrokeTable, chosen: list[SessionGroup], groups: tuple[SessionGroup, ...]) -> StrokeTable:
    if len(chosen) == len(groups):
        return table
    rows = np.sort(np.concatenate([g.rows for g in chosen]))
    return table.subset(rows)
