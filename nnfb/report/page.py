"""What the HTML pages show, as plain text: the report turned into small records the templates lay out.

Every value here is text from the data or a formatted number; none of it is markup. The templates
(``templates/*.html.j2``) escape all of it, so an id, feature name or note can never become HTML.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import pandas as pd

from nnfb.methods import METHODS
from nnfb.report.model import OUTCOME_WORDS, CoachingPoint, Debrief, ExpertRange, Report, StrokeDecision
from nnfb.results import NOVICE_THRESHOLD, Change, FeedbackResult
from nnfb.schema import FeatureSpec
from nnfb.version import __version__
from nnfb.wording import Phrase, Wording, sentence

MAX_TREND_BARS = 4  # earlier sessions shown on the debrief (the latest ones)
MAX_DEBRIEF_DECISIONS = 3  # edited or annotated strokes listed on the debrief
N_DRIVERS = 2  # drivers shown per stroke
MIN_DRIVER_EFFECT = 0.01  # a metric that moves the confidence less than this is no driver worth naming
SAME_SHARE = 0.02  # a change of the novice share within ±2 points is "about the same"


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


# -- shared wording ---------------------------------------------------------------------------------------------------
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
    return Wording(specs, spreads)


def _text(value: Any) -> str:
    return "" if value is None else str(value)


def _pct(share: float) -> str:
    return f"{share:.0%}"


def _prob(value: float | None) -> str:
    return "–" if value is None else f"{value:.2f}"


def outcome_words(result: FeedbackResult) -> str:
    return OUTCOME_WORDS.get(result.outcome, "reaches expert" if result.reached_expert else "not reached")


# -- the report page --------------------------------------------------------------------------------------------------
def page_view(report: Report) -> PageView:
    """The report as the texts and numbers of its HTML page."""
    s, st = report.summary, report.settings
    has_time = bool(report.strokes["time"].notna().any())
    wording = wording_for(report)
    head, strokes = _stroke_table(report, has_time, wording)
    return PageView(
        title=s.title,
        meta=_meta(report),
        debrief=None if report.debrief is None else debrief_view(report),
        cards=_cards(report),
        sessions=tuple(
            SessionRow(_text(i.participant) or "–", _text(i.session) or "–", i.n_strokes,
                       f"{i.n_novice} ({_pct(i.novice_share)})")
            for i in s.session_list
        ) if s.scope == "trainee" else (),
        scope_note=(f"This report covers all {len(s.session_list)} session(s) of trainee "
                    f"{', '.join(s.participants) or '–'} in {s.session_name}." if s.scope == "trainee" else None),
        primary_method=method_name(s.primary_method),
        n_searched=s.n_searched,
        n_no_change=s.n_no_change,
        outcomes=tuple(
            OutcomeRow(method_name(o.method), o.n_searched, o.reached, o.not_reaching, o.smaller_preferred,
                       o.not_reached, o.no_change)
            for o in s.outcomes
        ),
        advice=tuple(AdviceLine(f"{max(a.share, 0.01) * 100:.0f}", a.text, _pct(a.share), a.count)
                     for a in s.advice[:8]),
        ranges_note=_ranges_note(report),
        has_time=has_time,
        stroke_head=head,
        strokes=strokes,
        settings=_settings(st),
        ranges=_range_rows(report, wording),
        command=_text(st.get("command")),
        warnings=report.warnings,
        version=__version__,
    )


def _meta(report: Report) -> str:
    s = report.summary
    when = ""
    if s.time_start is not None and s.time_end is not None:
        when = f" · strokes from {s.time_start:.1f} s to {s.time_end:.1f} s"
    return (
        f"Session file {s.session_name}{when} · generated {s.generated_at} · model "
        f"{_text(report.settings.get('model_id'))} · nnfb {_text(report.settings.get('nnfb_version'))}"
    )


def _cards(report: Report) -> tuple[tuple[str, str], ...]:
    s = report.summary
    cards = [
        ("Participant", ", ".join(s.participants) or "–"),
        ("Sessions" if s.scope == "trainee" else "Session", ", ".join(s.sessions) or "–"),
        ("Strokes", str(s.n_strokes)),
        ("Rated novice", f"{s.n_novice} ({_pct(s.novice_share)})"),
    ]
    if s.n_labelled_novice is not None:
        cards.append(("Labelled novice", str(s.n_labelled_novice)))
    if s.time_start is not None and s.time_end is not None and s.scope == "session":
        cards.append(("Duration", f"{s.time_end - s.time_start:.0f} s"))
    primary = method_name(s.primary_method)
    cards.append((f"Confidence with {primary}", f"{_prob(s.mean_p_expert_before)} → {_prob(s.mean_p_expert_after)}"))
    if s.n_searched:
        cards.append(("Reach expert", f"{s.n_reached} of {s.n_searched} ({_pct(s.n_reached / s.n_searched)})"))
        cards.append(("Do not reach expert", f"{s.n_searched - s.n_reached} of {s.n_searched}"))
    return tuple(cards)


def _ranges_note(report: Report) -> str:
    if not report.expert_ranges:
        return "No advice ranges were recorded with this feedback, so no range is shaded."
    quantile = float(report.settings.get("expert_quantile", 0.05))
    sources = {r.source for r in report.expert_ranges}
    where = "" if report.reference is None else f" Dashed: the experts' median in {report.reference.name}."
    if sources == {"experts"}:
        return (f"Shaded: the experts' range ({percentile_span(quantile)} of the expert strokes the model was trained "
                f"on) — the range every suggestion was kept in.{where} Boxes: this session.")
    custom = [f"{r.feature}: {range_source(r.source, quantile)}" for r in report.expert_ranges if r.source != "experts"]
    return ("Shaded: the allowed range every suggestion was kept in — the experts' "
            f"{percentile_span(quantile)} except where it was set otherwise ({'; '.join(custom)}).{where} "
            "Boxes: this session.")


def _range_rows(report: Report, wording: Wording) -> tuple[RangeRow, ...]:
    quantile = float(report.settings.get("expert_quantile", 0.05))
    bounds = report.settings.get("effective_bounds", {})
    rows = []
    for r in report.expert_ranges:
        b = bounds.get(r.feature, {})
        may = "derived (moves with its inputs)" if b.get("derived") else ("yes" if b.get("mutable", True)
                                                                          else "no (frozen)")
        rows.append(RangeRow(
            r.feature, r.unit, wording.expert_span(r.feature, *r.valid), wording.expert_span(r.feature, *r.experts),
            wording.expert_span(r.feature, r.lower, r.upper), range_source(r.source, quantile), may,
        ))
    return tuple(rows)


def _stroke_table(report: Report, has_time: bool, wording: Wording) -> tuple[tuple[str, ...], tuple[StrokeRow, ...]]:
    names = report.feature_names
    specs = {f.name: f for f in report.schema.features}
    by_row = report.results_by_row()
    decided = report.decisions_by_row()
    derived = frozenset(n for n, b in report.settings.get("effective_bounds", {}).items() if b.get("derived"))
    primary = report.summary.primary_method
    others = [m for m in report.summary.methods if m != primary]
    head = ["#", "stroke"] + (["time (s)"] if has_time else []) + ["confidence"]
    head += [specs[n].label + (f" ({specs[n].unit})" if specs[n].unit else "") for n in names]
    head += [f"{method_name(primary)} suggestion", "outcome", "confidence before → after", "top drivers",
             "best alternative"]
    head += [method_name(m) for m in others]
    if report.decisions:
        head += ["educator's decision"]
    rows = []
    for i, stroke in enumerate(report.strokes.itertuples(index=False)):
        results = by_row.get(int(stroke.row), {})
        main = results.get(primary)
        changed = {c.feature: c for c in main.changes} if main else {}
        values = tuple(
            ValueCell(_number(wording, n, float(report.values[i, j])),
                      _number(wording, n, changed[n].to_value) if n in changed else None)
            for j, n in enumerate(names)
        )
        searched = main is not None and main.predicted_novice
        decision = decided.get(int(stroke.row))
        rows.append(
            StrokeRow(
                kind="novice" if stroke.p_expert < NOVICE_THRESHOLD else "expert",
                number=str(int(stroke.row) + 1),
                stroke=_text(stroke.stroke),
                time="" if pd.isna(stroke.time) else f"{stroke.time:.2f}",
                p_expert=f"{stroke.p_expert:.2f}",
                values=values,
                message=_message(main),
                outcome=outcome_words(main) if searched and main else "",
                outcome_kind=("reached" if main.reached_expert else "missed") if searched and main else "",
                confidence=f"{main.p_expert_before:.2f} → {main.p_expert_after:.2f}" if main else "–",
                drivers=_drivers(main, specs, derived) if searched and main else "",
                alternative=_best_alternative(main, specs, wording) if searched and main else "",
                baselines=tuple(_baseline(results.get(m), specs, wording) for m in others),
                decision=None if decision is None else decision_cell(decision, report, wording),
            )
        )
    return tuple(head), tuple(rows)


def _number(wording: Wording, name: str, value: float) -> str:
    rounding = wording.rounding.get(name)
    return rounding.number(value) if rounding else f"{value:.4g}"


def _message(result: FeedbackResult | None) -> str:
    if result is None:
        return "–"
    if result.predicted_novice:
        return result.message
    # the full "expert-like stroke ..." sentence would repeat the confidence shown two columns left
    return "expert-like: no change needed"


def _drivers(result: FeedbackResult, specs: Mapping[str, FeatureSpec], derived: frozenset[str]) -> str:
    """``drill force +0.31, duration (frozen) +0.12``: the metrics that hold the stroke back most. A derived metric
    (moved only through its inputs) is marked as such, not as frozen."""
    parts: list[str] = []
    for d in result.drivers:
        if len(parts) == N_DRIVERS or not d.effect >= MIN_DRIVER_EFFECT:
            break
        label = specs[d.feature].label if d.feature in specs else d.feature
        mark = " (derived)" if d.feature in derived else (" (frozen)" if d.frozen else "")
        parts.append(f"{label}{mark} +{d.effect:.2f}")
    return ", ".join(parts) or "none stands out"


def _best_alternative(result: FeedbackResult, specs: Mapping[str, FeatureSpec], wording: Wording) -> str:
    """The alternative with the highest confidence, short: ``straightness → 0.95 (confidence 0.35)``."""
    if not result.alternatives:
        return "–"
    best = max(result.alternatives, key=lambda a: a.p_expert_after)
    return f"{_short(best.changes, specs, wording)} (confidence {best.p_expert_after:.2f})"


def _baseline(result: FeedbackResult | None, specs: Mapping[str, FeatureSpec], wording: Wording) -> AlternativeCell:
    if result is None:
        return AlternativeCell("–")
    if not result.predicted_novice:
        return AlternativeCell("no change needed")
    kind = "reached" if result.reached_expert else "missed"
    return AlternativeCell(_short(result.changes, specs, wording), f"{result.p_expert_after:.2f}", kind)


def _short(changes: Sequence[Change], specs: Mapping[str, FeatureSpec], wording: Wording) -> str:
    if not changes:
        return "no helpful change"
    parts = []
    for c in changes:
        spec = specs.get(c.feature)
        label = spec.label if spec else c.feature
        parts.append(f"{label} → {_number(wording, c.feature, c.to_value)}")
    return "; ".join(parts)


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


def _settings(st: Mapping[str, Any]) -> tuple[tuple[str, str], ...]:
    params = st.get("method_params", {})
    training = st.get("model_training", {})
    source = st.get("source") or {}
    quantile = float(st.get("expert_quantile", 0.05))
    if source.get("model_dir"):
        model = f"stored model {source['model_dir']}"
    else:
        rows = source.get("train_rows")
        subset = f"a random {rows:,} of its strokes" if rows else "all its strokes"
        model = f"trained on {source.get('training') or training.get('source')} ({subset}, seed {source.get('model_seed')})"
    advice = ("the data's valid range (the paper's behaviour)" if st.get("advice_range") == "data"
              else f"the experts' {percentile_span(quantile)}")
    rows_: list[tuple[str, Any]] = [
        ("Methods", ", ".join(st.get("methods", []))),
        ("Primary method", st.get("primary_method")),
        ("Preference for small changes (λ)", st.get("lambda")),
        ("NNFB step size (ε)", st.get("epsilon")),
        ("Most metrics changed at once (C)", st.get("max_changes")),
        ("Suggestions kept within", advice + (" — except where the educator set bounds" if st.get("bounds") else "")),
        ("Frozen features", ", ".join(st.get("frozen", [])) or "none"),
        ("Seed", st.get("random_state")),
        ("Model", model),
        ("Model id", st.get("model_id")),
        ("nnfb version (model / report)", f"{st.get('nnfb_version')} / {st.get('report_nnfb_version')}"),
        ("Training data", f"{training.get('source')} (sha256 {str(training.get('data_sha256', ''))[:12]})"),
        ("Session data", f"{st['session']['name']} (sha256 {str(st['session']['sha256'])[:12]})"),
    ]
    if st.get("chunk_size"):
        rows_.append(("Strokes per chunk", st["chunk_size"]))
    for name, values in params.items():
        rows_.append((f"Parameters of {name}", ", ".join(f"{k}={v}" for k, v in values.items()) or "defaults"))
    return tuple((k, _text(v)) for k, v in rows_)


def stroke_table(report: Report) -> pd.DataFrame:
    """The HTML page's per-stroke table as a frame of plain text (one row per stroke), for the dashboard."""
    view = page_view(report)
    head = list(view.stroke_head)
    rows = []
    for r in view.strokes:
        cells = [r.number, r.stroke] + ([r.time] if view.has_time else []) + [r.p_expert]
        cells += [v.text if v.target is None else f"{v.text} → {v.target}" for v in r.values]
        cells += [r.message, (("✓ " if r.outcome_kind == "reached" else "✗ ") + r.outcome) if r.outcome else "",
                  r.confidence, r.drivers, r.alternative]
        cells += [b.text + (f" → {b.p_after}" if b.p_after is not None else "") for b in r.baselines]
        if report.decisions:
            d = r.decision
            cells.append("" if d is None else " ".join(x for x in (d.text, f"Note: {d.note}" if d.note else "",
                                                                    f"({d.who})" if d.who else "") if x))
        rows.append(cells)
    return pd.DataFrame(rows, columns=_unique(head))


