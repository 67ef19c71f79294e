"""Raw log: upload a simulator's raw log (time, x, y, z, force, drill, ...), see its drill path with every stroke
coloured by how expert-like the model finds it, and each stroke's feedback."""

from __future__ import annotations

from pathlib import Path

import streamlit as st

from nnfb import NOVICE_THRESHOLD
from ui.figures import show_figure
from ui.frame import page_context
from ui.raw import (
    SAMPLE_KEY,
    SESSION_KEY,
    UPLOAD_KEY,
    InputError,
    chosen_log,
    extraction_log,
    feedback_frame,
    figure,
    forget_upload,
    kept_upload,
    model_problem,
    rate,
    read_log,
    sample_logs,
    session_groups,
    show_text,
)
from ui.widgets import CONFIDENCE, CONFIDENCE_HELP, plain_caption

ctx = page_context()
st.title("Raw log")
st.caption(
    "A raw simulator log has one row per sample of the drill tip: time (s), x, y, z (mm) and optionally force (N), "
    "drill (on/off), participant and session. It is cut into strokes at pauses, drill on/off and abrupt changes of "
    "direction; each stroke's six metrics are rated by the model and novice strokes get NNFB's suggestion."
)
problem = model_problem(ctx.bundle)
if problem is not None:  # said before a log is picked: none of its strokes could be rated
    show_text("info", problem)
    st.stop()
upload_col, sample_col = st.columns([3, 2], vertical_alignment="bottom")
returning = UPLOAD_KEY not in st.session_state  # the uploader had no state: the educator comes from another page
upload = upload_col.file_uploader(
    "Raw log (CSV)",
    type=["csv", "txt"],
    key=UPLOAD_KEY,
    help="Columns: time, x, y, z, and optionally force (or force_x, force_y, force_z), "
    "drill, participant, session and context columns such as magnification.",
)
kept = kept_upload(upload, returning)
samples = sample_logs()
sample = sample_col.selectbox(
    "…or a sample log",
    samples,
    index=None,
    key=SAMPLE_KEY,
    persist_state="session",  # still chosen when the educator comes back from another page
    placeholder="Choose a sample log",
    disabled=upload is not None or kept is not None,
)
if kept is not None:
    note_col, forget_col = st.columns([3, 2], vertical_alignment="center")
    plain_caption(
        f"Showing {kept[1]}, uploaded before; upload another log to replace it.", [kept[1]], container=note_col
    )
    forget_col.button("Remove it", key="raw.forget", on_click=forget_upload, icon=":material/close:")
chosen = chosen_log(upload, sample, kept)
if chosen is None:
    st.info("Upload a raw log, or choose one of the sample logs, to see its strokes.")
    st.stop()
raw, name = chosen
try:
    with st.spinner("Cutting the log into strokes…"):
        extraction = read_log(raw, name, ctx.bundle)
except InputError as err:
    show_text("error", str(err))
    st.stop()
for warning in extraction.warnings:
    show_text("warning", warning)

groups = session_groups(extraction)
if len(groups) > 1:
    labels = [label for label, _ in groups]
    picked = st.selectbox("Session of the log", labels, key=SESSION_KEY)
    rows = dict(groups)[picked]
else:
    picked, rows = groups[0]
with st.spinner("Rating the strokes and finding suggestions…"):
    p, run = rate(ctx, extraction)
novice = p[rows] < NOVICE_THRESHOLD
log = extraction_log(extraction)
plain_caption(
    f"{name} · {picked} · {len(log):,} samples at {extraction.sample_rate:.3g} Hz · model: {ctx.source_label}",
    [name, picked, ctx.source_label],
)
a, b, c = st.columns(3)
a.metric("Strokes found", f"{len(rows):,}")
b.metric("Rated novice", f"{int(novice.sum()):,}")
c.metric("Mean confidence", f"{p[rows].mean():.2f}", help=CONFIDENCE_HELP)

show_figure(figure(extraction, p, rows), key="raw.trajectory")
st.caption(
    "Red strokes are the ones the model rates novice, green expert-like; grey is the path between strokes. "
    "Hover over a stroke for its id and confidence."
)

st.subheader("Strokes and feedback")
table = feedback_frame(extraction, ctx.bundle, p, run, rows)
st.dataframe(
    table,
    hide_index=True,
    key="raw.table",
    column_config={
        CONFIDENCE: st.column_config.ProgressColumn(
            CONFIDENCE, min_value=0.0, max_value=1.0, format="%.2f", help=CONFIDENCE_HELP
        ),
        "NNFB suggestion": st.column_config.TextColumn("NNFB suggestion", width="large"),
        # as many decimals on every row ("12.56" and "12.793" stood one above the other)
        "start (s)": st.column_config.NumberColumn("start (s)", format="%.2f"),
        "end (s)": st.column_config.NumberColumn("end (s)", format="%.2f"),
    },
)
st.download_button(
    "Download the strokes (CSV)",
    extraction.to_csv(),
    file_name=f"{Path(name).stem}_strokes.csv",
    mime="text/csv",
    key="raw.download",
)
