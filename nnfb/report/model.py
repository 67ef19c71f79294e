"""The report model: frozen records of what a report holds (summary, outcome counts, expert ranges, debrief,
coaching points), and the :class:`Report` with its JSON document (layout in ``JSON_LAYOUT``).

The inputs a caller gives besides the feedback (:class:`StrokeDecision`, :class:`SessionPoint`,
:class:`ReportSource`) are defined in :mod:`nnfb.report.inputs`; the rest is built by
:func:`nnfb.report.build_report`.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np
import pandas as pd

from nnfb.data import StrokeTable
from nnfb.report.inputs import SessionPoint, StrokeDecision
from nnfb.results import FeedbackResult
from nnfb.schema import Schema

REPORT_FORMAT = "nnfb-report"
REPORT_FORMAT_VERSION = 2
# The words of each outcome of a searched stroke, as the report writes them (nnfb.results.OUTCOMES explains them).
OUTCOME_WORDS = {
    "reached": "reaches expert",
    "smaller_preferred": "smaller change preferred",
    "not_reached": "not reached",
    "no_change": "no change possible",
}


# -- what the report holds ------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class Advice:
    """One (feature, direction) suggestion and how many of the searched novice strokes got it."""

    feature: str
    direction: str
    text: str
    count: int
    share: float

    def sentence(self) -> str:
        """``Increase drill force — 41% of novice strokes``."""
        return f"{self.text} — {self.share:.0%} of novice strokes"

    def to_dict(self) -> dict[str, Any]:
        return {
            "feature": self.feature,
            "direction": self.direction,
            "text": self.text,
            "count": self.count,
            "share": self.share,
        }


@dataclass(frozen=True)
class ExpertRange:
    """The range shown as a feature's expert range: the run's *applied* advice range (``lower``–``upper``, original
    units) and where it came from (``source``: ``experts``, ``educator``, ``schema`` or ``data``, or two of them
    joined by ``/`` when the sides differ); beside it the experts' own range, the valid range and the experts'
    median."""

    feature: str
    unit: str
    lower: float
    upper: float
    source: str
    experts: tuple[float, float]
    valid: tuple[float, float]
    median: float | None

    def to_dict(self) -> dict[str, Any]:
        return {
            "feature": self.feature,
            "unit": self.unit,
            "lower": self.lower,
            "upper": self.upper,
            "source": self.source,
            "experts": list(self.experts),
            "valid": list(self.valid),
            "median": self.median,
        }


@dataclass(frozen=True)
class OutcomeCounts:
    """How one method's suggestions for the novice strokes ended: counts per outcome (see :data:`OUTCOME_WORDS`)."""

    method: str
    n_searched: int
    reached: int
    smaller_preferred: int
    not_reached: int
    no_change: int

    @property
    def not_reaching(self) -> int:
        """Suggestions that do not make the stroke expert-like, whatever the reason."""
        return self.smaller_preferred + self.not_reached + self.no_change

    def to_dict(self) -> dict[str, Any]:
        return {
            "method": self.method,
            "n_searched": self.n_searched,
            "reached": self.reached,
            "smaller_preferred": self.smaller_preferred,
            "not_reached": self.not_reached,
            "no_change": self.no_change,
        }


@dataclass(frozen=True)
class SessionInfo:
    """One session of the report (a report of all sessions of a trainee lists several)."""

    participant: str | None
    session: str | None
    n_strokes: int
    n_novice: int
    time_start: float | None
    time_end: float | None

    @property
    def novice_share(self) -> float:
        return self.n_novice / self.n_strokes if self.n_strokes else 0.0

    def to_dict(self) -> dict[str, Any]:
        return {
            "participant": self.participant,
            "session": self.session,
            "n_strokes": self.n_strokes,
            "n_novice": self.n_novice,
            "novice_share": self.novice_share,
            "time_start": self.time_start,
            "time_end": self.time_end,
        }


