"""Building a report: checks that the run fits the model and session, the summary, debrief, settings and the
expert ranges (the run's applied advice ranges), and the command line that makes the report again.

:func:`feedback_in_chunks` generates the feedback a report covers in chunks of strokes (for a progress bar).
"""

from __future__ import annotations

import shlex
from collections import Counter
from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import replace
from datetime import UTC, date, datetime
from pathlib import PurePath
from typing import Any

import numpy as np
import pandas as pd

from nnfb.bundle import ModelBundle
from nnfb.constraints import FeedbackSettings
from nnfb.data import EXPERT, NOVICE, StrokeTable
from nnfb.errors import InputError
from nnfb.feedback import check_session, generate_feedback
from nnfb.methods import METHODS
from nnfb.ranges import DEFAULT_EXPERT_QUANTILE, DEFAULT_POLICY
from nnfb.report.model import (
    DECISION_ACTIONS,
    MAX_NOTE,
    PRIMARY_METHOD,
    Advice,
    CoachingPoint,
    Debrief,
    ExpertRange,
    OutcomeCounts,
    Report,
    ReportSource,
    ReportSummary,
    SessionInfo,
    SessionPoint,
    StrokeDecision,
    _text_input,
)
from nnfb.report.sessions import describe, table_sessions, trainees
from nnfb.results import NOVICE_THRESHOLD, FeedbackResult, FeedbackRun
from nnfb.schema import Schema
from nnfb.text import quote
from nnfb.version import __version__

DEFAULT_CHUNK_SIZE = 100
N_COACHING_POINTS = 3

HistoryItem = SessionPoint | tuple[str, str | None, float] | Mapping[str, Any]


def build_report(
    bundle: ModelBundle,
    session: StrokeTable,
    run: FeedbackRun,
    training: StrokeTable | None = None,
    *,
    title: str | None = None,
    generated_at: datetime | None = None,
    all_sessions: bool = False,
    history: Iterable[HistoryItem] = (),
    note: str = "",
    decisions: Iterable[StrokeDecision] = (),
    source: ReportSource | None = None,
    session_date: str | None = None,
) -> Report:
    """The report of ``run`` (feedback for ``session`` by ``bundle``), charts compared with ``training``.

    A report is about one session: a ``session`` table that holds several (participant, session) pairs is refused
    unless ``all_sessions`` asks for every session of its one trainee (pick one with
    :func:`nnfb.report.select_sessions`). ``run`` may cover every stroke or only some rows; strokes without a result
    still appear. The primary method is NNFB when it ran, else the run's first method.

    For the debrief: ``history`` — the trainee's earlier sessions, oldest first, as :class:`SessionPoint` or
    (name, date, novice share) — gives the trend; ``note`` is the educator's note (plain text); ``decisions`` the
    educator's decision per stroke; ``session_date`` the session's date. ``source`` names the model and session
    files for the printed command (default: the training table the bundle records, whole).

    Raises :class:`InputError` if the session does not fit the model, the run was made with another model or
    session, the table holds several sessions, or a decision does not fit the report.
    """
    check_session(bundle, session)
    if training is not None and tuple(training.feature_names) != bundle.feature_names:
        raise InputError(
            f"Reference table {quote(training.name)} has features {list(training.feature_names)}, but the model "
            f"expects {list(bundle.feature_names)}; give the table the model was trained on."
        )
    if training is not None and not training.has_labels:
        raise InputError(f"Reference table {quote(training.name)} has no 'label' column; expert ranges need labels.")
    groups = _check_scope(session, all_sessions)
    _check_run(bundle, session, run)
    note = _text_input(note, "The educator's note", MAX_NOTE)
    session_date = _check_date(session_date)
    points = tuple(_session_point(item) for item in history)
    methods = tuple(run.settings.get("methods") or dict.fromkeys(r.method for r in run.results))
    primary = PRIMARY_METHOD if PRIMARY_METHOD in methods else (methods[0] if methods else PRIMARY_METHOD)
    chosen = _check_decisions(tuple(decisions), session, run, bundle.schema)
    kind = METHODS[primary].model_kind if primary in METHODS else "nn"
    kind = kind if kind in bundle.models else "nn"
    p_expert = bundle.expert_probability(session.X, kind=kind) if len(session) else np.empty(0)
    strokes = _strokes_frame(session, p_expert)
    scope = "trainee" if all_sessions else "session"
    settings, constraints_ranges = _settings(bundle, session, run, training, primary, methods, scope, groups, source)
    ranges = _expert_ranges(bundle, constraints_ranges)
    summary = _summary(session, run, p_expert, primary, methods, bundle.schema, title, generated_at, scope, groups)
    debrief = _debrief(summary, run, primary, ranges, chosen, points, note, session_date)
    warnings = tuple(dict.fromkeys((*run.warnings, *session.warnings, *_source_warnings(settings))))
    return Report(summary, tuple(run.results), settings, bundle.schema, strokes, session.X, ranges, warnings,
                  training, debrief, chosen)


