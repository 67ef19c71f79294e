"""The sidebar's choices when what the session state holds is no longer offered (found by the type check of the
dashboard: a choice that is not an option)."""

from __future__ import annotations

import os

from tests.app.apptest import open_app, unescaped
from tests.conftest import FEATURES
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


def _c_note(at) -> str:
    """What the sidebar says under C about a C it lowered ("" when it says nothing)."""
    return " ".join(unescaped(box.value) for box in at.sidebar.info if "C is now" in unescaped(box.value))


def test_c_offers_what_the_model_s_suggestions_can_change():
    """C went up to 6 whatever the model: the sample model's drill speed is derived (never changed directly), so
    its suggestions change at most 5 metrics, and one fewer with a metric frozen."""
    at = open_app("pages/overview.py")
    assert at.sidebar.number_input(key=Keys.MAX_CHANGES).max == 5
    at = open_app("pages/overview.py", **{Keys.FROZEN: ["straightness"]})
    assert at.sidebar.number_input(key=Keys.MAX_CHANGES).max == 4
    assert _c_note(at) == ""
    at = open_app("pages/overview.py", **{Keys.FROZEN: list(FEATURES)})  # nothing changeable: C stays 1
    assert at.sidebar.number_input(key=Keys.MAX_CHANGES).max == 1


def test_a_c_above_what_the_model_can_change_is_lowered_with_a_note():
    """A C kept from another model (or the sidebar's old 6) is set to what this model can change, and the sidebar
    says so until C is set again; the pages run at that C."""
    at = open_app("pages/stroke.py", **{Keys.MAX_CHANGES: 6, Keys.FROZEN: ["straightness"]})
    assert not at.exception, at.exception
    assert at.sidebar.number_input(key=Keys.MAX_CHANGES).value == 4
    note = _c_note(at)
    assert "C is now 4, not 6" in note and "straightness: frozen" in note and "drill speed: derived" in note
    assert any("C = 4 changed metrics within" in unescaped(c.value) for c in at.caption)
    at.switch_page("pages/session.py").run()
    assert _c_note(at) == note  # said until C is set again
    at.sidebar.number_input(key=Keys.MAX_CHANGES).set_value(2).run()
    assert not at.exception and _c_note(at) == ""


def test_freezing_a_metric_on_the_tuning_page_lowers_c_at_once():
    at = open_app("pages/tuning.py", **{Keys.MAX_CHANGES: 5})
    at.toggle(key="tuning.frozen.straightness").set_value(True).run()
    assert not at.exception, at.exception
    assert at.sidebar.number_input(key=Keys.MAX_CHANGES).value == 4
    assert "C is now 4, not 5" in _c_note(at)
