"""Report: the report of one session — its one-page debrief, outcomes, charts and strokes — and the downloads
(the self-contained HTML report, the debrief alone, CSV for spreadsheets, JSON for other tools). The parts:
:mod:`ui.report`, whose rule this page keeps too: text from the data never goes to the screen through Markdown.
"""

from __future__ import annotations

import streamlit as st
import streamlit.components.v1 as components

from nnfb import MAX_NOTE, render_report, report_figures, stroke_table
from ui.config import plain_method
from ui.figures import show_figure
from ui.frame import review_context
from ui.report import (
    RECORDED,
    coaching_frame,
    debrief_cards,
    download_buttons,
    make_report,
    note_key,
    outcomes_frame,
    report_scope,
    sessions_frame,
)
from ui.widgets import count_text, session_picker, show_table, strokes_text

ctx = review_context()
st.title("Report")
session_picker(ctx)
st.text(f"{ctx.session_label} · {strokes_text(len(ctx.session))} · model: {ctx.source_label}")

# -- what goes into the report: which session(s), which methods, the educator's note ------------------------------
sub, siblings, all_sessions = report_scope(ctx)
include = st.toggle(
    "Include the other methods",
    value=True,
    key="report.baselines",
    persist_state="session",
    disabled=not ctx.methods,
    help="The methods picked in the sidebar get a column each in the stroke table and a row each in the CSV.",
)
methods = ["nnfb", *ctx.methods] if include else ["nnfb"]
st.text("Methods in the report: " + ", ".join(plain_method(m) for m in methods))
note = st.text_area(
    "Educator's note (printed on the debrief)",
    key=note_key(sub),  # each session (or trainee report) its own note, kept while the educator visits other pages
    persist_state="session",
    max_chars=MAX_NOTE,
    placeholder="What to work on before the next session…",
    help="Plain text. It is printed in the debrief's note box; the downloaded page lets you edit it again.",
)
report = make_report(ctx, sub, methods, siblings, all_sessions, note)
summary, debrief = report.summary, report.debrief

# -- downloads ----------------------------------------------------------------------------------------------------
st.subheader("Download")
download_buttons(report)
st.caption(
    "The HTML report includes plotly.js (about 5 MB), so it opens without a network; its first printed page is "
    "the debrief. The debrief alone is a small page without scripts."
)

# -- preview ------------------------------------------------------------------------------------------------------
st.subheader("Debrief")
debrief_cards(report)
if debrief and debrief.coaching:
    show_table(
        coaching_frame(ctx, report),
        key="report.coaching",
        column_config={"its suggestion": st.column_config.TextColumn(width="large")},
    )
elif summary.n_searched:
    st.warning("No change within the allowed ranges helps the novice strokes; see the drivers in the stroke table.")
else:
    st.info("No stroke of this session is rated novice: no feedback needed.")
if summary.scope == "trainee":
    show_table(
        sessions_frame(report),
        key="report.sessions",
        column_config={"novice_share": st.column_config.NumberColumn("rated novice", format="percent")},
    )

st.subheader("Do the suggestions reach expert?")
show_table(outcomes_frame(report), key="report.outcomes")
figures = report_figures(report)
show_figure(figures["timeline"], key="report.timeline")
show_figure(figures["ranges"], key="report.ranges")

st.subheader("Every stroke (as in the HTML report)")
show_table(stroke_table(report), key="report.table")
if report.decisions:
    st.caption(
        f"{count_text(len(report.decisions), 'educator decision')} from the session library are in the report; an "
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
