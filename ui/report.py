"""The Report page's parts: which session goes into the report (the one picked, or every session of its trainee in
the file), the trainee's earlier sessions that give the debrief its trend, the report itself, the downloads and the
preview of the debrief, outcomes, charts and strokes.

Every text from the data (ids, feature names, notes) goes to the screen through ``st.text``, dataframe cells,
widget options or ``st.code``: never through Markdown.
"""

from __future__ import annotations

import re
from dataclasses import replace
from functools import partial
from typing import Any

import pandas as pd
import streamlit as st

from nnfb import (
    InputError,
    Report,
    ReportSource,
    SessionPoint,
    StrokeTable,
    build_report,
    render_report,
    select_sessions,
    table_sessions,
)
from nnfb.report.sessions import SessionGroup
from ui import library
from ui.advice import span_text
from ui.cache import feedback_for
from ui.config import OPENED, plain_method
from ui.context import AppContext, ReviewContext
from ui.decisions import report_decisions
from ui.keys import Keys
from ui.progress import distinct_labels

DOWNLOADS = (  # (format, button, file suffix, MIME type, icon, help)
    (
        "html",
        "HTML report",
        ".html",
        "text/html",
        ":material/description:",
        "The whole report, the debrief first: opens offline in any browser and prints (the strokes on landscape pages).",
    ),
    (
        "debrief",
        "Debrief (one page)",
        "_debrief.html",
        "text/html",
        ":material/assignment:",
        "The debrief alone: a small page without scripts that prints on one A4 or Letter page, note box included.",
    ),
    (
        "csv",
        "CSV",
        ".csv",
        "text/csv",
        ":material/table:",
        "One row per stroke and method, with the educator's decisions, for spreadsheets.",
    ),
    (
        "json",
        "JSON",
        ".json",
        "application/json",
        ":material/data_object:",
        "Records (as 'python -m nnfb feedback' writes them), debrief, decisions and settings, for other tools.",
    ),
)
RECORDED = (
    "methods",
    "lambda",
    "epsilon",
    "max_changes",
    "advice_range",
    "expert_quantile",
    "bounds",
    "frozen",
    "effective_bounds",
    "random_state",
    "model_id",
    "nnfb_version",
    "source",
)
ALL_SESSIONS = "report.all_sessions"
NOTE = "report.note"  # prefix of the educator's note of each reported table (see note_key)


def report_scope(ctx: ReviewContext) -> tuple[ReviewContext, list[SessionGroup], bool]:
    """The context of the reported table (the session picked, or with the toggle every session of its trainee in
    the file), the trainee's sessions in the file, and whether the report covers all of them."""
    groups = ctx.groups
    picked = groups[ctx.pick] if groups else None
    siblings = [g for g in groups if picked is not None and g.participant == picked.participant]
    all_sessions = False
    if len(siblings) > 1:
        all_sessions = st.toggle(
            f"All {len(siblings)} sessions of this trainee in the file, together",
            key=ALL_SESSIONS,
            persist_state="session",
            help="One report about the trainee's sessions in this file (it says so and lists them); off: the "
            "session picked above.",
        )
    table = ctx.session
    if all_sessions and ctx.session_file is not None and picked is not None:
        table = select_sessions(ctx.session_file, participant=picked.participant, all_sessions=True)
    return replace(ctx, session=table, session_key=table.fingerprint), siblings, all_sessions


def note_key(sub: ReviewContext) -> str:
    """The key of the educator's note for the reported table (one session, or all of a trainee's in the file): a
    note written for one session is never printed on the debrief of the next one opened."""
    return f"{NOTE}.{sub.session_key}"


def trainee_history(ctx: AppContext, table: StrokeTable, all_sessions: bool) -> tuple[list[SessionPoint], str | None]:
    """The trainee's earlier sessions in the library, rated by this model (the debrief's trend), and the date the
    library records for the reported session (``None`` for several sessions or an unknown one)."""
    participants = {g.participant for g in table_sessions(table)}
    if len(participants) != 1 or None in participants:
        return [], None
    participant = next(iter(participants))
    current = {g.session for g in table_sessions(table)}
    try:
        stored = library.list_sessions(trainee=participant)
        ratings = library.model_ratings(stored, ctx.bundle)
    except InputError:
        stored, ratings = [], {}
    mine = [i for i, s in enumerate(stored) if s.session in current]
    cut = mine[0] if mine else len(stored)
    session_date = stored[mine[0]].date if mine and not all_sessions else None
    names = dict(zip([s.id for s in stored], distinct_labels(stored), strict=True))  # as the Progress page names them
    return [SessionPoint(names[s.id], s.date, ratings[s.id][0]) for s in stored[:cut] if s.id in ratings], session_date


def report_source(ctx: ReviewContext) -> ReportSource:
    """The model as the command line would get it again: the training table with the same subset and seed."""
    model = ctx.model_source
    return ReportSource(
        training=model.training_name,
        train_rows=model.limit,
        model_seed=model.seed,
        schema=model.schema,
        schema_unnamed=model.schema_unnamed,
        session=ctx.session_source or ctx.session.name,
        # A session opened from the library may come from a file that holds several: name it, as --participant and
        # --session-id do.
        picked=len(ctx.groups) > 1 or st.session_state.get(Keys.SESSION) == OPENED,
    )


