"""Session feedback reports: what a debrief needs, as self-contained HTML, a one-page debrief, CSV or JSON.

:func:`build_report` turns a model bundle, one session and a :class:`~nnfb.results.FeedbackRun` into a
:class:`Report` (a summary with the outcome counts per method, the one-page :class:`Debrief`, one record per
stroke and method, the educator's decisions, the settings and the command that reproduce it). A table holding
several sessions is refused unless all sessions of its one trainee are asked for; :func:`select_sessions` picks
one. :func:`render_report` writes it; none of the outputs fetches or executes anything when opened:

* ``html`` (:func:`report_to_html`) — one HTML file from a Jinja2 template with autoescaping: the debrief on its
  first printed page, then the summary, charts, the per-stroke table and the settings; plotly.js inlined once (no
  CDN, fonts or images), a print stylesheet, every user-supplied text escaped and a Content-Security-Policy that
  allows only the page's own scripts (by hash).
* ``debrief`` (:func:`report_to_debrief_html`) — the debrief alone, an HTML page without scripts that prints on
  one A4 or Letter page, with the educator's note as an editable field.
* ``csv`` (:func:`report_to_csv`) — one row per (stroke, method), with the educator's decision on that row's
  suggestion; spreadsheet formula injection neutralised by :func:`nnfb.export.frame_to_csv`.
  :func:`records_from_csv` reads it back into the JSON records, :func:`decisions_from_csv` into the decisions.
* ``json`` (:func:`report_to_json`) — ``{"format": "nnfb-report", "format_version": 2, "summary", "debrief",
  "settings", "expert_ranges", "strokes", "records", "decisions", "warnings"}`` where ``records`` are exactly the
  records of ``python -m nnfb feedback --format json`` (see :data:`JSON_LAYOUT`).

Layout: ``inputs`` (what the caller gives: decisions, earlier sessions, the source), ``model`` (the frozen report
records), ``sessions`` (the sessions of a table), ``build`` (building a report, chunked feedback) with ``checks``
(its input checks), ``parts`` (summary, settings, ranges, debrief) and ``command`` (the command that makes it
again), ``tabular`` (JSON and CSV), ``page_views`` / ``page_words`` / ``page`` / ``page_debrief`` (the HTML
pages' records, shared wording, report page and debrief) and ``render`` (the templates and :func:`render_report`).
"""

from nnfb.report.build import DEFAULT_CHUNK_SIZE, build_report, feedback_in_chunks
from nnfb.report.command import reproduce_command
from nnfb.report.inputs import (
    DECISION_ACTIONS,
    MAX_NOTE,
    PRIMARY_METHOD,
    ReportSource,
    SessionPoint,
    StrokeDecision,
)
from nnfb.report.model import (
    OUTCOME_WORDS,
    REPORT_FORMAT,
    REPORT_FORMAT_VERSION,
    Advice,
    CoachingPoint,
    Debrief,
    ExpertRange,
    OutcomeCounts,
    Report,
    ReportSummary,
    SessionInfo,
)
from nnfb.report.page import stroke_table
from nnfb.report.parts import outcome_counts
from nnfb.report.render import (
    FORMATS,
    format_for_path,
    render_report,
    report_figures,
    report_to_debrief_html,
    report_to_html,
)
from nnfb.report.sessions import SessionGroup, select_sessions, table_sessions
from nnfb.report.tabular import (
    CSV_COLUMNS,
    JSON_LAYOUT,
    decisions_from_csv,
    records_from_csv,
    report_to_csv,
    report_to_frame,
    report_to_json,
)

__all__ = [
    "CSV_COLUMNS",
    "DECISION_ACTIONS",
    "DEFAULT_CHUNK_SIZE",
    "FORMATS",
    "JSON_LAYOUT",
    "MAX_NOTE",
    "OUTCOME_WORDS",
    "PRIMARY_METHOD",
    "REPORT_FORMAT",
    "REPORT_FORMAT_VERSION",
    "Advice",
    "CoachingPoint",
    "Debrief",
    "ExpertRange",
    "OutcomeCounts",
    "Report",
    "ReportSource",
    "ReportSummary",
    "SessionGroup",
    "SessionInfo",
    "SessionPoint",
    "StrokeDecision",
    "build_report",
    "decisions_from_csv",
    "feedback_in_chunks",
    "format_for_path",
    "outcome_counts",
    "records_from_csv",
    "render_report",
    "report_figures",
    "report_to_csv",
    "report_to_debrief_html",
    "report_to_frame",
    "report_to_html",
    "report_to_json",
    "reproduce_command",
    "select_sessions",
    "stroke_table",
    "table_sessions",
]