def _unique(names: Sequence[str]) -> list[str]:
    """Column names made unique (a feature may be called "outcome"): a repeat gets " (2)", " (3)"..."""
    seen: dict[str, int] = {}
    out = []
    for name in names:
        seen[name] = seen.get(name, 0) + 1
        out.append(name if seen[name] == 1 else f"{name} ({seen[name]})")
    return out


# -- the debrief ------------------------------------------------------------------------------------------------------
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
    length = f"{d.n_strokes} strokes"
    if s.time_start is not None and s.time_end is not None and s.scope == "session":
        length += f" over {_duration(s.time_end - s.time_start)}"
    facts.append(("Strokes", length))
    if d.reviewed_by:
        facts.append(("Reviewed by", ", ".join(d.reviewed_by)))
    facts.append(("Report made", d.generated_at.replace("T", " ").replace("Z", " UTC")))
    trend, kind = _trend(d)
    return DebriefView(
        title=title,
        who=tuple(facts),
        share=f"{_pct(d.novice_share)} of strokes rated novice ({d.n_novice} of {d.n_strokes})",
        trend=trend,
        trend_kind=kind,
        bars=_bars(report, d),
        outcome=_outcome_text(d, s.primary_method),
        coaching=tuple(_coaching_view(i, c, report, wording) for i, c in enumerate(d.coaching, start=1)),
        no_coaching=None if d.coaching else (
            "No stroke of this session was rated novice: nothing to coach." if not d.n_novice else
            "No change within the allowed ranges helps the novice strokes; see the drivers in the stroke table."),
        decisions=_decisions_text(d),
        decision_lines=_decision_lines(report, wording),
        note=d.note,
        footer=(f"nnfb {__version__} · model {_text(report.settings.get('model_id'))} · confidence: how sure the "
                f"model is that a stroke is expert-like (novice below {NOVICE_THRESHOLD:g})."),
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
        text, kind = f"About the same as the previous session ({previous.name}{when}: {_pct(previous.novice_share)})", "same"
    elif change < 0:
        text, kind = (f"Better: {points:.0f} points fewer novice strokes than the previous session "
                      f"({previous.name}{when}: {_pct(previous.novice_share)})"), "better"
    else:
        text, kind = (f"Worse: {points:.0f} points more novice strokes than the previous session "
                      f"({previous.name}{when}: {_pct(previous.novice_share)})"), "worse"
    if len(d.history) > 1:
        first = d.history[0]
        text += f"; {_pct(first.novice_share)} in the first of the {len(d.history)} earlier sessions given"
    return text + ".", kind


def _bars(report: Report, d: Debrief) -> tuple[Bar, ...]:
    s = report.summary
    if s.scope == "trainee" and len(s.session_list) > 1:
        points = [(_text(i.session) or "–", i.novice_share, False) for i in s.session_list]
    else:
        points = [(p.name + (f" ({p.date})" if p.date else ""), p.novice_share, False)
                  for p in d.history[-MAX_TREND_BARS:]]
        if points:
            now = ", ".join(d.sessions) or "this session"
            points.append((now + (f" ({d.session_date})" if d.session_date else ""), d.novice_share, True))
    return tuple(Bar(label, f"{max(share, 0.005) * 100:.0f}", _pct(share), current)
                 for label, share, current in points[-(MAX_TREND_BARS + 1):])


def _outcome_text(d: Debrief, primary: str) -> str:
    o = d.outcomes
    if o is None or not o.n_searched:
        return "No stroke needed a suggestion."
    rest = [f"{n} {OUTCOME_WORDS[k]}" for k, n in
            (("not_reached", o.not_reached), ("smaller_preferred", o.smaller_preferred), ("no_change", o.no_change))
            if n]
    text = f"{method_name(primary)}'s suggestions: {o.reached} of {o.n_searched} novice strokes reach expert"
    if o.not_reaching:
        text += f"; {o.not_reaching} do not ({', '.join(rest)})"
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
        applied=f"Advised for {c.count} of {n_searched} novice strokes ({_pct(c.share)}).",
        example=(f"Example: stroke {c.example_stroke}{when} — confidence {c.example_p_before:.2f} → "
                 f"{c.example_p_after:.2f}, {outcome}:"),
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
            r.feature, *r.experts)
    if r.median is not None and math.isfinite(r.median):
        text += f", median {wording.value(r.feature, r.median)}"
    return text + "."


def _decisions_text(d: Debrief) -> str | None:
    total = sum(d.decisions.values())
    if not total:
        return None
    words = {"accept": "accepted", "reject": "rejected", "edit": "changed by the educator"}
    parts = [f"{d.decisions[k]} {w}" for k, w in words.items() if d.decisions.get(k)]
    return f"Educator's decisions on {total} stroke(s): {', '.join(parts)}."


def _decision_lines(report: Report, wording: Wording) -> tuple[str, ...]:
    """The edited and annotated strokes, edits first (at most :data:`MAX_DEBRIEF_DECISIONS`; on paper one line each,
    the rest of a long note is in the stroke table)."""
    chosen = sorted((d for d in report.decisions if d.action == "edit" or d.note),
                    key=lambda d: (d.action != "edit", d.row))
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
