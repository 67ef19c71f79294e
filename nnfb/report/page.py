"""What the report's HTML page shows, as plain text: the report turned into the records the template lays out
(:class:`~nnfb.report.page_views.PageView`), and the same per-stroke table as a frame for the dashboard.

Every value here is text from the data or a formatted number; none of it is markup. The templates
(``templates/*.html.j2``) escape all of it, so an id, feature name or note can never become HTML. The debrief's
records come from :mod:`nnfb.report.page_debrief`, the shared wording from :mod:`nnfb.report.page_words`.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

import pandas as pd

from nnfb.methods import METHODS
from nnfb.report.model import Report
from nnfb.report.page_debrief import debrief_view
from nnfb.report.page_views import (
    AdviceLine,
    AlternativeCell,
    OutcomeRow,
    PageView,
    RangeRow,
    SessionRow,
    StrokeRow,
    ValueCell,
)
from nnfb.report.page_words import (
    as_text,
    decision_cell,
    method_name,
    outcome_words,
    percent,
    percentile_span,
    probability,
    range_source,
    wording_for,
)
from nnfb.results import HOLDS_BACK_LOG_ODDS, NOVICE_THRESHOLD, Change, FeedbackResult
from nnfb.schema import FeatureSpec
from nnfb.version import __version__
from nnfb.wording import Wording

N_DRIVERS = 2  # drivers shown per stroke
MIN_DRIVER_EFFECT = 0.01  # a metric that moves the confidence less than this is no driver worth naming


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
            SessionRow(
                as_text(i.participant) or "–",
                as_text(i.session) or "–",
                i.n_strokes,
                f"{i.n_novice} ({percent(i.novice_share)})",
            )
            for i in s.session_list
        )
        if s.scope == "trainee"
        else (),
        scope_note=(
            f"This report covers {'the one session' if len(s.session_list) == 1 else f'all {len(s.session_list)} sessions'} of trainee "
            f"{', '.join(s.participants) or '–'} in {s.session_name}."
            if s.scope == "trainee"
            else None
        ),
        primary_method=method_name(s.primary_method),
        n_searched=s.n_searched,
        n_no_change=s.n_no_change,
        every_metric_frozen=report.every_metric_frozen,
        outcomes=tuple(
            OutcomeRow(
                method_name(o.method),
                o.n_searched,
                o.reached,
                o.not_reaching,
                o.smaller_preferred,
                o.not_reached,
                o.no_change,
            )
            for o in s.outcomes
        ),
        advice=tuple(
            AdviceLine(f"{max(a.share, 0.01) * 100:.0f}", a.text, percent(a.share), a.count) for a in s.advice[:8]
        ),
        # The tables name the methods by the paper's short names (RR, RI, ...): the page says what each one is.
        method_notes=tuple(METHODS[o.method].label for o in s.outcomes if o.method in METHODS),
        ranges_note=_ranges_note(report),
        has_time=has_time,
        stroke_head=head,
        strokes=strokes,
        settings=_settings(st),
        ranges=_range_rows(report, wording),
        command=as_text(st.get("command")),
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
        f"{as_text(report.settings.get('model_id'))} · nnfb {as_text(report.settings.get('nnfb_version'))}"
    )


def _cards(report: Report) -> tuple[tuple[str, str], ...]:
    s = report.summary
    cards = [
        ("Participant", ", ".join(s.participants) or "–"),
        ("Sessions" if s.scope == "trainee" else "Session", ", ".join(s.sessions) or "–"),
        ("Strokes", str(s.n_strokes)),
        ("Rated novice", f"{s.n_novice} ({percent(s.novice_share)})"),
    ]
    if s.n_labelled_novice is not None:
        cards.append(("Labelled novice", str(s.n_labelled_novice)))
    if s.time_start is not None and s.time_end is not None and s.scope == "session":
        cards.append(("Duration", f"{s.time_end - s.time_start:.0f} s"))
    primary = method_name(s.primary_method)
    cards.append(
        (f"Confidence with {primary}", f"{probability(s.mean_p_expert_before)} → {probability(s.mean_p_expert_after)}")
    )
    if s.n_searched:
        cards.append(("Reach expert", f"{s.n_reached} of {s.n_searched} ({percent(s.n_reached / s.n_searched)})"))
        cards.append(("Do not reach expert", f"{s.n_searched - s.n_reached} of {s.n_searched}"))
    return tuple(cards)


def _ranges_note(report: Report) -> str:
    if not report.expert_ranges:
        return "No advice ranges were recorded with this feedback, so no range is shaded."
    quantile = float(report.settings.get("expert_quantile", 0.05))
    sources = {r.source for r in report.expert_ranges}
    where = "" if report.reference is None else f" Dashed: the experts' median in {report.reference.name}."
    if sources == {"experts"}:
        return (
            f"Shaded: the experts' range ({percentile_span(quantile)} of the expert strokes the model was trained "
            f"on) — the range every suggestion was kept in.{where} Boxes: this session."
        )
    # Named as the charts title them ("drill force (N)"), not by the column ("drill_force").
    specs = {f.name: f for f in report.schema.features}
    custom = [
        f"{specs[r.feature].label if r.feature in specs else r.feature}: {range_source(r.source, quantile)}"
        for r in report.expert_ranges
        if r.source != "experts"
    ]
    return (
        "Shaded: the allowed range every suggestion was kept in — the experts' "
        f"{percentile_span(quantile)} except where it was set otherwise ({'; '.join(custom)}).{where} "
        "Boxes: this session."
    )


def _range_rows(report: Report, wording: Wording) -> tuple[RangeRow, ...]:
    quantile = float(report.settings.get("expert_quantile", 0.05))
    bounds = report.settings.get("effective_bounds", {})
    rows = []
    for r in report.expert_ranges:
        b = bounds.get(r.feature, {})
        may = (
            "derived (moves with its inputs)"
            if b.get("derived")
            else ("yes" if b.get("mutable", True) else "no (frozen)")
        )
        rows.append(
            RangeRow(
                r.feature,
                r.unit,
                wording.expert_span(r.feature, *r.valid),
                wording.expert_span(r.feature, *r.experts),
                wording.expert_span(r.feature, r.lower, r.upper),
                range_source(r.source, quantile),
                may,
            )
        )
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
    head += [
        f"{method_name(primary)} suggestion",
        "outcome",
        "confidence before → after",
        "top drivers",
        "best alternative",
    ]
    head += [method_name(m) for m in others]
    if report.decisions:
        head += ["educator's decision"]
    rows = []
    for i, stroke in enumerate(report.strokes.itertuples(index=False)):
        results = by_row.get(int(stroke.row), {})
        main = results.get(primary)
        changed = {c.feature: c for c in main.changes} if main else {}
        values = tuple(
            ValueCell(
                _number(wording, n, float(report.values[i, j])),
                _number(wording, n, changed[n].to_value) if n in changed else None,
            )
            for j, n in enumerate(names)
        )
        searched = main is not None and main.predicted_novice
        decision = decided.get(int(stroke.row))
        rows.append(
            StrokeRow(
                kind="novice" if stroke.p_expert < NOVICE_THRESHOLD else "expert",
                number=str(int(stroke.row) + 1),
                stroke=as_text(stroke.stroke),
                time="" if pd.isna(stroke.time) else f"{stroke.time:.2f}",
                p_expert=probability(stroke.p_expert),
                values=values,
                message=_message(main),
                outcome=outcome_words(main) if searched and main else "",
                outcome_kind=("reached" if main.reached_expert else "missed") if searched and main else "",
                confidence=f"{probability(main.p_expert_before)} → {probability(main.p_expert_after)}" if main else "–",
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
    """``drill force +0.31, duration (frozen) +0.12``: the metrics that hold the stroke back most, with the
    confidence each would add alone. On a stroke far from expert no metric adds 0.01 alone; those that still move
    its log-odds by ``HOLDS_BACK_LOG_ODDS`` are named without a number. A derived metric (moved only through its
    inputs) is marked as such, not as frozen."""
    parts: list[str] = []
    for d in result.drivers:
        if len(parts) == N_DRIVERS:
            break
        if not (d.effect >= MIN_DRIVER_EFFECT or d.log_odds >= HOLDS_BACK_LOG_ODDS):
            break  # ordered by confidence, which is the log-odds' order too: no later metric qualifies
        label = specs[d.feature].label if d.feature in specs else d.feature
        mark = " (derived)" if d.feature in derived else (" (frozen)" if d.frozen else "")
        parts.append(f"{label}{mark} +{d.effect:.2f}" if d.effect >= MIN_DRIVER_EFFECT else f"{label}{mark}")
    return ", ".join(parts) or "none stands out"


def _best_alternative(result: FeedbackResult, specs: Mapping[str, FeatureSpec], wording: Wording) -> str:
    """The alternative with the highest confidence, short: ``straightness → 0.95 (confidence 0.35)``."""
    if not result.alternatives:
        return "–"
    best = max(result.alternatives, key=lambda a: a.p_expert_after)
    return f"{_short(best.changes, specs, wording)} (confidence {probability(best.p_expert_after)})"


def _baseline(result: FeedbackResult | None, specs: Mapping[str, FeatureSpec], wording: Wording) -> AlternativeCell:
    if result is None:
        return AlternativeCell("–")
    if not result.predicted_novice:
        return AlternativeCell("no change needed")
    kind = "reached" if result.reached_expert else "missed"
    return AlternativeCell(_short(result.changes, specs, wording), probability(result.p_expert_after), kind)


def _short(changes: Sequence[Change], specs: Mapping[str, FeatureSpec], wording: Wording) -> str:
    if not changes:
        return "no helpful change"
    parts = []
    for c in changes:
        spec = specs.get(c.feature)
        label = spec.label if spec else c.feature
        parts.append(f"{label} → {_number(wording, c.feature, c.to_value)}")
    return "; ".join(parts)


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
        model = (
            f"trained on {source.get('training') or training.get('source')} ({subset}, seed {source.get('model_seed')})"
        )
    advice = (
        "the data's valid range (the paper's behaviour)"
        if st.get("advice_range") == "data"
        else f"the experts' {percentile_span(quantile)}"
    )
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
    return tuple((k, as_text(v)) for k, v in rows_)


def stroke_table(report: Report) -> pd.DataFrame:
    """The HTML page's per-stroke table as a frame of plain text (one row per stroke), for the dashboard."""
    view = page_view(report)
    head = list(view.stroke_head)
    rows = []
    for r in view.strokes:
        cells = [r.number, r.stroke] + ([r.time] if view.has_time else []) + [r.p_expert]
        cells += [v.text if v.target is None else f"{v.text} → {v.target}" for v in r.values]
        cells += [
            r.message,
            (("✓ " if r.outcome_kind == "reached" else "✗ ") + r.outcome) if r.outcome else "",
            r.confidence,
            r.drivers,
            r.alternative,
        ]
        cells += [b.text + (f" → {b.p_after}" if b.p_after is not None else "") for b in r.baselines]
        if report.decisions:
            d = r.decision
            cells.append(
                ""
                if d is None
                else " ".join(
                    x for x in (d.text, f"Note: {d.note}" if d.note else "", f"({d.who})" if d.who else "") if x
                )
            )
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
