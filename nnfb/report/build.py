"""Building a report: :func:`build_report` checks its inputs (:mod:`nnfb.report.checks`), then puts together the
summary, debrief, settings and expert ranges (:mod:`nnfb.report.parts`), with the command line that makes the
report again (:mod:`nnfb.report.command`).

:func:`feedback_in_chunks` generates the feedback a report covers in chunks of strokes (for a progress bar).
"""

from __future__ import annotations

from collections.abc import Callable, Iterable
from datetime import datetime
from typing import Any

import numpy as np

from nnfb.bundle import ModelBundle
from nnfb.data import StrokeTable
from nnfb.errors import InputError
from nnfb.feedback import check_session, generate_feedback
from nnfb.methods import METHODS
from nnfb.report.checks import HistoryItem, check_date, check_decisions, check_run, check_scope, session_point
from nnfb.report.command import source_warnings
from nnfb.report.inputs import MAX_NOTE, PRIMARY_METHOD, ReportSource, StrokeDecision, text_input
from nnfb.report.model import Report
from nnfb.report.parts import build_debrief, build_expert_ranges, build_settings, build_strokes_frame, build_summary
from nnfb.results import FeedbackRun
from nnfb.shift import session_fit_warnings
from nnfb.text import names_text, quote

DEFAULT_CHUNK_SIZE = 100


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
            f"Reference table {quote(training.name)} has features {names_text(training.feature_names)}, but the model "
            f"expects {names_text(bundle.feature_names)}; give the table the model was trained on."
        )
    if training is not None and not training.has_labels:
        raise InputError(f"Reference table {quote(training.name)} has no 'label' column; expert ranges need labels.")
    groups = check_scope(session, all_sessions)
    check_run(bundle, session, run)
    note = text_input(note, "The educator's note", MAX_NOTE)
    session_date = check_date(session_date)
    points = tuple(session_point(item) for item in history)
    methods = tuple(run.settings.get("methods") or dict.fromkeys(r.method for r in run.results))
    primary = PRIMARY_METHOD if PRIMARY_METHOD in methods else (methods[0] if methods else PRIMARY_METHOD)
    chosen = check_decisions(tuple(decisions), session, run, bundle.schema)
    kind = METHODS[primary].model_kind if primary in METHODS else "nn"
    kind = kind if kind in bundle.models else "nn"
    p_expert = bundle.expert_probability(session.X, kind=kind) if len(session) else np.empty(0)
    strokes = build_strokes_frame(session, p_expert)
    scope = "trainee" if all_sessions else "session"
    settings, constraints_ranges = build_settings(
        bundle, session, run, training, primary, methods, scope, groups, source
    )
    ranges = build_expert_ranges(bundle, constraints_ranges)
    summary = build_summary(session, run, p_expert, primary, methods, bundle.schema, title, generated_at, scope, groups)
    debrief = build_debrief(summary, run, primary, ranges, chosen, points, note, session_date)
    notes = (*run.warnings, *session.warnings, *source_warnings(settings), *session_fit_warnings(bundle, session))
    warnings = tuple(dict.fromkeys(notes))
    return Report(
        summary,
        tuple(run.results),
        settings,
        bundle.schema,
        strokes,
        session.X,
        ranges,
        warnings,
        training,
        debrief,
        chosen,
        tuple(sorted(bundle.integer_features)),
    )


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