def feedback_in_chunks(
    bundle: ModelBundle,
    session: StrokeTable,
    *,
    chunk_size: int = DEFAULT_CHUNK_SIZE,
    on_progress: Callable[[int], None] | None = None,
    **kwargs: Any,
) -> FeedbackRun:
    """:func:`~nnfb.feedback.generate_feedback` over ``session`` in chunks of ``chunk_size`` strokes.

    ``on_progress(n)`` is called after each chunk with the number of strokes it covered (a progress bar's
    ``update``). Results come in the same order as one call (method by method, strokes in row order). Methods that
    draw random numbers (e.g. RR) draw them per chunk, so with the same seed their suggestions equal a single call's
    only when the session fits in one chunk; ``chunk_size`` is recorded in the run's settings.
    """
    if chunk_size < 1:
        raise InputError(f"chunk_size must be at least 1, got {chunk_size}.")
    if "rows" in kwargs:
        raise InputError("feedback_in_chunks covers every stroke; call generate_feedback for chosen rows.")
    runs = []
    for start in range(0, len(session), chunk_size):
        rows = list(range(start, min(start + chunk_size, len(session))))
        runs.append(generate_feedback(bundle, session, rows=rows, **kwargs))
        if on_progress is not None:
            on_progress(len(rows))
    if not runs:
        return generate_feedback(bundle, session, rows=[], **kwargs)
    order = {name: i for i, name in enumerate(runs[0].settings.get("methods", []))}
    results = sorted((r for run in runs for r in run.results), key=lambda r: (order.get(r.method, len(order)), r.row))
    warnings = tuple(dict.fromkeys(w for run in runs for w in run.warnings))
    return FeedbackRun(tuple(results), {**runs[0].settings, "chunk_size": chunk_size}, warnings)


def reproduce_command(settings: Mapping[str, Any], *, out: str = "report.html") -> str:
    """The ``python -m nnfb report`` command line that makes this report's records again (from its settings).

    It names the model as the report got it — the stored bundle (``--model``) or the training table with the same
    subset and seed (``--train T.csv --train-rows N --seed S``) — the session (and which of the file's sessions),
    the methods and their options, and the advice range as applied (``--expert-range Q`` or ``--data-range``, then
    the educator's ``--bound``\\ s). The chunk size is the run's, or one chunk for a run made in one call, so the
    batches (and their float arithmetic) are the same.
    """
    source = settings.get("source") or {}
    session = settings.get("session") or {}
    parts = ["python", "-m", "nnfb", "report"]
    if source.get("model_dir"):
        parts += ["--model", str(source["model_dir"])]
    else:
        parts += ["--train", str(source.get("training") or settings.get("model_training", {}).get("source", ""))]
        if source.get("train_rows"):
            parts += ["--train-rows", str(source["train_rows"])]
        if source.get("schema"):
            parts += ["--schema", str(source["schema"])]
    parts += ["--session", str(source.get("session") or session.get("name") or "")]
    trainee_scope = settings.get("scope") == "trainee"
    if source.get("picked"):
        if session.get("participant") is not None:
            parts += ["--participant", str(session["participant"])]
        if not trainee_scope and session.get("session_id") is not None:
            parts += ["--session-id", str(session["session_id"])]
    if trainee_scope:
        parts += ["--all-sessions"]
    parts += ["--method", ",".join(settings.get("methods") or [PRIMARY_METHOD])]
    params = settings.get("method_params", {}).get(PRIMARY_METHOD, {})
    if "lam" in params:
        parts += ["--lambda", repr(params["lam"])]
    if "eps" in params:
        parts += ["--epsilon", repr(params["eps"])]
    parts += ["--max-changes", str(settings.get("max_changes", 1))]
    if settings.get("frozen"):
        parts += ["--freeze", ",".join(settings["frozen"])]
    if settings.get("advice_range", DEFAULT_POLICY) == "data":
        parts += ["--data-range"]
    else:
        parts += ["--expert-range", repr(float(settings.get("expert_quantile", DEFAULT_EXPERT_QUANTILE)))]
    for name, (lo, hi) in sorted(settings.get("bounds", {}).items()):
        parts += ["--bound", f"{name}={'' if lo is None else repr(lo)}:{'' if hi is None else repr(hi)}"]
    reference = (settings.get("reference") or {}).get("name")
    trained_on = source.get("training") or settings.get("model_training", {}).get("source") or ""
    if source.get("reference"):
        parts += ["--reference", str(source["reference"])]
    elif reference and (source.get("model_dir") or reference not in (trained_on, PurePath(trained_on).name)):
        # The reference defaults to the --train table (a table's name is its file name).
        parts += ["--reference", str(reference)]
    parts += ["--seed", str(_command_seed(settings))]
    parts += ["--chunk-size", str(settings.get("chunk_size") or max(int(session.get("n_strokes") or 1), 1))]
    parts += ["--out", out]
    return shlex.join(parts)


