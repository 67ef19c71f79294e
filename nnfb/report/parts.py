"""The parts of a report, built from a checked run: the strokes frame, the summary with the outcome counts per
method, the settings (the run's, completed, with the command that makes the report again), the expert ranges
and the one-page debrief with its coaching points.
"""

from __future__ import annotations

from collections import Counter
from collections.abc import Iterable, Mapping
from datetime import UTC, datetime
from typing import Any

import numpy as np
import pandas as pd

from nnfb.bundle import ModelBundle
from nnfb.constraints import FeedbackSettings
from nnfb.data import EXPERT, NOVICE, StrokeTable
from nnfb.plausibility import model_plausibility
from nnfb.ranges import DEFAULT_EXPERT_QUANTILE, DEFAULT_POLICY
from nnfb.report.command import reproduce_command
from nnfb.report.inputs import DECISION_ACTIONS, ReportSource, SessionPoint, StrokeDecision
from nnfb.report.model import (
    Advice,
    CoachingPoint,
    Debrief,
    ExpertRange,
    OutcomeCounts,
    ReportSummary,
    SessionInfo,
)
from nnfb.results import NOVICE_THRESHOLD, FeedbackResult, FeedbackRun
from nnfb.schema import Schema
from nnfb.version import __version__

N_COACHING_POINTS = 3


def build_strokes_frame(session: StrokeTable, p_expert: np.ndarray) -> pd.DataFrame:
    frame = pd.DataFrame({"row": np.arange(len(session)), "stroke": session.stroke_ids()})
    for column in ("participant", "session"):
        frame[column] = session.column_or_none(column)
    frame["time"] = session.frame["time"].to_numpy(dtype=float) if "time" in session.frame.columns else np.nan
    frame["label"] = session.frame["label"].tolist() if session.has_labels else None
    frame["p_expert"] = p_expert
    return frame


def _times(session: StrokeTable, rows: np.ndarray | None = None) -> tuple[float | None, float | None]:
    if "time" not in session.frame.columns:
        return None, None
    times = session.frame["time"].to_numpy(dtype=float)
    times = times if rows is None else times[rows]
    times = times[np.isfinite(times)]
    return (float(times.min()), float(times.max())) if times.size else (None, None)


def outcome_counts(results: Iterable[FeedbackResult], method: str) -> OutcomeCounts:
    """How ``method``'s suggestions for the strokes it searched (rated novice) ended."""
    searched = [r for r in results if r.method == method and r.predicted_novice]
    counts = Counter(r.outcome for r in searched)
    return OutcomeCounts(
        method,
        len(searched),
        counts["reached"],
        counts["smaller_preferred"],
        counts["not_reached"],
        counts["no_change"],
    )


def build_summary(
    session: StrokeTable,
    run: FeedbackRun,
    p_expert: np.ndarray,
    primary: str,
    methods: tuple[str, ...],
    schema: Schema,
    title: str | None,
    generated_at: datetime | None,
    scope: str,
    groups: tuple[Any, ...],
) -> ReportSummary:
    participants = tuple(dict.fromkeys(p for p in session.column_or_none("participant") if p))
    sessions = tuple(dict.fromkeys(p for p in session.column_or_none("session") if p))
    n_novice = int((p_expert < NOVICE_THRESHOLD).sum())
    novice = p_expert < NOVICE_THRESHOLD
    session_list = tuple(
        SessionInfo(g.participant, g.session, len(g.rows), int(novice[g.rows].sum()), *_times(session, g.rows))
        for g in groups
    )
    primary_results = [r for r in run.results if r.method == primary]
    searched = [r for r in primary_results if r.predicted_novice]
    counts: Counter[tuple[str, str]] = Counter()
    for r in searched:
        for change in r.changes:
            counts[(change.feature, change.direction)] += 1
    order = {name: i for i, name in enumerate(schema.names)}
    advice = tuple(
        Advice(feature, direction, f"{direction.capitalize()} {schema[feature].label}", n, n / len(searched))
        for (feature, direction), n in sorted(counts.items(), key=lambda kv: (-kv[1], order.get(kv[0][0], 0), kv[0][1]))
    )
    if title is None:
        who = ", ".join(participants) or session.name
        if scope == "trainee":
            title = f"Feedback report: {who}, all sessions" + (f" ({', '.join(sessions)})" if sessions else "")
        else:
            title = f"Feedback report: {who}" + (f", session {', '.join(sessions)}" if sessions else "")
    stamp = (generated_at or datetime.now(UTC)).astimezone(UTC).replace(microsecond=0)
    outcomes = tuple(outcome_counts(run.results, m) for m in methods)
    primary_outcomes = next((o for o in outcomes if o.method == primary), outcome_counts((), primary))
    start, end = _times(session)
    return ReportSummary(
        title=title,
        session_name=session.name,
        scope=scope,
        participants=participants,
        sessions=sessions,
        session_list=session_list,
        time_start=start,
        time_end=end,
        n_strokes=len(session),
        n_novice=n_novice,
        novice_share=n_novice / len(session) if len(session) else 0.0,
        n_labelled_novice=None if session.labels is None else int((session.labels == NOVICE).sum()),
        primary_method=primary,
        methods=methods,
        n_searched=len(searched),
        n_reached=primary_outcomes.reached,
        n_no_change=primary_outcomes.no_change,
        outcomes=outcomes,
        mean_p_expert_before=float(np.mean([r.p_expert_before for r in searched])) if searched else None,
        mean_p_expert_after=float(np.mean([r.p_expert_after for r in searched])) if searched else None,
        advice=advice,
        generated_at=stamp.isoformat().replace("+00:00", "Z"),
    )


