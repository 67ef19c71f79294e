"""The frame every page runs in — page settings, the menu, the sidebar, the context's warnings — and how a page gets
its :class:`~ui.context.AppContext`.

``app.py`` draws the frame and runs the chosen page inside :func:`active`; the page's first line is
``ctx = page_context()``.

Deep links. Next to a ``pages/`` folder Streamlit starts in its older multipage mode: until some session has
called ``st.navigation``, a URL such as ``/stroke`` runs ``pages/stroke.py`` on its own, without ``app.py`` — on a
freshly started server, the first visitor's deep link does. :func:`page_context` sees that no frame was drawn for
this run and does what ``app.py`` does, right there: it draws the frame, whose ``st.navigation`` call switches the
older mode off for every session (Streamlit's documented rule: "If you call st.navigation in your app (in any
session), ... the pages/ directory will be ignored across all sessions"), runs the page the menu resolved (this
very file) with the context, and stops the lone run with ``st.stop()``. The page runs exactly as it would under
``app.py`` (the same widget ids, so the visitor's next click counts), without a rerun and without any private
Streamlit API. AppTest resets that mode before every run, so a page test that starts on a page goes this way too.
"""

from __future__ import annotations

from collections.abc import Iterator
from contextlib import contextmanager
from contextvars import ContextVar
from typing import Any

import streamlit as st
from streamlit.navigation.page import StreamlitPage

from ui.auth import require_login
from ui.context import AppContext, ReviewContext
from ui.keys import Keys
from ui.nav import build_navigation
from ui.sidebar import render_sidebar
from ui.state import research_view
from ui.widgets import inline_text, show_warnings

_ACTIVE: ContextVar[AppContext | None] = ContextVar("nnfb_app_context", default=None)
_WARNINGS: ContextVar[Any] = ContextVar("nnfb_frame_warnings", default=None)  # where the frame drew the warnings


def draw_frame() -> tuple[StreamlitPage, AppContext]:
    """Everything around the page, once per run: returns the page chosen in the menu and this run's context."""
    # No torch here: a model loads and rates with numpy only, and the library's trainer (the only torch user)
    # imports it and runs it on one thread when a model is really trained.
    # An emoji favicon is drawn locally; a Material one (or a page's icon) is fetched from fonts.gstatic.com, which
    # offline machines cannot reach.
    st.set_page_config(page_title="nnfb — stroke feedback", page_icon="🩺", layout="wide")
    require_login()  # here, not in app.py: a deep link runs this frame without app.py (see the module's text)
    page = build_navigation(research=research_view())
    st.session_state[Keys.ARRIVED] = st.session_state.get(Keys.PAGE) != page.url_path
    st.session_state[Keys.PAGE] = page.url_path
    ctx = render_sidebar()
    _WARNINGS.set(st.empty())
    redraw_warnings(ctx)
    return page, ctx


def redraw_warnings(ctx: AppContext) -> None:
    """The context's warnings above the page, in place of those drawn before in this run: a page that changes the
    settings (the Tuning page's bounds) redraws them with its refreshed context, so nothing said of the settings
    before the change stays on the page, and nothing is said twice."""
    slot = _WARNINGS.get()
    if slot is None:  # a page run without the frame (tests of a page's parts)
        show_warnings(ctx.warnings)
        return
    slot.empty()  # what was drawn there before goes, every box of it
    if ctx.warnings:
        with slot.container():
            show_warnings(ctx.warnings)


@contextmanager
def active(ctx: AppContext) -> Iterator[AppContext]:
    """Run the page inside this block (``app.py`` does): :func:`page_context` then returns ``ctx``."""
    token = _ACTIVE.set(ctx)
    try:
        yield ctx
    finally:
        _ACTIVE.reset(token)


def page_context() -> AppContext:
    """The context of this run, for the page; a page's first call.

    Run without ``app.py`` (a deep link in Streamlit's older multipage mode, see the module's text), it does what
    ``app.py`` does instead and does not return.
    """
    ctx = _ACTIVE.get()
    if ctx is None:
        page, ctx = draw_frame()
        with active(ctx):
            page.run()
        st.stop()
    return ctx


def review_context() -> ReviewContext:
    """:func:`page_context` for a page that reviews one session (Session, Stroke, Tuning, Live, Report): when there
    is no session that fits the model, it says why and what to do, and the page stops there."""
    ctx = page_context()
    if not isinstance(ctx, ReviewContext):  # build_context makes one whenever there is a session
        st.info(inline_text(ctx.no_session or "Choose a session to review in the sidebar."), icon=":material/info:")
        st.stop()
    return ctx
