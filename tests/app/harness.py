"""The dashboard with a chosen page as the start page, for AppTest.

AppTest only reports the elements of the page script after ``switch_page`` (not the entry script's sidebar), so
each page test starts *on* its page: ``at.session_state["_test.page"] = "pages/stroke.py"`` before the first run.
Everything else is exactly ``app.py``.
"""

import os

import streamlit as st
import torch

from ui.nav import build_navigation
from ui.state import render_sidebar

# Tests train their own small models and leave no files behind unless a test asks for the on-disk model cache.
os.environ.setdefault("NNFB_MODEL_CACHE", "off")
torch.set_num_threads(1)
st.set_page_config(page_title="nnfb — test", layout="wide")
page = build_navigation(default=st.session_state.get("_test.page"))
render_sidebar()
page.run()