@dataclass(frozen=True)
class CoachingPoint:
    """One of the debrief's coaching points: a (metric, direction) the primary method advised, how often among the
    novice strokes, the range experts use, and one example stroke with its suggestion."""

    feature: str
    direction: str
    count: int
    share: float
    range: ExpertRange | None
    example_row: int
    example_stroke: str
    example_message: str
    example_outcome: str
    example_p_before: float
    example_p_after: float

    def to_dict(self) -> dict[str, Any]:
        return {
            "feature": self.feature,
            "direction": self.direction,
            "count": self.count,
            "share": self.share,
            "range": None if self.range is None else self.range.to_dict(),
            "example": {
                "row": self.example_row,
                "stroke": self.example_stroke,
                "message": self.example_message,
                "outcome": self.example_outcome,
                "p_expert_before": self.example_p_before,
                "p_expert_after": self.example_p_after,
            },
        }


@dataclass(frozen=True)
class Debrief:
    """The one-page debrief: who and when, how the session went (against ``history``), three coaching points, the
    educator's decisions and note."""

    participants: tuple[str, ...]
    sessions: tuple[str, ...]
    session_date: str | None
    generated_at: str
    n_strokes: int
    n_novice: int
    novice_share: float
    outcomes: OutcomeCounts | None
    history: tuple[SessionPoint, ...]
    coaching: tuple[CoachingPoint, ...]
    decisions: dict[str, int]
    reviewed_by: tuple[str, ...]
    note: str

    @property
    def previous(self) -> SessionPoint | None:
        """The latest earlier session (the last of ``history``), if any."""
        return self.history[-1] if self.history else None

    @property
    def change_from_previous(self) -> float | None:
        """This session's novice share minus the previous session's (negative = fewer novice strokes)."""
        return None if self.previous is None else self.novice_share - self.previous.novice_share

    def to_dict(self) -> dict[str, Any]:
        return {
            "participants": list(self.participants),
            "sessions": list(self.sessions),
            "session_date": self.session_date,
            "generated_at": self.generated_at,
            "n_strokes": self.n_strokes,
            "n_novice": self.n_novice,
            "novice_share": self.novice_share,
            "outcomes": None if self.outcomes is None else self.outcomes.to_dict(),
            "history": [p.to_dict() for p in self.history],
            "change_from_previous": self.change_from_previous,
            "coaching": [c.to_dict() for c in self.coaching],
            "decisions": dict(self.decisions),
            "reviewed_by": list(self.reviewed_by),
            "note": self.note,
        }


@dataclass(frozen=True)
class ReportSummary:
    """Who, when, how many strokes, how novice, how the suggestions ended per method, and the most frequent advice
    of the primary method. ``scope`` is ``"session"`` (one session) or ``"trainee"`` (all sessions of one
    trainee, listed in ``session_list``)."""

    title: str
    session_name: str
    scope: str
    participants: tuple[str, ...]
    sessions: tuple[str, ...]
    session_list: tuple[SessionInfo, ...]
    time_start: float | None
    time_end: float | None
    n_strokes: int
    n_novice: int
    novice_share: float
    n_labelled_novice: int | None
    primary_method: str
    methods: tuple[str, ...]
    n_searched: int
    n_reached: int
    n_no_change: int
    outcomes: tuple[OutcomeCounts, ...]
    mean_p_expert_before: float | None
    mean_p_expert_after: float | None
    advice: tuple[Advice, ...]
    generated_at: str

    def outcomes_of(self, method: str) -> OutcomeCounts | None:
        return next((o for o in self.outcomes if o.method == method), None)

    def to_dict(self) -> dict[str, Any]:
        return {
            "title": self.title,
            "session_name": self.session_name,
            "scope": self.scope,
            "participants": list(self.participants),
            "sessions": list(self.sessions),
            "session_list": [s.to_dict() for s in self.session_list],
            "time_start": self.time_start,
            "time_end": self.time_end,
            "n_strokes": self.n_strokes,
            "n_novice": self.n_novice,
            "novice_share": self.novice_share,
            "n_labelled_novice": self.n_labelled_novice,
            "primary_method": self.primary_method,
            "methods": list(self.methods),
            "n_searched": self.n_searched,
            "n_reached": self.n_reached,
            "n_no_change": self.n_no_change,
            "outcomes": [o.to_dict() for o in self.outcomes],
            "mean_p_expert_before": self.mean_p_expert_before,
            "mean_p_expert_after": self.mean_p_expert_after,
            "advice": [a.to_dict() for a in self.advice],
            "generated_at": self.generated_at,
        }


