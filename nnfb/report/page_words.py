"""The wording both HTML pages share: method names, percentile spans, where a range comes from, the rounding of
the report's numbers, outcomes, and the educator's decisions as sentences (all plain text, escaped by the templates).
"""

from __future__ import annotations

from typing import Any

from nnfb.methods import METHODS
from nnfb.report.inputs import StrokeDecision
from nnfb.report.model import OUTCOME_WORDS, Report
from nnfb.report.page_views import DecisionCell
from nnfb.results import FeedbackResult
from nnfb.wording import Phrase, Wording, confidence_text, sentence


def method_name(method: str) -> str:
    """``NNFB``, ``RR``...: the method's short name."""
    return METHODS[method].short_name if method in METHODS else method.upper()


def _ordinal(value: float) -> str:
    if not float(value).is_integer():
        return f"{value:g}th"
    n = int(value)
    suffix = "th" if 10 <= n % 100 <= 20 else {1: "st", 2: "nd", 3: "rd"}.get(n % 10, "th")
    return f"{n}{suffix}"


def percentile_span(quantile: float) -> str:
    """``5th–95th percentile`` for ``quantile`` 0.05."""
    low = round(quantile * 100, 6)
    return f"{_ordinal(low)}–{_ordinal(round(100 - low, 6))} percentile"


SOURCE_WORDS = {
    "educator": "set by the educator",
    "schema": "from the schema",
    "data": "the data's valid range",
}


def range_source(source: str, quantile: float) -> str:
    """Where an applied range comes from, in words: ``experts' 5th–95th percentile``, ``set by the educator``..."""
    words = []
    for part in dict.fromkeys(source.split("/")):
        words.append(f"experts' {percentile_span(quantile)}" if part == "experts" else SOURCE_WORDS.get(part, part))
    return " / ".join(words)


def band_label(report: Report) -> str:
    """The legend of the shaded range: the experts' range when every feature uses it, else "allowed range"."""
    quantile = float(report.settings.get("expert_quantile", 0.05))
    if report.expert_ranges and all(r.source == "experts" for r in report.expert_ranges):
        return f"experts' range ({percentile_span(quantile)})"
    return "allowed range"


def wording_for(report: Report) -> Wording:
    """The wording of the report's numbers: the sentences' rounding (about 1/100 of the experts' spread)."""
    specs = {f.name: f for f in report.schema.features}
    spreads = {r.feature: r.experts[1] - r.experts[0] for r in report.expert_ranges}
    if len(report.values):
        for j, name in enumerate(report.feature_names):
            if not spreads.get(name, 0) > 0:
                spreads[name] = float(report.values[:, j].max() - report.values[:, j].min()) or 1.0
    return Wording(specs, spreads, report.whole_features)


def as_text(value: Any) -> str:
    """A value as page text (None as nothing)."""
    return "" if value is None else str(value)


def percent(share: float) -> str:
    """A share in [0, 1] as a whole percentage, ``"42%"``; a share that is neither none nor all never reads as
    ``0%`` or ``100%`` (1 of 220 is ``"0.5%"``, 219 of 220 ``"99.5%"``, 1 of 5,000 ``"<0.1%"``): next to its
    count, "0% (1)" or "219 of 220 (100%)" would contradict it."""
    if 0 < share < 0.005 or 0.995 <= share < 1:
        if 0.001 <= share <= 0.999:
            return f"{share:.1%}"
        return "<0.1%" if share < 0.5 else ">99.9%"
    return f"{share:.0%}"


def probability(value: float | None) -> str:
    """A confidence as the sentences write it (:func:`nnfb.wording.confidence_text`), ``"–"`` when unknown."""
    return "–" if value is None else confidence_text(value)


def outcome_words(result: FeedbackResult) -> str:
    return OUTCOME_WORDS.get(result.outcome, "reaches expert" if result.reached_expert else "not reached")


def educator_change(decision: StrokeDecision, report: Report, wording: Wording) -> str:
    """The educator's own change as a sentence, with the range experts use beside it."""
    phrases = []
    for c in decision.changes:
        r = report.expert_range(c.feature)
        phrases.append(Phrase(c.feature, c.from_value, c.to_value, None if r is None else r.experts))
    return sentence(wording.changes(phrases))


def decision_cell(decision: StrokeDecision, report: Report, wording: Wording) -> DecisionCell:
    if decision.action == "edit":
        text = f"Educator's change (not a method's): {educator_change(decision, report, wording)}"
    else:
        verb = "Accepted" if decision.action == "accept" else "Rejected"
        text = f"{verb} {method_name(decision.method or '')}'s suggestion."
    who = ", ".join(x for x in (decision.educator, decision.decided_at) if x)
    return DecisionCell(decision.action, text, decision.note, who)