def build_settings(
    bundle: ModelBundle,
    session: StrokeTable,
    run: FeedbackRun,
    training: StrokeTable | None,
    primary: str,
    methods: tuple[str, ...],
    scope: str,
    groups: tuple[Any, ...],
    source: ReportSource | None,
) -> tuple[dict[str, Any], dict[str, Any]]:
    """The report's settings (the run's, completed) and the applied advice ranges (``AdviceRanges.to_dict``)."""
    recorded = dict(run.settings)
    settings = FeedbackSettings.create(
        max_changes=int(recorded.get("max_changes", 1)),
        bounds={k: tuple(v) for k, v in recorded.get("bounds", {}).items()},
        frozen=recorded.get("frozen", ()),
        advice_range=str(recorded.get("advice_range", DEFAULT_POLICY)),
        expert_quantile=float(recorded.get("expert_quantile", DEFAULT_EXPERT_QUANTILE)),
    )
    constraints = bundle.constraints(settings)
    # The run's own record of the ranges it applied is the truth; the constraints rebuilt from its settings give
    # the same ranges, and the mutable flags.
    ranges = recorded.get("advice_ranges") or (constraints.ranges.to_dict() if constraints.ranges else None)
    derived = constraints.derived
    effective = {}
    for j, spec in enumerate(bundle.schema.features):
        entry = (ranges or {}).get("features", {}).get(spec.name)
        if entry is None:  # a run of an older nnfb: rebuild from the constraints
            lower = float(bundle.scaler.inverse_transform(constraints.lower[None, :])[0][j])
            upper = float(bundle.scaler.inverse_transform(constraints.upper[None, :])[0][j])
            entry = {"applied": [lower, upper], "experts": [lower, upper], "valid": [lower, upper], "source": "data"}
        effective[spec.name] = {
            "lower": float(entry["applied"][0]),
            "upper": float(entry["applied"][1]),
            "unit": spec.unit,
            "mutable": bool(constraints.mutable[j]),
            "derived": bool(derived[j]),
            "source": str(entry["source"]),
            "experts": [float(v) for v in entry["experts"]],
            "valid": [float(v) for v in entry["valid"]],
        }
    params = recorded.get("method_params", {})
    primary_params = params.get(primary, {})
    if source is None:
        source = ReportSource(
            training=str(bundle.training.get("source", "")), model_seed=bundle.training.get("random_state")
        )
    pick: dict[str, Any] = {}
    if len(groups) == 1 or scope == "trainee":
        pick = {
            "participant": groups[0].participant if groups else None,
            "session_id": groups[0].session if groups and scope != "trainee" else None,
        }
    out = {
        **recorded,
        "methods": list(methods),
        "primary_method": primary,
        "method_params": params,
        "lambda": primary_params.get("lam"),
        "epsilon": primary_params.get("eps"),
        "max_changes": settings.max_changes,
        "bounds": settings.to_dict()["bounds"],
        "frozen": sorted(settings.frozen),
        "advice_range": settings.advice_range,
        "expert_quantile": settings.expert_quantile,
        "advice_ranges": ranges,
        "effective_bounds": effective,
        "random_state": recorded.get("random_state"),
        "model_id": bundle.model_id,
        "nnfb_version": recorded.get("nnfb_version", bundle.version),
        "report_nnfb_version": __version__,
        "threshold": NOVICE_THRESHOLD,
        "model_training": {k: v for k, v in bundle.training.items() if k not in ("expert_quantiles",)},
        "source": source.to_dict(),
        "scope": scope,
        "session": {"name": session.name, "sha256": session.content_hash, "n_strokes": len(session), **pick},
        "reference": None
        if training is None
        else {
            "name": training.name,
            "sha256": training.content_hash,
            "n_strokes": len(training),
            "n_expert": 0 if training.labels is None else int((training.labels == EXPERT).sum()),
        },
        "schema": bundle.schema.to_dict(),
    }
    out["command"] = reproduce_command(out, model_plausibility=model_plausibility(bundle.advice))
    return out, ranges or {}


