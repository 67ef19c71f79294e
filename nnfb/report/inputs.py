"""What a caller gives a report besides the feedback: :class:`StrokeDecision` (an educator's accept / reject /
edit of one stroke's suggestion), :class:`SessionPoint` (a previous session of the trainee, for the trend) and
:class:`ReportSource` (where the model and session came from, for the printed command), each checked when made.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from nnfb.errors import InputError
from nnfb.results import Change, DecisionFields
from nnfb.text import names_text, quote

# The report's primary method when it ran (a decision is about its suggestion unless it names another).
PRIMARY_METHOD = "nnfb"
DECISION_ACTIONS = ("accept", "reject", "edit")
MAX_NOTE = 800  # the debrief's note: what fits its box on the printed page whatever else the page holds


@dataclass(frozen=True)
class StrokeDecision(DecisionFields):
    """An educator's decision on the suggestion for one stroke: ``accept`` or ``reject`` ``method``'s suggestion,
    or ``edit`` it — ``changes`` is then the educator's own advice (original units), never a method's.

    ``row`` is the stroke's position in the reported table; ``stroke`` its id (checked against the table when
    given). ``educator`` and ``decided_at`` (ISO 8601) say who and when.
    """

    row: int
    action: str
    method: str | None = PRIMARY_METHOD
    changes: tuple[Change, ...] = ()
    note: str = ""
    educator: str | None = None
    decided_at: str | None = None
    stroke: str | None = None

    def __post_init__(self) -> None:
        if self.action not in DECISION_ACTIONS:
            raise InputError(f"Decision {quote(self.action)} is not one of {names_text(DECISION_ACTIONS, last='or')}.")
        if isinstance(self.row, bool) or not isinstance(self.row, (int, np.integer)):
            raise InputError(f"A decision's row must be a whole number, got {quote(self.row)}.")
        object.__setattr__(self, "row", int(self.row))
        object.__setattr__(self, "changes", tuple(self.changes))
        object.__setattr__(self, "note", text_input(self.note, "A decision's note"))
        if self.action == "edit":
            if not self.changes:
                raise InputError("An edit needs the educator's change: at least one (feature, from, to).")
            if len({c.feature for c in self.changes}) != len(self.changes):
                raise InputError("An edit changes each feature at most once; give one change per feature.")
            for c in self.changes:
                if not (math.isfinite(c.from_value) and math.isfinite(c.to_value)):
                    raise InputError(f"The educator's change of {quote(c.feature)} needs finite numbers.")
        else:
            if self.changes:
                raise InputError(f"Only an edit carries changes; to {self.action} a suggestion give no changes.")
            if self.method is None:
                raise InputError(f"Say which method's suggestion to {self.action} (method='nnfb', for instance).")

    def to_dict(self) -> dict[str, Any]:
        return self.decision_record(("row",), "decided_at")

    @classmethod
    def from_dict(cls, record: Mapping[str, Any]) -> StrokeDecision:
        """From :meth:`to_dict`, or from the session library's decision record (``position``, ``created_at``)."""
        row = record["row"] if "row" in record else record.get("position")
        return cls(
            row=row,  # type: ignore[arg-type]
            action=str(record.get("action")),
            method=record.get("method"),
            changes=tuple(Change.from_dict(c) for c in record.get("changes") or ()),
            note=record.get("note") or "",
            educator=record.get("educator"),
            decided_at=record.get("decided_at", record.get("created_at")),
            stroke=None if record.get("stroke") is None else str(record["stroke"]),
        )


@dataclass(frozen=True)
class SessionPoint:
    """One earlier session of the trainee for the debrief's trend: its name, date (YYYY-MM-DD or ``None``) and
    the share of its strokes rated novice (0–1), ideally by the same model."""

    name: str
    date: str | None
    novice_share: float

    def __post_init__(self) -> None:
        object.__setattr__(self, "name", str(self.name))
        try:
            share = float(self.novice_share)
        except (TypeError, ValueError):
            share = math.nan
        if not 0.0 <= share <= 1.0:
            raise InputError(
                f"Session {quote(self.name)}: a novice share is between 0 and 1, got {quote(self.novice_share)}."
            )
        object.__setattr__(self, "novice_share", share)

    def to_dict(self) -> dict[str, Any]:
        return {"name": self.name, "date": self.date, "novice_share": self.novice_share}


@dataclass(frozen=True)
class ReportSource:
    """Where the report's model and strokes came from, as ``python -m nnfb report`` names them.

    The model is a stored bundle (``model_dir``: ``--model DIR``) or trained on ``training`` (``--train T.csv``),
    on a seeded random ``train_rows`` of its strokes (``--train-rows N``; ``None`` = all) with ``model_seed``
    (``--seed S``; :func:`nnfb.model_cache.training_subset` with that seed). ``session`` is the session file;
    ``picked`` says the reported session was picked out of a file that holds several (``--participant``,
    ``--session-id``). ``schema_unnamed`` says the model's table was read with a schema file whose name is not known
    (a training table kept by a session library from before it recorded schema names): the command then names a
    placeholder the educator replaces, and the report says so. ``reference`` is the labelled table the charts compare with, when it is not the training
    table (``--reference``). ``log`` says the session file is a raw simulator log (``--log``). The debrief's inputs,
    so the printed command makes the whole report again: the earlier sessions of its trend (``previous``,
    ``--previous``, oldest first), the educator's ``decisions`` file, ``title``, ``note`` and ``date``.
    """

    model_dir: str | None = None
    training: str | None = None
    train_rows: int | None = None
    model_seed: int | None = None
    schema: str | None = None
    schema_unnamed: bool = False
    session: str | None = None
    picked: bool = False
    reference: str | None = None
    log: bool = False
    previous: tuple[str, ...] = ()
    decisions: str | None = None
    title: str | None = None
    note: str = ""
    date: str | None = None

    def __post_init__(self) -> None:
        if (self.model_dir is None) == (self.training is None):
            raise InputError(
                "A report's model comes from a stored bundle (model_dir) or a training table "
                "(training): give exactly one."
            )
        if self.train_rows is not None and (self.model_dir is not None or self.train_rows < 1):
            raise InputError("train_rows is a positive number of strokes of the training table (with training=).")

    def to_dict(self) -> dict[str, Any]:
        return {
            "model_dir": self.model_dir,
            "training": self.training,
            "train_rows": self.train_rows,
            "model_seed": self.model_seed,
            "schema": self.schema,
            "schema_unnamed": self.schema_unnamed,
            "session": self.session,
            "picked": self.picked,
            "reference": self.reference,
            "log": self.log,
            "previous": list(self.previous),
            "decisions": self.decisions,
            "title": self.title,
            "note": self.note,
            "date": self.date,
        }


def text_input(value: Any, what: str, limit: int | None = None) -> str:
    """A plain-text input (a note): text, no NUL, at most ``limit`` characters; ``None`` is empty."""
    if value is None:
        return ""
    if not isinstance(value, str) or "\x00" in value:
        raise InputError(f"{what} must be plain text (no NUL characters).")
    if limit is not None and len(value) > limit:
        raise InputError(f"{what} has {len(value):,} characters; keep it to {limit:,} (it must fit the printed page).")
    return value
