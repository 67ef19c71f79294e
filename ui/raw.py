"""The Raw log page's logic: read an uploaded (or sample) raw simulator log against the model, cut it into strokes,
rate them and find NNFB's suggestion for each, and the frames and figure the page draws.

Everything expensive is cached: the segmentation by the log's bytes and the model's features, the feedback by the
strokes' fingerprint, the model and the settings.
"""

from __future__ import annotations

import hashlib
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
import pandas as pd
import streamlit as st

from nnfb import (
    NOVICE_THRESHOLD,
    FeedbackRun,
    InputError,
    ModelBundle,
    StrokeExtraction,
    StrokeTable,
    session_from_log,
)
from nnfb.plots.trajectory import trajectory_figure
from nnfb.trajectory import FEATURES as LOG_METRICS
from ui.cache import feedback_for
from ui.config import SAMPLE_DIR
from ui.context import ReviewContext, with_session
from ui.widgets import literal, markdown_safe, strokes_frame

if TYPE_CHECKING:
    import plotly.graph_objects as go

    from nnfb.trajectory.log import RawLog
    from ui.context import AppContext

RAW_DIR = SAMPLE_DIR / "raw"
UPLOAD_KEY = "raw.upload"
SAMPLE_KEY = "raw.sample"
SESSION_KEY = "raw.session"
KEPT_KEY = "_nnfb.raw_log"  # (bytes, name) of the last raw log uploaded, kept across pages (see kept_upload)


def kept_upload(upload: Any, returning: bool) -> tuple[bytes, str] | None:
    """The raw log uploaded before, to show while the uploader is empty because the educator left the page and came
    back (``returning``: the uploader had no state when this run began; Streamlit's uploader keeps nothing across
    pages), or ``None``. A new upload replaces it; removing the file from the uploader forgets it."""
    if upload is not None:
        st.session_state[KEPT_KEY] = (upload.getvalue(), upload.name)
        return None
    if not returning:
        st.session_state.pop(KEPT_KEY, None)
    return st.session_state.get(KEPT_KEY)


def forget_upload() -> None:
    """Forget the raw log kept across pages (a button's callback)."""
    st.session_state.pop(KEPT_KEY, None)


def sample_logs() -> list[str]:
    """The sample raw logs shipped in ``sample_data/raw`` (file names, without the true-boundary files)."""
    return sorted(p.name for p in RAW_DIR.glob("*.csv") if not p.name.endswith(".truth.csv"))


@st.cache_resource(max_entries=8, show_spinner=False)
def _extracted(
    digest: str, name: str, features: tuple[str, ...], _raw: bytes, _bundle: ModelBundle
) -> StrokeExtraction:
    return session_from_log(_raw, name=name, features=features, schema=_bundle.schema)


def model_problem(bundle: ModelBundle) -> str | None:
    """Why the model cannot rate the strokes cut from a raw log (it uses none of their metrics), or ``None``: the
    page says so before the educator picks a log."""
    if set(bundle.feature_names) & set(LOG_METRICS):
        return None
    return (
        "The current model was trained on other metrics ("
        + ", ".join(bundle.schema[f].label for f in bundle.feature_names)
        + ") than the strokes cut from a raw log have ("
        + ", ".join(f.replace("_", " ") for f in LOG_METRICS)
        + "). Choose training data with those metrics in the sidebar, such as a sample procedure."
    )


def read_log(raw: bytes, name: str, bundle: ModelBundle) -> StrokeExtraction:
    """The strokes of a raw log's bytes, checked against the model's metrics; raises :class:`InputError` (first,
    without reading the log, when the model uses none of the metrics a log's strokes have)."""
    problem = model_problem(bundle)
    if problem is not None:
        raise InputError(problem)
    digest = hashlib.sha256(raw).hexdigest()
    return _extracted(digest, name, tuple(bundle.feature_names), raw, bundle)


def chosen_log(upload: Any, sample: str | None, kept: tuple[bytes, str] | None = None) -> tuple[bytes, str] | None:
    """The bytes and name of the uploaded file, else of the one uploaded before (``kept``), else of the chosen
    sample log, else None."""
    if upload is not None:
        return upload.getvalue(), upload.name
    if kept is not None:
        return kept
    if sample:
        path = RAW_DIR / Path(sample).name
        return path.read_bytes(), path.name
    return None


