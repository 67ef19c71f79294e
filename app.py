"""The nnfb dashboard: ``streamlit run app.py`` (or ``./dev.sh app``).

Draws the shared sidebar (data, model and feedback settings, see ``ui/state.py``) and runs the chosen page.
Pages are separate files in ``pages/`` (listed in ``ui/nav.py``); a page whose file does not exist yet is left out.
"""

from __future__ import annotations

import os

import streamlit as st
import torch

from ui.nav import build_navigation
from ui.state import render_sidebar

# The network is small: one thread per process is as fast as more on an idle machine and many times faster on a
# busy one, where torch's worker threads fight for the cores (measured: 35 s against 300 s for 60K strokes).
torch.set_num_threads(int(os.environ.get("NNFB_TORCH_THREADS", "1")))

# An emoji favicon is drawn locally; a Material one (or a page's icon) is fetched from fonts.gstatic.com, which
# offline machines cannot reach.
st.set_page_config(page_title="nnfb — stroke feedback", page_icon="🩺", layout="wide")
page = build_navigation()
render_sidebar()
page.run()
