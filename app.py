"""The nnfb dashboard: ``streamlit run app.py`` (or ``./dev.sh app``).

Draws the shared sidebar (data, model and feedback settings, see ``ui/state.py``) and runs the chosen page.
Pages are separate files in ``pages/``; a page whose file does not exist (yet) is left out of the menu.
"""

from __future__ import annotations

import os
from pathlib import Path

import streamlit as st
import torch
from streamlit.navigation.page import StreamlitPage

from ui.state import render_sidebar

ROOT = Path(__file__).resolve().parent
# The network is small: one thread per process is as fast as more on an idle machine and many times faster on a
# busy one, where torch's worker threads fight for the cores (measured: 35 s against 300 s for 60K strokes).
torch.set_num_threads(int(os.environ.get("NNFB_TORCH_THREADS", "1")))

# (file, menu title, icon, section); the first existing page is the default.
PAGES = (
    ("pages/overview.py", "Overview", ":material/home:", "Review"),
    ("pages/session.py", "Session", ":material/timeline:", "Review"),
    ("pages/stroke.py", "Stroke", ":material/target:", "Review"),
    ("pages/report.py", "Report", ":material/description:", "Review"),
    ("pages/tuning.py", "Tuning", ":material/tune:", "Adjust"),
    ("pages/benchmark.py", "Benchmark", ":material/leaderboard:", "Adjust"),
    ("pages/live.py", "Live", ":material/sensors:", "More"),
    ("pages/sessions.py", "Sessions", ":material/folder_open:", "More"),
    ("pages/progress.py", "Progress", ":material/trending_up:", "More"),
)


def navigation() -> StreamlitPage:
    sections: dict[str, list[StreamlitPage]] = {}
    first = True
    for path, title, icon, section in PAGES:
        if not (ROOT / path).is_file():
            continue
        sections.setdefault(section, []).append(st.Page(path, title=title, icon=icon, default=first))
        first = False
    return st.navigation(sections)


st.set_page_config(page_title="nnfb — stroke feedback", page_icon=":material/school:", layout="wide")
page = navigation()
render_sidebar()
page.run()