def _command_seed(settings: Mapping[str, Any]) -> int:
    """``--seed`` trains the model and seeds the methods: a trained model's seed matters for every record."""
    source = settings.get("source") or {}
    if not source.get("model_dir") and source.get("model_seed") is not None:
        return int(source["model_seed"])
    return int(settings.get("random_state") or 0)


def _source_warnings(settings: Mapping[str, Any]) -> list[str]:
    source = settings.get("source") or {}
    seed, model_seed = settings.get("random_state"), source.get("model_seed")
    if source.get("model_dir") or model_seed is None or seed is None or int(seed) == int(model_seed):
        return []
    return [
        f"The model was trained with seed {model_seed} and the feedback used seed {seed}; the printed command takes "
        "one seed for both, so seeded methods (RR, RI) may differ: save the model ('python -m nnfb train') and "
        "report with --model to reproduce them exactly."
    ]


# -- checks -----------------------------------------------------------------------------------------------------------
def _check_scope(session: StrokeTable, all_sessions: bool) -> tuple[Any, ...]:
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


def _check_run(bundle: ModelBundle, session: StrokeTable, run: FeedbackRun) -> None:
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


def _check_date(text: str | None) -> str | None:
    if text is None or text == "":
        return None
    try:
        return date.fromisoformat(str(text)).isoformat()
    except ValueError:
        raise InputError(f"Session date {quote(text)} is not a date; write it as YYYY-MM-DD, e.g. 2024-03-01.") from None


def _session_point(item: HistoryItem) -> SessionPoint:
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


def _check_decisions(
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
                    f"features: {list(schema.names)}."
                )
            changes.append(c if c.unit else replace(c, unit=schema[c.feature].unit))
        out.append(replace(d, stroke=ids[d.row], changes=tuple(changes)))
    return tuple(sorted(out, key=lambda d: d.row))


# -- building blocks --------------------------------------------------------------------------------------------------
def _strokes_frame(session: StrokeTable, p_expert: np.ndarray) -> pd.DataFrame:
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
    return OutcomeCounts(method, len(searched), counts["reached"], counts["smaller_preferred"],
                         counts["not_reached"], counts["no_change"])


def _summary(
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


def _settings(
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
            "lower": float(entry["applied"][0]), "upper": float(entry["applied"][1]), "unit": spec.unit,
            "mutable": bool(constraints.mutable[j]), "derived": bool(derived[j]), "source": str(entry["source"]),
            "experts": [float(v) for v in entry["experts"]], "valid": [float(v) for v in entry["valid"]],
        }
    params = recorded.get("method_params", {})
    primary_params = params.get(primary, {})
    if source is None:
        source = ReportSource(training=str(bundle.training.get("source", "")),
                              model_seed=bundle.training.get("random_state"))
    pick: dict[str, Any] = {}
    if len(groups) == 1 or scope == "trainee":
        pick = {"participant": groups[0].participant if groups else None,
                "session_id": groups[0].session if groups and scope != "trainee" else None}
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
        "reference": None if training is None else {
            "name": training.name, "sha256": training.content_hash, "n_strokes": len(training),
            "n_expert": 0 if training.labels is None else int((training.labels == EXPERT).sum()),
        },
        "schema": bundle.schema.to_dict(),
    }
    out["command"] = reproduce_command(out)
    return out, ranges or {}


def _expert_ranges(bundle: ModelBundle, ranges: Mapping[str, Any]) -> tuple[ExpertRange, ...]:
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
        out.append(ExpertRange(
            spec.name, spec.unit, float(entry["applied"][0]), float(entry["applied"][1]), str(entry["source"]),
            (float(entry["experts"][0]), float(entry["experts"][1])),
            (float(entry["valid"][0]), float(entry["valid"][1])),
            None if medians is None else float(medians[j]),
        ))
    return tuple(out)


def _debrief(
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
        members = [r for r in searched if any((c.feature, c.direction) == (advice.feature, advice.direction)
                                              for c in r.changes)]
        example = _example(members, advice.feature, decided, primary)
        coaching.append(CoachingPoint(
            advice.feature, advice.direction, advice.count, advice.share, by_range.get(advice.feature),
            example.row, example.stroke, example.message, example.outcome, example.p_expert_before,
            example.p_expert_after,
        ))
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


def _example(members: list[FeedbackResult], feature: str, decided: Mapping[int, StrokeDecision],
             primary: str) -> FeedbackResult:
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
