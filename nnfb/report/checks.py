"""The checks :func:`~nnfb.report.build_report` makes before building anything: one session (or all sessions of one
trainee), a run made with this model for this session, a session date, the earlier sessions of the trend and the
educator's decisions. Each refusal is one :class:`~nnfb.errors.InputError` line naming the fix.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import replace
from datetime import date
from typing import Any

from nnfb.bundle import ModelBundle
from nnfb.data import StrokeTable
from nnfb.errors import InputError
from nnfb.report.inputs import SessionPoint, StrokeDecision
from nnfb.report.sessions import describe, table_sessions, trainees
from nnfb.results import FeedbackRun
from nnfb.schema import Schema
from nnfb.text import names_text, quote

HistoryItem = SessionPoint | tuple[str, str | None, float] | Mapping[str, Any]


def check_scope(session: StrokeTable, all_sessions: bool) -> tuple[Any, ...]:
    groups = table_sessions(session)
    if len(groups) <= 1:
        return groups
    if not all_sessions:
        raise InputError(
            f"{quote(session.name)} holds {describe(groups)}; a report is about one session: pick one (the Report "
            "page's session picker, --participant/--session-id, nnfb.report.select_sessions), or ask for all "
            "sessions of this trainee (--all-sessions, all_sessions=True)."
        )
    people = trainees(groups)
    if len(people) > 1:
        shown = ", ".join(quote(p) for p in people[:4]) + (", …" if len(people) > 4 else "")
        raise InputError(
            f"{quote(session.name)} holds the sessions of {len(people)} trainees ({shown}); all sessions of this "
            "trainee needs one trainee: pick the participant first."
        )
    return groups


def check_run(bundle: ModelBundle, session: StrokeTable, run: FeedbackRun) -> None:
    run_model = run.settings.get("model_id")
    if run_model is not None and str(run_model) != bundle.model_id:
        raise InputError(
            f"The feedback was made with model {quote(run_model)}, not this model ({quote(bundle.model_id)}); "
            "generate it again with this model."
        )
    bad_rows = sorted({r.row for r in run.results if not 0 <= r.row < len(session)})
    if bad_rows:
        raise InputError(
            f"The feedback refers to row {bad_rows[0]}, but session {quote(session.name)} has {len(session)} "
            "strokes; generate the feedback for this session."
        )
    ids = session.stroke_ids()
    foreign = next((r for r in run.results if r.stroke != ids[r.row]), None)
    if foreign is not None:
        raise InputError(
            f"The feedback's row {foreign.row} is stroke {quote(foreign.stroke)}, but in session {quote(session.name)} "
            f"it is stroke {quote(ids[foreign.row])}; generate the feedback for this session."
        )


def check_date(text: str | None) -> str | None:
    if text is None or text == "":
        return None
    try:
        return date.fromisoformat(str(text)).isoformat()
    except ValueError:
        raise InputError(
            f"Session date {quote(text)} is not a date; write it as YYYY-MM-DD, e.g. 2024-03-01."
        ) from None


def session_point(item: HistoryItem) -> SessionPoint:
    if isinstance(item, SessionPoint):
        return item
    if isinstance(item, Mapping):
        return SessionPoint(item.get("name", ""), item.get("date"), item.get("novice_share", float("nan")))
    try:
        name, date, share = item
    except (TypeError, ValueError):
        raise InputError(f"A previous session is (name, date, novice share), got {quote(item)}.") from None
    try:
        value = float(share)
    except (TypeError, ValueError):
        raise InputError(f"Session {quote(name)}: the novice share must be a number, got {quote(share)}.") from None
    return SessionPoint(name, date, value)


def check_decisions(
    decisions: Sequence[StrokeDecision], session: StrokeTable, run: FeedbackRun, schema: Schema
) -> tuple[StrokeDecision, ...]:
    """The decisions with stroke ids and units filled in, in row order; refuses any that does not fit."""
    ids = session.stroke_ids()
    covered = {(r.row, r.method) for r in run.results}
    seen: set[int] = set()
    out = []
    for d in decisions:
        if not isinstance(d, StrokeDecision):
            raise InputError(f"A decision must be a StrokeDecision, got {type(d).__name__}.")
        if not 0 <= d.row < len(session):
            raise InputError(
                f"A decision refers to row {d.row}, but {quote(session.name)} has {len(session)} strokes; give the "
                "decisions of this session."
            )
        if d.stroke is not None and d.stroke != ids[d.row]:
            raise InputError(
                f"The decision on row {d.row} is about stroke {quote(d.stroke)}, but that row is stroke "
                f"{quote(ids[d.row])}; give the decisions of this session."
            )
        if d.row in seen:
            raise InputError(f"Two decisions for stroke {quote(ids[d.row])}; give each stroke's current decision only.")
        seen.add(d.row)
        if d.action != "edit" and (d.row, d.method) not in covered:
            raise InputError(
                f"The decision on stroke {quote(ids[d.row])} is about the {quote(d.method)} suggestion, which this "
                "report does not have; include that method."
            )
        if not any(row == d.row for row, _ in covered):
            raise InputError(
                f"The educator's change of stroke {quote(ids[d.row])} edits a suggestion this report does not have; "
                "generate feedback for that stroke."
            )
        changes = []
        for c in d.changes:
            if c.feature not in schema.names:
                raise InputError(
                    f"The educator's change of stroke {quote(ids[d.row])} names feature {quote(c.feature)}; known "
                    f"features: {names_text(schema.names)}."
                )
            changes.append(c if c.unit else replace(c, unit=schema[c.feature].unit))
        out.append(replace(d, stroke=ids[d.row], changes=tuple(changes)))
    return tuple(sorted(out, key=lambda d: d.row))
