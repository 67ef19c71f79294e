"""The sidebar's choices when what the session state holds is no longer offered (found by the type check of the
dashboard: a choice that is not an option)."""

from __future__ import annotations

import os

from tests.app.apptest import open_app
from ui.config import DEFAULT_TRAINING, TABLE
from ui.keys import Keys


def test_a_training_choice_no_longer_offered_falls_back_to_the_first_option(tmp_path):
    # A training table of the library chosen earlier in the browser session that the library no longer lists (it
    # cannot be read, or the table is gone): the sidebar offers the first choice instead of failing.
    os.environ["NNFB_DB"] = str(tmp_path / "empty.db")
    at = open_app("pages/overview.py", **{Keys.TRAINING: f"{TABLE}{'0' * 64}"})
    assert at.session_state[Keys.TRAINING] == DEFAULT_TRAINING
    assert at.sidebar.selectbox(key=Keys.TRAINING).value == DEFAULT_TRAINING
    assert at.title[0].value == "Feedback for simulator strokes"
