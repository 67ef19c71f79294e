"""ui.state: the shared settings as read from and written to ``st.session_state`` (bare mode: no running app)."""

from __future__ import annotations

import pytest
import streamlit as st

from ui.config import DEFAULT_EPS, DEFAULT_LAMBDA, DEFAULT_SESSION, OPENED
from ui.keys import Keys
from ui.state import (
    applied_model_options,
    current_baselines,
    current_method_params,
    current_settings,
    init_state,
    retrain,
    select_stroke,
    set_bounds,
    set_session,
)


@pytest.fixture(autouse=True)
def fresh_state():
    for key in list(st.session_state):
        del st.session_state[key]
    yield
    for key in list(st.session_state):
        del st.session_state[key]


def test_defaults_are_put_in_once_and_a_pending_session_is_chosen(small_table):
    init_state()
    assert st.session_state[Keys.SESSION] == DEFAULT_SESSION and st.session_state[Keys.LAM] == DEFAULT_LAMBDA
    st.session_state[Keys.LAM] = 0.5
    set_session(small_table, "Library #1")
    init_state()
    assert st.session_state[Keys.LAM] == 0.5  # a setting made is never reset
    assert st.session_state[Keys.SESSION] == OPENED and st.session_state[Keys.OPENED_SESSION][1] == "Library #1"
    assert st.session_state[Keys.OPENED_SESSION][3] == small_table.name  # how the command line names its file
    assert current_method_params() == {"nnfb": {"lam": 0.5, "eps": DEFAULT_EPS}}


def test_settings_keep_what_the_model_can_use(small_bundle):
    set_bounds({"drill_force": (0.2, None), "no_such_metric": (0.0, 1.0)}, ["duration", "duration", "elsewhere"])
    st.session_state[Keys.MAX_CHANGES] = 99
    settings, warnings = current_settings(small_bundle)
    assert settings.bounds_dict == {"drill_force": (0.2, None)} and settings.frozen == {"duration"}
    assert settings.max_changes == len(small_bundle.feature_names) and warnings == ()


def test_bounds_the_model_refuses_are_dropped_with_a_warning(small_bundle):
    set_bounds({"drill_force": (1.0, 0.2)}, ["duration"])
    settings, warnings = current_settings(small_bundle)
    assert settings.bounds == () and settings.frozen == {"duration"}
    assert len(warnings) == 1 and warnings[0].startswith("Ignoring the custom bounds: ")


def test_baselines_need_their_model(small_bundle):
    assert set(small_bundle.models) == {"nn"}
    st.session_state[Keys.METHODS] = ["nnfb", "rr", "exhaustive", "sv", "unknown"]
    assert current_baselines(small_bundle) == ()  # the exhaustive reference is in the research view only
    st.session_state[Keys.RESEARCH] = True
    assert current_baselines(small_bundle) == ("exhaustive",)  # the network's; RR and SV search the forest


def test_retrain_applies_the_sidebar_options_and_a_chosen_stroke_belongs_to_its_session():
    init_state()
    assert applied_model_options() == ("subset", 0)
    st.session_state[Keys.SEED] = 3
    assert applied_model_options() == ("subset", 0)  # only "Retrain" changes the model
    retrain()
    assert applied_model_options() == ("subset", 3)
    st.session_state[Keys.SESSION_KEY] = "abc"
    select_stroke(7)
    assert st.session_state[Keys.STROKE] == ("abc", 7)
