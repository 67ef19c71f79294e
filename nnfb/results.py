"""The one result type every method returns: what to change, how sure the model is, and whether it is enough.

Results are frozen records of how they were made; they convert to dicts (the CLI's JSON contract) and back, and
to DataFrames, and never print or render themselves. The sentences are written by :mod:`nnfb.wording`.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import pandas as pd

# The one threshold: a stroke whose expert probability H(x) is below it is called novice (and gets feedback);
# a suggestion "reaches expert" when H(x_f) is at or above it. Import it; never write 0.5 again.
NOVICE_THRESHOLD = 0.5

# What a record says of its suggestion (``outcome``):
OUTCOMES = {
    "expert": "the stroke is already expert-like; nothing to change",
    "reached": "the suggested change makes the stroke expert-like on the method's own model",
    "smaller_preferred": "the preference for small changes chose a change that is not yet enough; a larger one is",
    "not_reached": "no allowed change of at most C metrics makes the stroke expert-like; the closest is suggested",
    "no_change": "no allowed change makes the stroke more expert-like (everything frozen, or ranges too narrow)",
}


def is_novice(p_expert: float) -> bool:
    """True when a stroke with expert probability ``p_expert`` is called novice."""
    return bool(p_expert < NOVICE_THRESHOLD)


def reaches_expert(p_expert: float) -> bool:
    """True when a target with expert probability ``p_expert`` counts as expert-like."""
    return bool(p_expert >= NOVICE_THRESHOLD)


# An alternative that does not reach expert must raise the confidence by at least this much, or the odds of being
# expert by e (log-odds + 1, the drivers' HOLDS_BACK_LOG_ODDS: on a stroke far from expert, 0.0001 → 0.0003 is
# that much). A smaller gain is below the confidence's own error — its calibration error on held-out participants
# is 0.06–0.07 (BENCHMARKS.md, "Is the confidence calibrated?") — so it is nothing to coach.
MIN_COACHING_GAIN = 0.05


def worth_coaching(p_before: float, p_after: float) -> bool:
    """True when a change taking a stroke from ``p_before`` to ``p_after`` is worth offering an educator: it
    reaches expert, or it raises the confidence noticeably (see :data:`MIN_COACHING_GAIN`)."""
    if reaches_expert(p_after):
        return True
    if p_after - p_before >= MIN_COACHING_GAIN:
        return True
    return bool(log_odds(p_after) - log_odds(p_before) >= HOLDS_BACK_LOG_ODDS)


_LOG_ODDS_EPS = 1e-15


def log_odds(p: Any) -> Any:
    """log(p / (1 − p)) of a probability or an array of them, finite: a forest's probability can be exactly 0 or 1."""
    if isinstance(p, float):
        # One value: the records ask this of every alternative of every stroke, and numpy's call overhead on a
        # scalar was 6 % of a batch's feedback.
        p = min(max(p, _LOG_ODDS_EPS), 1 - _LOG_ODDS_EPS)
        return math.log(p) - math.log1p(-p)
    p = np.clip(p, _LOG_ODDS_EPS, 1 - _LOG_ODDS_EPS)
    return np.log(p) - np.log1p(-p)


def rounds_up_to_threshold(p: Any) -> Any:
    """True where a novice probability (below :data:`NOVICE_THRESHOLD`) would read as the threshold with two
    decimals (0.4996 → "0.50", next to "novice below 0.5"): the places that show confidence write those otherwise."""
    if isinstance(p, float):  # one value, asked once per sentence
        return NOVICE_THRESHOLD - 0.005 <= p < NOVICE_THRESHOLD
    p = np.asarray(p, dtype=float)
    return (p < NOVICE_THRESHOLD) & (p >= NOVICE_THRESHOLD - 0.005)


RECORD_KEYS = (
    "stroke",
    "participant",
    "method",
    "predicted_novice",
    "p_expert_before",
    "p_expert_after",
    "changes",
    "message",
    "seconds",
    "reached_expert",
    "drivers",
    "alternatives",
)


def record_dict(record: Any, keys: tuple[str, ...]) -> dict[str, Any]:
    """``record``'s attributes ``keys`` as a JSON-ready dict, in that order: a sequence of records (changes,
    drivers, alternatives) becomes the list of their ``to_dict()``."""
    out: dict[str, Any] = {}
    for key in keys:
        value = getattr(record, key)
        out[key] = [v.to_dict() for v in value] if isinstance(value, (tuple, list)) else value
    return out


