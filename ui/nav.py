"""The dashboard's pages and their menu, shared by ``app.py`` and the page tests."""

from __future__ import annotations

from pathlib import Path

import streamlit as st
from streamlit.navigation.page import StreamlitPage

ROOT = Path(__file__).resolve().parents[1]
# (file, menu title, icon, section), in menu order. A page whose file does not exist (yet) is left out; a
# research page only shows in the research view.
PAGES = (
    ("pages/overview.py", "Overview", ":material/home:", "Review"),
    ("pages/session.py", "Session", ":material/timeline:", "Review"),
    ("pages/stroke.py", "Stroke", ":material/target:", "Review"),
    ("pages/raw.py", "Raw log", ":material/route:", "Review"),
    ("pages/report.py", "Report", ":material/description:", "Review"),
    ("pages/tuning.py", "Tuning", ":material/tune:", "Adjust"),
    ("pages/benchmark.py", "Benchmark", ":material/leaderboard:", "Research"),
    ("pages/live.py", "Live", ":material/sensors:", "Review"),
    ("pages/sessions.py", "Sessions", ":material/folder_open:", "Library"),
    ("pages/progress.py", "Progress", ":material/trending_up:", "Library"),
)
RESEARCH_PAGES = ("pages/benchmark.py",)


def available_pages(research: bool = True) -> list[str]:
    return [path for path, *_ in PAGES if (ROOT / path).is_file() and (research or path not in RESEARCH_PAGES)]


def build_navigation(default: str | None = None, research: bool = False) -> StreamlitPage:
    """``st.navigation`` over the existing pages, grouped by section (the research pages only with ``research``);
    ``default`` (a file) opens first."""
    existing = available_pages(research)
    default = default if default in existing else existing[0]
    sections: dict[str, list[StreamlitPage]] = {}
    for path, title, icon, section in PAGES:
        if path in existing:
            sections.setdefault(section, []).append(
                st.Page(str(ROOT / path), title=title, icon=icon, default=path == default, url_path=Path(path).stem)
            )
    return st.navigation(sections)


def go_to(path: str) -> None:
    """Switch to page ``path`` (e.g. ``"pages/stroke.py"``), whichever script started the app."""
    st.switch_page(str(ROOT / path))