def build_expert_ranges(bundle: ModelBundle, ranges: Mapping[str, Any]) -> tuple[ExpertRange, ...]:
    """The applied advice range of every feature, with the experts' median from the model's quantile table."""
    features = ranges.get("features", {})
    if not features:
        return ()
    quantiles = bundle.expert_quantiles
    medians = None if quantiles is None else quantiles[len(quantiles) // 2]
    out = []
    for j, spec in enumerate(bundle.schema.features):
        entry = features.get(spec.name)
        if entry is None:
            continue
        out.append(
            ExpertRange(
                spec.name,
                spec.unit,
                float(entry["applied"][0]),
                float(entry["applied"][1]),
                str(entry["source"]),
                (float(entry["experts"][0]), float(entry["experts"][1])),
                (float(entry["valid"][0]), float(entry["valid"][1])),
                None if medians is None else float(medians[j]),
            )
        )
    return tuple(out)


def build_debrief(
    summary: ReportSummary,
    run: FeedbackRun,
    primary: str,
    ranges: tuple[ExpertRange, ...],
    decisions: tuple[StrokeDecision, ...],
    history: tuple[SessionPoint, ...],
    note: str,
    session_date: str | None,
) -> Debrief:
    searched = [r for r in run.results if r.method == primary and r.predicted_novice]
    by_range = {r.feature: r for r in ranges}
    decided = {d.row: d for d in decisions}
    coaching = []
    for advice in summary.advice[:N_COACHING_POINTS]:
        members = [
            r
            for r in searched
            if any((c.feature, c.direction) == (advice.feature, advice.direction) for c in r.changes)
        ]
        example = _example(members, advice.feature, decided, primary)
        coaching.append(
            CoachingPoint(
                advice.feature,
                advice.direction,
                advice.count,
                advice.share,
                by_range.get(advice.feature),
                example.row,
                example.stroke,
                example.message,
                example.outcome,
                example.p_expert_before,
                example.p_expert_after,
            )
        )
    counts = Counter(d.action for d in decisions)
    return Debrief(
        participants=summary.participants,
        sessions=summary.sessions,
        session_date=session_date,
        generated_at=summary.generated_at,
        n_strokes=summary.n_strokes,
        n_novice=summary.n_novice,
        novice_share=summary.novice_share,
        outcomes=summary.outcomes_of(primary),
        history=history,
        coaching=tuple(coaching),
        decisions={action: counts[action] for action in DECISION_ACTIONS},
        reviewed_by=tuple(dict.fromkeys(d.educator for d in decisions if d.educator)),
        note=note,
    )


def _example(
    members: list[FeedbackResult], feature: str, decided: Mapping[int, StrokeDecision], primary: str
) -> FeedbackResult:
    """A typical stroke for a coaching point: one the educator accepted, else one whose suggestion reaches expert
    (not rejected), with the median size of change among them."""

    def verdict(r: FeedbackResult) -> str | None:
        d = decided.get(r.row)
        return None if d is None or (d.action != "edit" and d.method != primary) else d.action

    accepted = [r for r in members if verdict(r) == "accept"]
    kept = [r for r in members if verdict(r) not in ("reject", "edit")]
    pool = accepted or [r for r in kept if r.reached_expert] or kept or members
    size = {id(r): abs(next(c.to_value - c.from_value for c in r.changes if c.feature == feature)) for r in pool}
    ordered = sorted(pool, key=lambda r: (size[id(r)], r.row))
    return ordered[(len(ordered) - 1) // 2]