@dataclass(frozen=True)
class Change:
    """One metric change in original units."""

    feature: str
    from_value: float
    to_value: float
    unit: str = ""

    @property
    def direction(self) -> str:
        return "increase" if self.to_value > self.from_value else "decrease"

    def to_dict(self) -> dict[str, Any]:
        return {"feature": self.feature, "from": self.from_value, "to": self.to_value, "unit": self.unit}

    @classmethod
    def from_dict(cls, record: Mapping[str, Any]) -> Change:
        return cls(str(record["feature"]), float(record["from"]), float(record["to"]), str(record.get("unit", "")))


class DecisionFields:
    """What the two records of an educator's decision on a stroke's suggestion share: the report's
    :class:`~nnfb.report.inputs.StrokeDecision` and the session library's :class:`~nnfb.store.Decision` both say
    whose advice the stroke ends up with (:attr:`suggested_by`) and write these fields, in this order, between
    their own first and last keys (:meth:`decision_record`)."""

    stroke: str | None
    action: str
    method: str | None
    changes: tuple[Any, ...]  # each with to_dict(): the report's Change, the library's EditedChange
    note: str | None
    educator: str | None

    @property
    def suggested_by(self) -> str | None:
        """Whose advice the stroke ends up with: ``"educator"`` for an edit, else the method's name."""
        return "educator" if self.action == "edit" else self.method

    def decision_record(self, first: tuple[str, ...], last: str) -> dict[str, Any]:
        """The record's JSON form: its own ``first`` keys, the decision's fields, then its own ``last`` key (when
        the decision was made)."""
        return record_dict(
            self, (*first, "stroke", "action", "suggested_by", "method", "changes", "note", "educator", last)
        )


def _float_or_nan(value: Any) -> float:
    """A stored number, or NaN where the record has none (``None`` in JSON, or missing)."""
    return float("nan") if value is None else float(value)


# A metric whose move to the experts' median would raise the stroke's log-odds of being expert by less than this
# (odds × e) is not named as what holds the stroke back.
HOLDS_BACK_LOG_ODDS = 1.0


@dataclass(frozen=True)
class Driver:
    """How much one metric makes the stroke novice-like: ``effect`` = the confidence gained by moving it alone
    to the experts' median (0 when it already is typical; large when it is what holds the stroke back).

    ``log_odds`` is the same move on the model's log-odds scale. It ranks the metrics in the same order, but it
    still tells them apart on a stroke far from expert, where no single metric moves the confidence itself off 0
    (a stroke at 0.000002 that a frozen metric holds back: +0.002 in confidence, +6.7 in log-odds). NaN (None in
    JSON) in records stored before it existed.
    """

    feature: str
    effect: float
    value: float
    expert_median: float
    frozen: bool = False  # the educator or the schema froze it: no suggestion may change it
    derived: bool = False  # a relation computes it from other metrics: it changes only through them
    log_odds: float = float("nan")

    def to_dict(self) -> dict[str, Any]:
        return {
            "feature": self.feature,
            "effect": self.effect,
            "value": self.value,
            "expert_median": self.expert_median,
            "frozen": self.frozen,
            "derived": self.derived,
            "log_odds": self.log_odds if math.isfinite(self.log_odds) else None,  # strict JSON has no NaN
        }

    @classmethod
    def from_dict(cls, record: Mapping[str, Any]) -> Driver:
        return cls(
            str(record["feature"]),
            float(record["effect"]),
            float(record.get("value", float("nan"))),
            float(record.get("expert_median", float("nan"))),
            bool(record.get("frozen", False)),
            bool(record.get("derived", False)),
            _float_or_nan(record.get("log_odds")),
        )


@dataclass(frozen=True)
class Alternative:
    """Another suggestion for the same stroke (other metrics), with the confidence it would give."""

    changes: tuple[Change, ...]
    p_expert_after: float
    message: str = ""
    consequences: tuple[Change, ...] = ()

    @property
    def reached_expert(self) -> bool:
        return reaches_expert(self.p_expert_after)

    def to_dict(self) -> dict[str, Any]:
        return record_dict(self, ("changes", "p_expert_after", "reached_expert", "message", "consequences"))

    @classmethod
    def from_dict(cls, record: Mapping[str, Any]) -> Alternative:
        return cls(
            tuple(Change.from_dict(c) for c in record.get("changes", [])),
            float(record["p_expert_after"]),
            str(record.get("message", "")),
            tuple(Change.from_dict(c) for c in record.get("consequences", [])),
        )


