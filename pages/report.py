"""Report: the report of one session — its one-page debrief, outcomes, charts and strokes — and the downloads
(the self-contained HTML report, the debrief alone, CSV for spreadsheets, JSON for other tools).

Every text from the data (ids, feature names, notes) goes to the screen through ``st.text``, dataframe cells,
widget options or ``st.code``: never through Markdown.
"""

from __future__ import annotations

import re
from dataclasses import replace

import pandas as pd
import streamlit as st
import streamlit.components.v1 as components

from nnfb import (
    MAX_NOTE,
    InputError,
    ReportSource,
    SessionPoint,
    build_report,
    render_report,
    report_figures,
    select_sessions,
    stroke_table,
    table_sessions,
)
from ui import library
from ui.cache import feedback_for
from ui.config import OPENED, plain_method
from ui.decisions import report_decisions
from ui.figures import show_figure
from ui.frame import review_context
from ui.keys import Keys
from ui.widgets import session_picker, show_table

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

ctx = review_context()
st.title("Report")
session_picker(ctx)
st.text(f"{ctx.session_label} · {len(ctx.session):,} strokes · model: {ctx.source_label}")

# -- which session: the one picked, or every session of its trainee in the file ---------------------------------
groups = ctx.groups
picked = groups[ctx.pick] if groups else None
siblings = [g for g in groups if picked is not None and g.participant == picked.participant]
all_sessions = False
if len(siblings) > 1:
    all_sessions = st.toggle(
        f"All {len(siblings)} sessions of this trainee in the file, together",
        key=ALL_SESSIONS,
        help="One report about the trainee's sessions in this file (it says so and lists them); off: the session "
        "picked above.",
    )
table = ctx.session
if all_sessions and ctx.session_file is not None:
    table = select_sessions(ctx.session_file, participant=picked.participant, all_sessions=True)
sub = replace(ctx, session=table, session_key=table.fingerprint)

# -- what goes into the report ----------------------------------------------------------------------------------
include = st.toggle(
    "Include the other methods",
    value=True,
    key="report.baselines",
    disabled=not ctx.methods,
    help="The methods picked in the sidebar get a column each in the stroke table and a row each in the CSV.",
)
methods = ["nnfb", *ctx.methods] if include else ["nnfb"]
st.text("Methods in the report: " + ", ".join(plain_method(m) for m in methods))
note = st.text_area(
    "Educator's note (printed on the debrief)",
    key="report.note",
    max_chars=MAX_NOTE,
    placeholder="What to work on before the next session…",
    help="Plain text. It is printed in the debrief's note box; the downloaded page lets you edit it again.",
)

# The trainee's earlier sessions in the library, rated by this model, give the debrief its trend.
participants = {g.participant for g in table_sessions(table)}
history: list[SessionPoint] = []
session_date = None
if len(participants) == 1 and None not in participants:
    participant = next(iter(participants))
    current = {g.session for g in table_sessions(table)}
    try:
        stored = library.list_sessions(trainee=participant)
        ratings = library.model_ratings(stored, ctx.bundle)
    except InputError:
        stored, ratings = [], {}
    mine = [i for i, s in enumerate(stored) if s.session in current]
    cut = mine[0] if mine else len(stored)
    if mine and not all_sessions:
        session_date = stored[mine[0]].date
    history = [SessionPoint(s.session, s.date, ratings[s.id][0]) for s in stored[:cut] if s.id in ratings]

# The educator's decisions kept in the library, at the rows of the reported table.
decisions = report_decisions(ctx, siblings if all_sessions else None, methods)

# Name the model as the command line would get it: the training table with the same subset and seed.
model = ctx.model_source
source = ReportSource(
    training=model.training_name,
    train_rows=model.limit,
    model_seed=model.seed,
    session=ctx.session_source or ctx.session.name,
    # A session opened from the library may come from a file that holds several: name it, as --participant and
    # --session-id do.
    picked=len(groups) > 1 or st.session_state.get(Keys.SESSION) == OPENED,
)

