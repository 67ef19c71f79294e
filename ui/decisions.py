"""The Stroke page's educator decision: accept, reject or edit a method's suggestion for the stroke, with a note.

Decisions are kept in the session library with the session (:func:`ui.library.record_decision`: one transaction,
with who — the logged-in educator once there is a login, "local" until then — and when). The latest decision of a
stroke is its current one; the Report page puts the current decisions in the report, and the panel offers every
decision of the session as CSV and JSON. An edit is the educator's own change, marked as the educator's advice,
never as a method's output.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import replace

import numpy as np
import streamlit as st

from nnfb import Decision, FeedbackResult, InputError, StrokeDecision, select_sessions
from nnfb.report.sessions import SessionGroup
from ui import library, library_models
from ui.config import plain_method
from ui.context import AppContext, ReviewContext
from ui.keys import Keys
from ui.widgets import column_title, count_text, format_feature, inline_text, input_format, input_value, whole_input

ACTIONS = {"accept": "Accept the suggestion", "reject": "Reject it", "edit": "Write my own change"}
DONE = {"accept": "Accepted", "reject": "Rejected", "edit": "Replaced by the educator's own change"}
FILLED = "decision.filled_for"  # (session key, row) the widgets were last reset for
NOTE_LIMIT = 800  # what a report's debrief prints of a note
# The decisions' two downloads: (format, MIME type, icon); the third column is left empty.
DECISION_DOWNLOADS = (("csv", "text/csv", ":material/table:"), ("json", "application/json", ":material/data_object:"))


def session_id(ctx: AppContext) -> int | None:
    """The library's id of the session under review: known from the upload or the opening, else looked up by
    content."""
    if ctx.library_id is not None:
        return ctx.library_id
    return None if ctx.session is None else library.find_session_id(ctx.session)


def report_decisions(
    ctx: ReviewContext, together: Sequence[SessionGroup] | None, methods: Sequence[str]
) -> list[StrokeDecision]:
    """The current decisions kept in the library for the reported strokes, at their rows in the report: the
    session under review, or (``together``) every listed session of the file, in file order. Decisions on a method
    the report leaves out are left out too."""
    if together is None or ctx.session_file is None:
        parts = [(session_id(ctx), np.arange(len(ctx.session)))]
    else:
        known = dict(st.session_state.get(Keys.UPLOADED_IDS, {}))
        everything = np.sort(np.concatenate([g.rows for g in together]))
        parts = []
        for group in together:
            one = select_sessions(ctx.session_file, participant=group.participant, session=group.session)
            sid = known.get(one.fingerprint) or session_id(replace(ctx, session=one, library_id=None))
            parts.append((sid, np.searchsorted(everything, group.rows)))
    out = []
    for sid, rows in parts:
        if sid is None:
            continue
        try:
            kept = library.decisions(sid)
        except InputError:
            continue
        for d in kept:
            if (d.action == "edit" or d.method in methods) and 0 <= d.position < len(rows):
                record = {
                    **d.to_dict(),
                    "position": int(rows[d.position]),
                    "educator": library.educator_name(d.educator),
                }
                out.append(StrokeDecision.from_dict(record))
    return out


def describe(decision: Decision, ctx: AppContext) -> str:
    """``Accepted the suggestion (NNFB: …) — local, 2026-12-15 12:30 UTC. Note: …`` (plain text: it holds the
    note)."""
    when = decision.created_at[:16].replace("T", " ") + " UTC"
    who = library.educator_name(decision.educator)
    if decision.action == "edit":
        changes = "; ".join(
            f"{column_title(ctx.bundle.schema[c.feature])}: {format_feature(ctx.bundle, c.feature, c.from_value)} → "
            f"{format_feature(ctx.bundle, c.feature, c.to_value)}"
            for c in decision.changes
            if c.feature in ctx.bundle.feature_names
        )
        what = f"{DONE['edit']} (the educator's advice, not a method's): {changes}"
    else:
        what = f"{DONE[decision.action]} the suggestion ({plain_method(decision.method or '')})"
    note = f"\nNote: {decision.note}" if decision.note else ""
    return f"{what} — {who}, {when}.{note}"


def _reset(ctx: AppContext, row: int) -> None:
    marker = (ctx.session_key, row)
    if st.session_state.get(FILLED) != marker:
        st.session_state[FILLED] = marker
        st.session_state["decision.note"] = ""
        st.session_state["decision.action"] = "accept"
        st.session_state.pop("decision.value", None)


def _store_session(ctx: ReviewContext) -> None:
    try:
        result = library.import_table(ctx.session, ctx.session.name)
    except InputError as err:
        st.error(f"Not stored — {inline_text(err)}")
        return
    library_models.link_sessions(result.session_ids, ctx.bundle, ctx.training)
    st.rerun()


def decision_panel(ctx: ReviewContext, row: int, results: Mapping[str, FeedbackResult]) -> None:
    """The decision on stroke ``row``: what was decided before, and the form to decide now."""
    st.subheader("Your decision")
    sid = session_id(ctx)
    if sid is None:
        st.caption(
            "Decisions are kept in the session library with their session, and this session is not stored "
            "there (uploads are stored only with the sidebar's switch on)."
        )
        if st.button("Keep this session in the library", key="decision.store", icon=":material/save:"):
            _store_session(ctx)
        return
    _reset(ctx, row)
    try:
        kept = library.decisions(sid)
    except InputError:  # deleted (or erased) since it was opened: here, in another tab, on the command line
        st.warning(
            "This session is no longer in the session library (deleted since it was opened), so no decision on its "
            "strokes can be kept. Restore it on the Sessions page (Recently deleted) to decide on them.",
            icon=":material/warning:",
        )  # the library's own words name its file, which the Sessions page shows administrators only
        return
    current = {d.position: d for d in kept}.get(row)
    if current is not None:
        (st.success if current.action == "accept" else st.info)(
            "Current decision on this stroke:", icon=":material/how_to_reg:"
        )
        st.text(describe(current, ctx))
    offered = {m: r for m, r in results.items() if r.changes}
    action = st.radio("Decision", list(ACTIONS), format_func=ACTIONS.get, horizontal=True, key="decision.action")
    method = "nnfb" if "nnfb" in offered or not offered else next(iter(offered))
    if len(offered) > 1:
        method = st.selectbox(
            "Which suggestion" if action != "edit" else "Start from the suggestion of",
            list(offered),
            format_func=plain_method,
            key="decision.method",
        )
    changes: list[tuple[str, float, float]] = []
    values = ctx.session.X[row]
    if action == "edit":
        mutable = [
            s for s in ctx.bundle.schema.features if s.mutable and not s.derived and s.name not in ctx.settings.frozen
        ]
        if not mutable:
            st.info("Every metric is frozen or follows from others: there is nothing to change.")
            return
        left, right = st.columns(2)
        suggested = offered.get(method)
        first = suggested.changes[0].feature if suggested is not None and suggested.changes else mutable[0].name
        names = [s.name for s in mutable]
        feature = left.selectbox(
            "Metric",
            names,
            index=names.index(first) if first in names else 0,
            format_func=lambda n: column_title(ctx.bundle.schema[n]),
            key="decision.metric",
        )
        j = ctx.bundle.feature_names.index(feature)
        # A whole-number metric (a count) is set in whole numbers, as the sentences write it; another method's
        # target for it (only NNFB keeps it whole) starts at the nearest one.
        whole = whole_input(ctx.bundle, feature, ctx.session.X[:, j])
        start = input_value(suggested.target[j] if suggested is not None else values[j], whole)
        if st.session_state.get("decision.value_for") != (ctx.session_key, row, feature, method):
            st.session_state["decision.value_for"] = (ctx.session_key, row, feature, method)
            st.session_state["decision.value"] = start
        target = right.number_input(
            f"Target value ({format_feature(ctx.bundle, feature, values[j])} as performed)",
            key="decision.value",
            format="%d" if whole else input_format(ctx.bundle, feature),
            step=1 if whole else float(f"{(float(ctx.bundle.scaler.span[j]) or 1.0) / 100:.1g}"),
        )
        if np.isclose(target, values[j]):
            st.caption("Set a value other than the stroke's own to make it a change.")
        else:
            changes = [(feature, float(values[j]), float(target))]
    note = st.text_area(
        "Note (optional, plain text)",
        key="decision.note",
        max_chars=NOTE_LIMIT,
        placeholder="Why, or what to tell the trainee…",
        height=80,
    )
    if st.button(
        "Save the decision",
        type="primary",
        key="decision.save",
        icon=":material/check:",
        disabled=action == "edit" and not changes,
    ):
        try:
            library.record_decision(
                sid, row, action, method=method if method in results else None, changes=changes, note=note or None
            )
        except InputError as err:
            st.error("Not saved:", icon=":material/error:")
            st.text(str(err))
        else:
            library_models.link_sessions([sid], ctx.bundle, ctx.training)
            st.session_state[FILLED] = None  # the form starts afresh, showing the decision just made
            st.toast("Decision saved in the session library.", icon=":material/check:")
            st.rerun()
    every = library.decisions(sid, history=True)
    if every:
        files = library.decisions_files(every)
        st.caption(f"{count_text(len(every), 'decision')} recorded on this session, every change kept. Download them:")
        for column, (fmt, mime, icon) in zip(st.columns([1, 1, 2]), DECISION_DOWNLOADS, strict=False):
            column.download_button(
                f"Decisions ({fmt.upper()})",
                files[fmt],
                file_name=f"nnfb_decisions_session_{sid}.{fmt}",
                mime=mime,
                key=f"decision.{fmt}",
                icon=icon,
                use_container_width=True,
            )
