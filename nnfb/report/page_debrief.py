"""What the debrief shows, as plain text: the one-page debrief of a report turned into the record its template
lays out (:class:`~nnfb.report.page_views.DebriefView`) — who and when, the novice share and its trend, the
outcome of the primary method, the coaching points and the educator's decisions.

Every value here is text from the data or a formatted number; none of it is markup (the templates escape it).
"""

from __future__ import annotations

import math

import pandas as pd

from nnfb.report.model import OUTCOME_WORDS, CoachingPoint, Debrief, ExpertRange, Report
from nnfb.report.page_views import Bar, CoachingView, DebriefView
from nnfb.report.page_words import (
    as_text,
    educator_change,
    method_name,
    percent,
    percentile_span,
    probability,
    range_source,
    wording_for,
)
from nnfb.results import NOVICE_THRESHOLD
from nnfb.text import count_text
from nnfb.version import __version__
from nnfb.wording import Wording

MAX_TREND_BARS = 4  # earlier sessions shown on the debrief (the latest ones)
MAX_DEBRIEF_DECISIONS = 3  # edited or annotated strokes listed on the debrief
SAME_SHARE = 0.02  # a change of the novice share within ±2 points is "about the same"


def debrief_view(report: Report) -> DebriefView:
    """The debrief of ``report`` as the texts of its page (``report.debrief`` must be set)."""
    d = report.debrief
    assert d is not None, "build_report always makes a debrief"
    s = report.summary
    wording = wording_for(report)
    who = ", ".join(d.participants) or "–"
    scope = "all sessions" if s.scope == "trainee" else "session"
    title = f"Debrief: {who}, {scope} {', '.join(d.sessions)}".rstrip() if d.sessions else f"Debrief: {who}"
    facts = [("Trainee", who), ("Sessions" if s.scope == "trainee" else "Session", ", ".join(d.sessions) or "–")]
    if d.session_date:
        facts.append(("Date", d.session_date))
    length = f"{d.n_strokes} stroke" + ("" if d.n_strokes == 1 else "s")
    if s.time_start is not None and s.time_end is not None and s.scope == "session" and d.n_strokes > 1:
        length += f" over {_duration(s.time_end - s.time_start)}"
    facts.append(("Strokes", length))
    if d.reviewed_by:
        facts.append(("Reviewed by", ", ".join(d.reviewed_by)))
    facts.append(("Report made", d.generated_at.replace("T", " ").replace("Z", " UTC")))
    trend, kind = _trend(d)
    return DebriefView(
        title=title,
        who=tuple(facts),
        share=f"{percent(d.novice_share)} of strokes rated novice ({d.n_novice} of {d.n_strokes})",
        trend=trend,
        trend_kind=kind,
        bars=_bars(report, d),
        outcome=_outcome_text(d, s.primary_method),
        coaching=tuple(_coaching_view(i, c, report, wording) for i, c in enumerate(d.coaching, start=1)),
        no_coaching=None
        if d.coaching
        else (
            "No stroke of this session was rated novice: nothing to coach."
            if not d.n_novice
            else "Every metric is frozen, so no change could be suggested; unfreeze a metric to coach these strokes."
            if report.every_metric_frozen
            else "No change within the allowed ranges helps the novice strokes; see the drivers in the stroke table."
        ),
        decisions=_decisions_text(d),
        decision_lines=_decision_lines(report, wording),
        note=d.note,
        footer=(
            f"nnfb {__version__} · model {as_text(report.settings.get('model_id'))} · confidence: how sure the "
            f"model is that a stroke is expert-like (novice below {NOVICE_THRESHOLD:g})."
        ),
    )


def _duration(seconds: float) -> str:
    if seconds < 120:
        return f"{seconds:.0f} s"
    return f"{seconds / 60:.0f} min"


def _trend(d: Debrief) -> tuple[str, str]:
    previous, change = d.previous, d.change_from_previous
    if previous is None or change is None:
        return "No earlier session of this trainee was given, so there is no trend yet.", "none"
    when = f", {previous.date}" if previous.date else ""
    points = abs(change) * 100
    if abs(change) < SAME_SHARE:
        text, kind = (
            f"About the same as the previous session ({previous.name}{when}: {percent(previous.novice_share)})",
            "same",
        )
    elif change < 0:
        text, kind = (
            (
                f"Better: {points:.0f} points fewer novice strokes than the previous session "
                f"({previous.name}{when}: {percent(previous.novice_share)})"
            ),
            "better",
        )
    else:
        text, kind = (
            (
                f"Worse: {points:.0f} points more novice strokes than the previous session "
                f"({previous.name}{when}: {percent(previous.novice_share)})"
            ),
            "worse",
        )
    if len(d.history) > 1:
        first = d.history[0]
        text += f"; {percent(first.novice_share)} in the first of the {len(d.history)} earlier sessions given"
    return text + ".", kind


