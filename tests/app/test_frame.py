"""The frame around every page (ui/frame.py): drawn once per run, with the context built once and its warnings
shown once — whether app.py runs the page or Streamlit runs the page's file on its own (a deep link in its older
pages/ mode, which AppTest starts every run in)."""

from __future__ import annotations

import pytest

import ui.frame
import ui.sidebar
from nnfb import validate_frame
from tests.app.apptest import ROOT, open_app, unescaped
from tests.conftest import make_table

SESSION_CSV = ROOT / "sample_data" / "sessions" / "novice13_session2.csv"


@pytest.fixture
def counted(monkeypatch):
    """How many times each run draws the frame and builds the context."""
    calls = {"frame": 0, "context": 0}
    draw, build = ui.frame.draw_frame, ui.sidebar.build_context

    def draw_frame():
        calls["frame"] += 1
        return draw()

    def build_context(*args):
        calls["context"] += 1
        return build(*args)

    monkeypatch.setattr(ui.frame, "draw_frame", draw_frame)
    monkeypatch.setattr(ui.sidebar, "build_context", build_context)
    return calls


def model_captions(at) -> list[str]:
    return [c.value for c in at.sidebar.caption if c.value.startswith("**Model:**")]


def test_a_page_opened_directly_gets_the_whole_frame_once(counted):
    at = open_app("pages/stroke.py")
    assert at.title[0].value.startswith("Stroke ")
    assert counted == {"frame": 1, "context": 1}
    assert len(model_captions(at)) == 1  # one sidebar, not two
    first = at.title[0].value
    at.button(key="stroke.next").click().run()  # a click right after opening counts
    assert not at.exception and at.title[0].value != first
    assert counted == {"frame": 2, "context": 2}


def test_the_context_is_built_once_in_a_run_that_accepts_an_upload(counted):
    at = open_app("pages/session.py")
    at.selectbox(key="nnfb.session_choice").set_value("upload").run()
    before = dict(counted)
    at.file_uploader(key="nnfb.session_upload").set_value(("mine.csv", SESSION_CSV.read_bytes(), "text/csv")).run()
    assert not at.exception
    assert any("Loaded 300 strokes from mine.csv" in unescaped(s.value) for s in at.sidebar.success)
    assert "Uploaded: mine.csv" in unescaped(
        at.caption[0].value
    )  # the page already reviews the upload, in the same run
    assert counted["context"] - before["context"] == 1


def test_an_opened_session_without_the_model_s_metrics_says_why_once_and_reviews_nothing_else():
    other = validate_frame(make_table(n=40).frame.drop(columns=["drill_force"]), name="other.csv")
    at = open_app(
        "pages/session.py",
        **{"_nnfb.opened_session": (other, "Library #9: other", 9, "other.csv"), "nnfb.session_choice": "opened"},
    )
    notes = [unescaped(n.value) for n in [*at.warning, *at.info] if "Library #9: other" in unescaped(n.value)]
    assert notes == [
        "The opened session Library #9: other has other metrics than this model (it needs drill_force); open it "
        "again on the Sessions page, which chooses the model it was reviewed with."
    ]
    assert not at.title or at.title[0].value == "Session"
    assert not any("Sample session" in c.value for c in at.main.caption)  # no other session under review