def progress_text(method: str, max_changes: int) -> str:
    """What the report's progress bar says while ``method`` runs; the forest's exact search (ILP) solves an integer
    program per stroke, which HiGHS takes seconds for from C = 3 on (README, "Command line"): it says so."""
    slow = method == "ilp" and max_changes >= 3
    hint = " — an integer program per stroke at C ≥ 3, seconds a stroke" if slow else ""
    return f"Generating feedback with {plain_method(method)}…{hint}"


def make_report(
    ctx: ReviewContext,
    sub: ReviewContext,
    methods: list[str],
    siblings: list[SessionGroup],
    all_sessions: bool,
    note: str,
) -> Report:
    """The report of ``methods`` on ``sub``'s table, with a progress bar method by method; on an input error it
    says so and the page stops."""
    table = sub.session
    history, session_date = trainee_history(ctx, table, all_sessions)
    decisions = report_decisions(ctx, siblings if all_sessions else None, methods)
    # Each method is computed (and cached) on its own, so the bar moves method by method; the merged call below
    # is then served from the cache.
    progress = st.progress(0.0, text="Generating feedback…")
    for i, method in enumerate(methods):
        progress.progress(i / len(methods), text=progress_text(method, ctx.settings.max_changes))
        feedback_for(sub, [method])
    progress.empty()
    run = feedback_for(sub, methods)
    try:
        return build_report(
            ctx.bundle,
            table,
            run,
            ctx.training,
            all_sessions=all_sessions,
            history=history,
            note=note,
            decisions=decisions,
            source=report_source(ctx),
            session_date=session_date,
        )
    except InputError as err:
        st.error("This report cannot be made:", icon=":material/error:")
        st.text(str(err))  # the message may quote ids from the data: text, never Markdown
        st.stop()


def file_stem(report: Report) -> str:
    """The downloads' file name without suffix: ``nnfb_report_<sessions>``, safe on every file system. Letters and
    digits of every script are kept (a session named in Arabic or Greek is named so); anything else — separators,
    controls, direction marks, runs of dots — becomes ``_``."""
    summary = report.summary
    names = "_".join(summary.sessions or summary.participants or (summary.session_name,))
    safe = re.sub(r"\.{2,}", "_", re.sub(r"[^\w.-]+", "_", names))
    return "nnfb_report_" + safe[:80].strip("_.")


def download_buttons(report: Report) -> None:
    """One download button per format; each file is made when its button is pressed."""
    stem = file_stem(report)
    for column, (fmt, label, suffix, mime, icon, tip) in zip(st.columns(len(DOWNLOADS)), DOWNLOADS, strict=True):
        column.download_button(
            label,
            partial(render_report, report, fmt),  # made when the button is pressed
            file_name=f"{stem}{suffix}",
            mime=mime,
            key=f"report.download_{fmt}",
            icon=icon,
            help=tip,
            use_container_width=True,
        )


def coaching_frame(ctx: AppContext, report: Report) -> pd.DataFrame:
    """The debrief's coaching points as a table: the change, the experts' range (rounded as the sentences and the
    printed debrief round it), how often, an example."""
    return pd.DataFrame(
        [
            {
                "coaching point": f"{c.direction.capitalize()} {ctx.bundle.schema[c.feature].label}",
                "target range": ""
                if c.range is None
                else span_text(
                    ctx.bundle, c.feature, c.range.lower, c.range.upper, c.range.experts[1] - c.range.experts[0]
                ),
                "novice strokes": f"{c.count} ({c.share:.0%})",
                "example stroke": c.example_stroke,
                "its suggestion": c.example_message,
            }
            for c in (report.debrief.coaching if report.debrief is not None else ())
        ]
    )


def outcomes_frame(report: Report) -> pd.DataFrame:
    """Per method: how many of its suggestions reach expert, and why the others do not."""
    return pd.DataFrame(
        [
            {
                "method": plain_method(o.method),
                "novice strokes": o.n_searched,
                "reach expert": o.reached,
                "do not": o.not_reaching,
                "not reached": o.not_reached,
                "smaller change preferred": o.smaller_preferred,
                "no change possible": o.no_change,
            }
            for o in report.summary.outcomes
        ]
    )


def debrief_cards(report: Report) -> None:
    """The debrief's numbers: strokes, the novice share against the previous session, suggestions that reach."""
    summary, debrief = report.summary, report.debrief
    st.text(summary.title)
    if summary.scope == "trainee":
        st.text(f"All {len(summary.session_list)} sessions of this trainee, together.")
    cards = st.columns(4)
    previous = debrief.previous if debrief else None
    cards[0].metric("Strokes", f"{summary.n_strokes:,}")
    cards[1].metric(
        "Rated novice",
        f"{summary.novice_share:.0%}",
        delta=None if previous is None else f"{(summary.novice_share - previous.novice_share) * 100:+.0f} points",
        delta_color="inverse",
        help="Against the trainee's previous session in the library, rated by this model.",
    )
    if summary.n_searched:
        cards[2].metric("Suggestions that reach expert", f"{summary.n_reached} of {summary.n_searched}")
        cards[3].metric("Do not reach expert", f"{summary.n_searched - summary.n_reached}")


def sessions_frame(report: Report) -> pd.DataFrame:
    """The sessions a trainee report covers."""
    rows: list[dict[str, Any]] = [s.to_dict() for s in report.summary.session_list]
    return pd.DataFrame(rows)[["participant", "session", "n_strokes", "novice_share"]]