def _bars(report: Report, d: Debrief) -> tuple[Bar, ...]:
    s = report.summary
    if s.scope == "trainee" and len(s.session_list) > 1:
        points = [(as_text(i.session) or "–", i.novice_share, False) for i in s.session_list]
    else:
        points = [
            (p.name + (f" ({p.date})" if p.date else ""), p.novice_share, False) for p in d.history[-MAX_TREND_BARS:]
        ]
        if points:
            now = ", ".join(d.sessions) or "this session"
            points.append((now + (f" ({d.session_date})" if d.session_date else ""), d.novice_share, True))
    return tuple(
        Bar(label, f"{max(share, 0.005) * 100:.0f}", percent(share), current)
        for label, share, current in points[-(MAX_TREND_BARS + 1) :]
    )


def _outcome_text(d: Debrief, primary: str) -> str:
    o = d.outcomes
    if o is None or not o.n_searched:
        return "No stroke needed a suggestion."
    rest = [
        f"{n} {OUTCOME_WORDS[k]}"
        for k, n in (
            ("not_reached", o.not_reached),
            ("smaller_preferred", o.smaller_preferred),
            ("no_change", o.no_change),
        )
        if n
    ]
    text = f"{method_name(primary)}'s suggestions: {o.reached} of {o.n_searched} novice strokes reach expert"
    if o.not_reaching:
        text += f"; {o.not_reaching} {'does' if o.not_reaching == 1 else 'do'} not ({', '.join(rest)})"
    return text + "."


def _coaching_view(number: int, c: CoachingPoint, report: Report, wording: Wording) -> CoachingView:
    spec = report.schema[c.feature]
    quantile = float(report.settings.get("expert_quantile", 0.05))
    target = _target(c.range, wording, quantile)
    n_searched = report.summary.n_searched
    strokes = report.strokes
    row = strokes[strokes["row"] == c.example_row].iloc[0] if len(strokes) else None
    when = "" if row is None or pd.isna(row["time"]) else f", t = {float(row['time']):.1f} s"
    outcome = OUTCOME_WORDS.get(c.example_outcome, c.example_outcome)
    return CoachingView(
        number=str(number),
        title=f"{c.direction.capitalize()} {spec.label}",
        target=target,
        applied=f"Advised for {c.count} of {n_searched} novice strokes ({percent(c.share)}).",
        example=(
            f"Example: stroke {c.example_stroke}{when} — confidence {probability(c.example_p_before)} → "
            f"{probability(c.example_p_after)}, {outcome}:"
        ),
        message=c.example_message,
        kind="reached" if c.example_p_after >= NOVICE_THRESHOLD else "missed",
    )


def _target(r: ExpertRange | None, wording: Wording, quantile: float) -> str:
    if r is None:
        return ""
    span = wording.expert_span(r.feature, r.lower, r.upper)
    if r.source == "experts":
        text = f"Experts: {span} ({percentile_span(quantile)})"
    else:
        text = f"Allowed: {span} ({range_source(r.source, quantile)}); experts: " + wording.expert_span(
            r.feature, *r.experts
        )
    if r.median is not None and math.isfinite(r.median):
        text += f", median {wording.value(r.feature, r.median)}"
    return text + "."


def _decisions_text(d: Debrief) -> str | None:
    total = sum(d.decisions.values())
    if not total:
        return None
    words = {"accept": "accepted", "reject": "rejected", "edit": "changed by the educator"}
    parts = [f"{d.decisions[k]} {w}" for k, w in words.items() if d.decisions.get(k)]
    return f"Educator's decisions on {count_text(total, 'stroke')}: {', '.join(parts)}."


def _decision_lines(report: Report, wording: Wording) -> tuple[str, ...]:
    """The edited and annotated strokes, edits first (at most :data:`MAX_DEBRIEF_DECISIONS`; on paper one line each,
    the rest of a long note is in the stroke table)."""
    chosen = sorted(
        (d for d in report.decisions if d.action == "edit" or d.note), key=lambda d: (d.action != "edit", d.row)
    )
    lines = []
    for d in chosen[:MAX_DEBRIEF_DECISIONS]:
        text = f"Stroke {d.stroke}: "
        if d.action == "edit":
            text += f"educator's change — {educator_change(d, report, wording)}"
        else:
            text += f"{'accepted' if d.action == 'accept' else 'rejected'} {method_name(d.method or '')}'s suggestion."
        if d.note:
            text += f" Note: {d.note}"
        lines.append(text)
    left = len(chosen) - len(lines)
    if left > 0:
        lines.append(f"… and {left} more in the stroke table.")
    return tuple(lines)
