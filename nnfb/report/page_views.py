"""The records the HTML pages are laid out from: one frozen record per block of the report page and the debrief.

Every field is plain text (or a count): text from the data or a formatted number, never markup. The templates
(``templates/*.html.j2``) escape all of it, so an id, feature name or note can never become HTML. The records are
filled by :mod:`nnfb.report.page` (the report page) and :mod:`nnfb.report.page_debrief` (the debrief).
"""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class AdviceLine:
    """One line of the advice list: a bar ``width`` (percent) behind the text."""

    width: str
    text: str
    share: str
    count: int


@dataclass(frozen=True)
class ValueCell:
    """A metric of a stroke; ``target`` is the suggested value when the primary method changes it."""

    text: str
    target: str | None = None


@dataclass(frozen=True)
class AlternativeCell:
    """Another method's suggestion; ``p_after`` is its confidence after the change; ``kind`` its outcome class."""

    text: str
    p_after: str | None = None
    kind: str = ""


@dataclass(frozen=True)
class DecisionCell:
    """The educator's decision on a stroke: ``kind`` is accept / reject / edit (an edit is the educator's advice)."""

    kind: str
    text: str
    note: str
    who: str


@dataclass(frozen=True)
class StrokeRow:
    kind: str  # "novice" or "expert": how the primary model rates the stroke
    number: str
    stroke: str
    time: str
    p_expert: str
    values: tuple[ValueCell, ...]
    message: str
    outcome: str  # words of the outcome ("reaches expert", "not reached", ...), "" for an expert-like stroke
    outcome_kind: str  # "reached", "missed" or "" (css class)
    confidence: str
    drivers: str
    alternative: str
    baselines: tuple[AlternativeCell, ...]
    decision: DecisionCell | None


@dataclass(frozen=True)
class OutcomeRow:
    method: str
    searched: int
    reached: int
    not_reaching: int
    smaller_preferred: int
    not_reached: int
    no_change: int


@dataclass(frozen=True)
class RangeRow:
    feature: str
    unit: str
    valid: str
    experts: str
    applied: str
    source: str
    may_change: str


@dataclass(frozen=True)
class SessionRow:
    participant: str
    session: str
    strokes: int
    novice: str


@dataclass(frozen=True)
class Bar:
    """A share bar of the debrief's trend: ``width`` percent, ``current`` marks this session."""

    label: str
    width: str
    value: str
    current: bool


@dataclass(frozen=True)
class CoachingView:
    number: str
    title: str
    target: str
    applied: str
    example: str
    message: str
    kind: str  # "reached" or "missed"


@dataclass(frozen=True)
class DebriefView:
    """The one-page debrief, section by section."""

    title: str
    who: tuple[tuple[str, str], ...]
    share: str
    trend: str
    trend_kind: str  # "better", "worse", "same" or "none"
    bars: tuple[Bar, ...]
    outcome: str
    coaching: tuple[CoachingView, ...]
    no_coaching: str | None
    decisions: str | None
    decision_lines: tuple[str, ...]
    note: str
    footer: str


@dataclass(frozen=True)
class PageView:
    """Everything the report template shows, section by section: debrief, header, summary cards, outcomes, advice,
    charts' note, the stroke table, settings."""

    title: str
    meta: str
    debrief: DebriefView | None
    cards: tuple[tuple[str, str], ...]
    sessions: tuple[SessionRow, ...]
    scope_note: str | None
    primary_method: str
    n_searched: int
    n_no_change: int
    every_metric_frozen: bool
    outcomes: tuple[OutcomeRow, ...]
    advice: tuple[AdviceLine, ...]
    ranges_note: str
    has_time: bool
    stroke_head: tuple[str, ...]
    strokes: tuple[StrokeRow, ...]
    settings: tuple[tuple[str, str], ...]
    ranges: tuple[RangeRow, ...]
    command: str
    warnings: tuple[str, ...]
    version: str
    method_notes: tuple[str, ...] = ()  # what each method of the outcomes table is: "RR — random feature, ..."