def session_groups(extraction: StrokeExtraction) -> list[tuple[str, np.ndarray]]:
    """(label, rows of the stroke table) per session of the log, in order."""
    out: dict[str, list[int]] = {}
    for row, stroke in enumerate(extraction.strokes):
        label = " / ".join(v for v in (stroke.participant, stroke.session) if v) or "the log"
        out.setdefault(label, []).append(row)
    return [(label, np.asarray(rows, dtype=int)) for label, rows in out.items()]


def extraction_log(extraction: StrokeExtraction) -> RawLog:
    """The log the strokes were cut from (:func:`nnfb.session_from_log` always keeps it)."""
    if extraction.log is None:  # cannot happen for an extraction of read_log
        raise ValueError(f"The strokes of {extraction.table.name} come without their log.")
    return extraction.log


def rate(ctx: AppContext, extraction: StrokeExtraction) -> tuple[np.ndarray, FeedbackRun]:
    """The network's expert probability of every stroke and NNFB's suggestion for the novice ones (cached, with
    the settings every page uses)."""
    table = extraction.table
    p = ctx.bundle.expert_probability(table.X) if len(table) else np.zeros(0)
    novice = np.flatnonzero(p < NOVICE_THRESHOLD).tolist()
    run = feedback_for(_for_table(ctx, table), "nnfb", rows=novice)
    return p, run


def _for_table(ctx: AppContext, table: StrokeTable) -> ReviewContext:
    return with_session(ctx, table, session_key=table.fingerprint, session_label=table.name)


def feedback_frame(
    extraction: StrokeExtraction, bundle: ModelBundle, p: np.ndarray, run: FeedbackRun, rows: np.ndarray
) -> pd.DataFrame:
    """One row per stroke of ``rows``: id, the rating and NNFB's suggestion first (so that the suggestion is in view
    on a laptop screen, not behind a sideways scroll), then where it is in the log, the metrics, and last the
    participant and session (the same on every row of a session; the caption names them)."""
    frame = strokes_frame(extraction.table, bundle, p, rows)
    by_row = {r.row: r for r in run.results}
    strokes = [extraction.strokes[int(r)] for r in rows]
    place = frame.columns.get_loc("rated") + 1
    frame.insert(place, "NNFB suggestion", [by_row[int(r)].message if int(r) in by_row else "" for r in rows])
    if "time (s)" in frame.columns:
        frame = frame.drop(columns=["time (s)"])
    ids = [c for c in ("participant", "session") if c in frame.columns]
    frame = frame[[c for c in frame.columns if c not in ids] + ids]
    place = frame.columns.get_loc("NNFB suggestion") + 1
    frame.insert(place, "start (s)", [round(s.start_time, 3) for s in strokes])
    frame.insert(place + 1, "end (s)", [round(s.end_time, 3) for s in strokes])
    frame.insert(place + 2, "samples", [s.samples for s in strokes])
    return frame


def figure(extraction: StrokeExtraction, p: np.ndarray, rows: np.ndarray) -> go.Figure:
    """The trajectory of the session whose strokes are ``rows``, the strokes coloured by expert probability."""
    log = extraction_log(extraction)
    strokes = [extraction.strokes[int(r)] for r in rows]
    span = next(s for s in log.sessions if s.start <= strokes[0].start < s.stop)
    ids = extraction.table.stroke_ids()
    return trajectory_figure(
        log.position[span.start : span.stop],
        [(s.start - span.start, s.end - span.start) for s in strokes],
        p[rows],
        stroke_ids=[ids[int(r)] for r in rows],
    )


def show_text(kind: str, text: str) -> None:
    """A message box whose text may hold user strings: Markdown only when it cannot change them, else plain text
    under a short box."""
    box = {"error": st.error, "warning": st.warning, "info": st.info, "success": st.success}[kind]
    if markdown_safe(text):
        box(literal(text))
    else:
        box({"error": "The log was not read:", "warning": "Note on the log:"}.get(kind, "Note:"))
        st.text(text)


__all__ = [
    "InputError",
    "chosen_log",
    "model_problem",
    "extraction_log",
    "feedback_frame",
    "figure",
    "rate",
    "read_log",
    "sample_logs",
    "session_groups",
    "show_text",
]
