"""Rendering a report: the HTML page and the one-page debrief (Jinja2 templates, autoescaped), and
:func:`render_report`, the one entry point.

The page is ``templates/report.html.j2`` with the stylesheets ``templates/report.css`` and ``debrief.css``
inlined; the debrief (its first page) is ``_debrief.html.j2``, which ``debrief.html.j2`` also lays out alone. All
are package data loaded through :class:`jinja2.PackageLoader`. plotly.js is inlined once; the
Content-Security-Policy lists the SHA-256 of every script of the page, so nothing else runs and nothing is fetched.
The debrief page has no script at all.
"""

from __future__ import annotations

import base64
import functools
import hashlib
import re
from collections.abc import Callable

import jinja2
import numpy as np
import plotly.graph_objects as go
import plotly.offline
from markupsafe import Markup

from nnfb.data import NOVICE
from nnfb.errors import InputError
from nnfb.plots.session import feature_ranges, probability_timeline
from nnfb.report.model import Report
from nnfb.report.page import page_view
from nnfb.report.page_debrief import debrief_view
from nnfb.report.page_words import band_label
from nnfb.report.tabular import report_to_csv, report_to_json
from nnfb.results import NOVICE_THRESHOLD
from nnfb.text import quote

FORMATS = ("html", "csv", "json")  # file formats, from the extension; "debrief" (HTML too) is render_report's fourth
TEMPLATE = "report.html.j2"
DEBRIEF_TEMPLATE = "debrief.html.j2"
_DEBRIEF_CSP = (
    "default-src 'none'; style-src 'unsafe-inline'; img-src data:; font-src data:; connect-src 'none'; "
    "base-uri 'none'; form-action 'none'; object-src 'none'"
)

# Plotly sizes charts to the screen; before printing, fit them to the paper width and restore them afterwards.
_PRINT_SCRIPT = (
    "(function(){function each(f){if(!window.Plotly)return;"
    "document.querySelectorAll('.js-plotly-plot').forEach(f);}"
    "window.addEventListener('beforeprint',function(){each(function(d){Plotly.relayout(d,{width:680});});});"
    "window.addEventListener('afterprint',function(){each(function(d){Plotly.relayout(d,{width:null,autosize:true});"
    "Plotly.Plots.resize(d);});});})();"
)


@functools.cache
def _environment() -> jinja2.Environment:
    return jinja2.Environment(
        loader=jinja2.PackageLoader("nnfb.report", "templates"),
        autoescape=True,
        undefined=jinja2.StrictUndefined,
        trim_blocks=True,
        lstrip_blocks=True,
        keep_trailing_newline=True,
    )


def report_to_html(report: Report, *, include_plotlyjs: bool = True) -> str:
    """A self-contained HTML page: the one-page debrief, summary, outcomes, advice, charts, per-stroke table and
    settings.

    plotly.js is inlined once (``include_plotlyjs=False`` leaves it out, for embedding in a page that already
    loads it). Every user-supplied text is escaped; the Content-Security-Policy lists the hashes of the page's own
    scripts, so nothing else can run and nothing is fetched from the network.
    """
    figures = {name: _figure_html(fig, name) for name, fig in report_figures(report).items()}
    scripts = ([plotly.offline.get_plotlyjs()] if include_plotlyjs else []) + [_PRINT_SCRIPT]
    # Only the figure snippets plotly wrote contain <script>; user text is escaped, so it cannot add any.
    inline = [code for fragment in figures.values() for code in _inline_scripts(fragment)]
    hashes = dict.fromkeys(_script_hash(code) for code in (*scripts, *inline))
    csp = (
        "default-src 'none'; script-src "
        + " ".join(f"'{h}'" for h in hashes)
        + "; style-src 'unsafe-inline'; img-src data: blob:; font-src data:; connect-src 'none'; "
        "base-uri 'none'; form-action 'none'; object-src 'none'"
    )
    # Markup: these are made here (constants, base64 digests, plotly's own output), never from the data.
    return (
        _environment()
        .get_template(TEMPLATE)
        .render(
            page=page_view(report),
            csp=Markup(csp),
            scripts=[Markup(code) for code in scripts],
            figures={name: Markup(fragment) for name, fragment in figures.items()},
        )
    )


def report_to_debrief_html(report: Report) -> str:
    """The one-page debrief alone: an HTML page that prints on one A4 or Letter page, with the educator's note as
    an editable field that prints. No script, nothing fetched; every text escaped."""
    return _environment().get_template(DEBRIEF_TEMPLATE).render(d=debrief_view(report), csp=Markup(_DEBRIEF_CSP))


def render_report(report: Report, fmt: str) -> str:
    """The report as ``html``, ``csv`` or ``json`` text, or its one-page ``debrief`` (HTML)."""
    writers: dict[str, Callable[[Report], str]] = {
        "html": report_to_html,
        "csv": report_to_csv,
        "json": report_to_json,
        "debrief": report_to_debrief_html,
    }
    if fmt not in writers:
        raise InputError(f"Unknown report format {quote(fmt)}; choose html, csv, json or debrief.")
    return writers[fmt](report)


def format_for_path(path: str) -> str:
    """``report.html`` → ``html``; raises InputError for any other extension."""
    suffix = path.rsplit(".", 1)[-1].lower() if "." in path.rsplit("/", 1)[-1] else ""
    if suffix == "htm":
        suffix = "html"
    if suffix not in FORMATS:
        raise InputError(
            f"Cannot tell the report format from {quote(path)}; end the file name with .html, .csv or .json."
        )
    return suffix


def report_figures(report: Report) -> dict[str, go.Figure]:
    """The report's charts, ``{"timeline": ..., "ranges": ...}``: the confidence per stroke over the session, and
    every metric against the run's applied advice range (shaded, labelled as the experts' range or the allowed
    range). The dashboard's Report page shows the same figures."""
    strokes = report.strokes
    times = strokes["time"].to_numpy(dtype=float)
    timeline = probability_timeline(
        strokes["p_expert"].to_numpy(dtype=float),
        stroke_ids=strokes["stroke"].tolist(),
        times=times if times.size and np.isfinite(times).all() else None,
        threshold=NOVICE_THRESHOLD,
    )
    session_X = report.values
    if report.reference is not None and report.reference.labels is not None:
        ref_X, ref_y = report.reference.X, report.reference.labels
    else:  # no reference table: no expert median line (the band is the run's own range)
        ref_X, ref_y = session_X, np.full(len(session_X), NOVICE)
    band = None
    if len(report.expert_ranges) == len(report.feature_names):
        band = ([r.lower for r in report.expert_ranges], [r.upper for r in report.expert_ranges])
    ranges = feature_ranges(
        session_X,
        ref_X,
        ref_y,
        report.schema,
        stroke_ids=strokes["stroke"].tolist(),
        band=band,
        band_label=band_label(report),
    )
    return {"timeline": timeline, "ranges": ranges}


def _figure_html(fig: go.Figure, name: str) -> str:
    fig.update_layout(autosize=True, width=None)
    return str(
        fig.to_html(
            full_html=False,
            include_plotlyjs=False,
            div_id=f"nnfb-{name}",
            config={"displaylogo": False, "responsive": True, "modeBarButtonsToRemove": ["sendDataToCloud"]},
        )
    )


def _inline_scripts(fragment: str) -> list[str]:
    return re.findall(r"<script[^>]*>(.*?)</script>", fragment, flags=re.DOTALL)


def _script_hash(code: str) -> str:
    return "sha256-" + base64.b64encode(hashlib.sha256(code.encode("utf-8")).digest()).decode("ascii")