@dataclass(frozen=True)
class FeedbackResult:
    """Feedback for one stroke by one method; probabilities are from the method's own model."""

    method: str
    stroke: str
    row: int
    participant: str | None
    session: str | None
    predicted_novice: bool
    p_expert_before: float
    p_expert_after: float
    changes: tuple[Change, ...]
    message: str
    seconds: float
    model: str
    params: tuple[tuple[str, Any], ...] = ()
    target: tuple[float, ...] = ()
    optimal: bool | None = None
    outcome: str = ""
    drivers: tuple[Driver, ...] = ()
    alternatives: tuple[Alternative, ...] = ()
    consequences: tuple[Change, ...] = ()

    @property
    def changed_features(self) -> tuple[str, ...]:
        return tuple(c.feature for c in self.changes)

    @property
    def reached_expert(self) -> bool:
        """The suggestion (or the unchanged stroke, if it needs none) is expert-like on the method's own model."""
        return reaches_expert(self.p_expert_after)

    def outcome_columns(self) -> dict[str, Any]:
        """What the stroke's suggestion achieved, as flat columns, in the order both flat tables write them: the
        run's (:meth:`FeedbackRun.to_frame`) and the report's CSV (:func:`nnfb.report.tabular.report_to_frame`)."""
        return {
            "predicted_novice": self.predicted_novice,
            "p_expert_before": self.p_expert_before,
            "p_expert_after": self.p_expert_after,
            "reached_expert": self.reached_expert,
            "outcome": self.outcome,
            "n_changes": len(self.changes),
        }

    def to_dict(self) -> dict[str, Any]:
        """The CLI's JSON record (``RECORD_KEYS`` first), plus session, row, model, optimal, outcome, consequences."""
        return record_dict(self, (*RECORD_KEYS, "session", "row", "model", "optimal", "outcome", "consequences"))

    @classmethod
    def from_dict(cls, record: Mapping[str, Any]) -> FeedbackResult:
        """The inverse of :meth:`to_dict` (plus ``target`` and ``params`` when the record keeps them); records of
        older versions, without outcome, drivers or alternatives, read with those empty."""
        return cls(
            method=str(record["method"]),
            stroke=str(record["stroke"]),
            row=int(record["row"]),
            participant=record.get("participant"),
            session=record.get("session"),
            predicted_novice=bool(record["predicted_novice"]),
            p_expert_before=float(record["p_expert_before"]),
            p_expert_after=float(record["p_expert_after"]),
            changes=tuple(Change.from_dict(c) for c in record.get("changes", [])),
            message=str(record.get("message", "")),
            seconds=float(record.get("seconds", 0.0)),
            model=str(record.get("model", "")),
            params=tuple((k, _tupled(v)) for k, v in record.get("params", [])),
            target=tuple(float(v) for v in record.get("target", [])),
            optimal=record.get("optimal"),
            outcome=str(record.get("outcome", "")),
            drivers=tuple(Driver.from_dict(d) for d in record.get("drivers", [])),
            alternatives=tuple(Alternative.from_dict(a) for a in record.get("alternatives", [])),
            consequences=tuple(Change.from_dict(c) for c in record.get("consequences", [])),
        )


def _tupled(value: Any) -> Any:
    return tuple(_tupled(v) for v in value) if isinstance(value, list) else value


@dataclass(frozen=True, eq=False)
class FeedbackRun:
    """Every result of one call, with the settings that made them (enough to reproduce the run)."""

    results: tuple[FeedbackResult, ...]
    settings: dict[str, Any] = field(default_factory=dict)
    warnings: tuple[str, ...] = ()

    def __iter__(self):
        return iter(self.results)

    def __len__(self) -> int:
        return len(self.results)

    def for_method(self, method: str) -> list[FeedbackResult]:
        return [r for r in self.results if r.method == method]

    def to_records(self) -> list[dict[str, Any]]:
        return [r.to_dict() for r in self.results]

    def to_frame(self) -> pd.DataFrame:
        """One row per (stroke, method); changes flattened to text columns for tables and CSV."""
        rows = []
        for r in self.results:
            rows.append(
                {
                    "row": r.row,
                    "stroke": r.stroke,
                    "participant": r.participant,
                    "session": r.session,
                    "method": r.method,
                    **r.outcome_columns(),
                    "changed_features": ";".join(r.changed_features),
                    "message": r.message,
                    "seconds": r.seconds,
                }
            )
        return pd.DataFrame(rows)