# Each method is computed (and cached) on its own, so the bar moves method by method; the merged call below is
# then served from the cache.
progress = st.progress(0.0, text="Generating feedback…")
for i, method in enumerate(methods):
    progress.progress(i / len(methods), text=f"Generating feedback with {plain_method(method)}…")
    feedback_for(sub, [method])
progress.empty()
run = feedback_for(sub, methods)
try:
    report = build_report(
        ctx.bundle,
        table,
        run,
        ctx.training,
        all_sessions=all_sessions,
        history=history,
        note=note,
        decisions=decisions,
        source=source,
        session_date=session_date,
    )
except InputError as err:
    st.error("This report cannot be made:", icon=":material/error:")
    st.text(str(err))  # the message may quote ids from the data: text, never Markdown
    st.stop()
summary, debrief = report.summary, report.debrief

# -- downloads (each file is made when its button is pressed) -----------------------------------------------------
stem = "nnfb_report_" + re.sub(
    r"[^A-Za-z0-9_.-]+", "_", "_".join(summary.sessions or summary.participants or (summary.session_name,))
)[:80].strip("_.")
st.subheader("Download")
for column, (fmt, label, suffix, mime, icon, tip) in zip(st.columns(len(DOWNLOADS)), DOWNLOADS, strict=True):
    column.download_button(
        label,
        lambda fmt=fmt: render_report(report, fmt),
        file_name=f"{stem}{suffix}",
        mime=mime,
        key=f"report.download_{fmt}",
        icon=icon,
        help=tip,
        use_container_width=True,
    )
st.caption(
    "The HTML report includes plotly.js (about 5 MB), so it opens without a network; its first printed page is "
    "the debrief. The debrief alone is a small page without scripts."
)

# -- preview ------------------------------------------------------------------------------------------------------
st.subheader("Debrief")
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
if debrief and debrief.coaching:
    show_table(
        pd.DataFrame(
            [
                {
                    "coaching point": f"{c.direction.capitalize()} {ctx.bundle.schema[c.feature].label}",
                    "target range": ""
                    if c.range is None
                    else f"{c.range.lower:.4g}–{c.range.upper:.4g} {c.range.unit}",
                    "novice strokes": f"{c.count} ({c.share:.0%})",
                    "example stroke": c.example_stroke,
                    "its suggestion": c.example_message,
                }
                for c in debrief.coaching
            ]
        ),
        key="report.coaching",
        column_config={"its suggestion": st.column_config.TextColumn(width="large")},
    )
elif summary.n_searched:
    st.warning("No change within the allowed ranges helps the novice strokes; see the drivers in the stroke table.")
else:
    st.info("No stroke of this session is rated novice: no feedback needed.")
if summary.scope == "trainee":
    show_table(
        pd.DataFrame([s.to_dict() for s in summary.session_list])[
            ["participant", "session", "n_strokes", "novice_share"]
        ],
        key="report.sessions",
        column_config={"novice_share": st.column_config.NumberColumn("rated novice", format="percent")},
    )

st.subheader("Do the suggestions reach expert?")
show_table(
    pd.DataFrame(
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
            for o in summary.outcomes
        ]
    ),
    key="report.outcomes",
)

figures = report_figures(report)
show_figure(figures["timeline"], key="report.timeline")
show_figure(figures["ranges"], key="report.ranges")

st.subheader("Every stroke (as in the HTML report)")
show_table(stroke_table(report), key="report.table")
if report.decisions:
    st.caption(
        f"{len(report.decisions)} educator decision(s) from the session library are in the report; an "
        "edited suggestion is marked as the educator's, not a method's."
    )

with st.expander("Settings recorded in the report (to reproduce it)"):
    st.code(report.settings["command"], language="bash")
    st.json({k: report.settings.get(k) for k in RECORDED})
for warning in report.warnings:
    st.text(f"Note: {warning}")

if st.toggle(
    "Show the HTML report as it will look",
    key="report.show_html",
    help="Renders the downloadable file below (a few MB; it may take a moment).",
):
    components.html(render_report(report, "html"), height=900, scrolling=True)