@dataclass(frozen=True, eq=False)
class Report:
    """A session's feedback report: summary, debrief, per-stroke data, every (stroke, method) result, the
    educator's decisions, and the settings that reproduce it.

    ``strokes`` has one row per stroke (``row``, ``stroke``, ``participant``, ``session``, ``time``, ``label``, and
    ``p_expert`` from the primary method's model); ``values`` holds the same strokes' feature values in original
    units, shape (n_strokes, n_features). ``expert_ranges`` are the run's applied advice ranges (the one range shown
    everywhere). ``reference`` is the labelled table the charts compare with (``None``: the session alone).
    """

    summary: ReportSummary
    results: tuple[FeedbackResult, ...]
    settings: dict[str, Any]
    schema: Schema
    strokes: pd.DataFrame
    values: np.ndarray
    expert_ranges: tuple[ExpertRange, ...] = ()
    warnings: tuple[str, ...] = ()
    reference: StrokeTable | None = field(default=None, repr=False)
    debrief: Debrief | None = None
    decisions: tuple[StrokeDecision, ...] = ()
    whole_features: tuple[str, ...] = ()  # whole-number metrics (counts, zoom steps): written without decimals

    @property
    def records(self) -> list[dict[str, Any]]:
        """The records of ``python -m nnfb feedback --format json``, one per (stroke, method)."""
        return [r.to_dict() for r in self.results]

    @property
    def feature_names(self) -> tuple[str, ...]:
        return self.schema.names

    @property
    def every_metric_frozen(self) -> bool:
        """Whether the run left no metric a suggestion could set (each frozen, or derived from others)."""
        bounds = self.settings.get("effective_bounds", {})
        return bool(bounds) and not any(b.get("mutable", True) and not b.get("derived") for b in bounds.values())

    def results_by_row(self) -> dict[int, dict[str, FeedbackResult]]:
        """``{row: {method: result}}`` for the per-stroke table."""
        table: dict[int, dict[str, FeedbackResult]] = {}
        for result in self.results:
            table.setdefault(result.row, {})[result.method] = result
        return table

    def decisions_by_row(self) -> dict[int, StrokeDecision]:
        return {d.row: d for d in self.decisions}

    def expert_range(self, feature: str) -> ExpertRange | None:
        return next((r for r in self.expert_ranges if r.feature == feature), None)

    def to_dict(self) -> dict[str, Any]:
        """The JSON document (layout in :data:`nnfb.report.JSON_LAYOUT`)."""
        strokes = []
        for i, row in enumerate(self.strokes.to_dict("records")):
            strokes.append(
                {
                    "row": int(row["row"]),
                    "stroke": row["stroke"],
                    "participant": row["participant"],
                    "session": row["session"],
                    "time": row["time"],
                    "label": row["label"],
                    "p_expert": float(row["p_expert"]),
                    "values": dict(zip(self.feature_names, self.values[i].tolist(), strict=True)),
                }
            )
        return {
            "format": REPORT_FORMAT,
            "format_version": REPORT_FORMAT_VERSION,
            "summary": self.summary.to_dict(),
            "debrief": None if self.debrief is None else self.debrief.to_dict(),
            "settings": self.settings,
            "expert_ranges": [r.to_dict() for r in self.expert_ranges],
            "strokes": strokes,
            "records": self.records,
            "decisions": [d.to_dict() for d in self.decisions],
            "warnings": list(self.warnings),
        }
