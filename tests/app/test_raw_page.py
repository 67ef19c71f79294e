"""AppTest of the Raw log page: a sample or uploaded raw log is cut into strokes, its trajectory drawn with the
strokes coloured by expert probability, each stroke's feedback listed; bad logs give one message and no exception;
user strings (file names, ids) are shown as text."""

from __future__ import annotations

import json

import numpy as np
import pytest
from streamlit.testing.v1 import AppTest

from nnfb.trajectory import load_raw_log, log_to_strokes
from tests.app.apptest import ROOT, open_app, unescaped
from ui.widgets import CONFIDENCE

RAW = ROOT / "sample_data" / "raw"


@pytest.fixture(scope="module")
def page() -> AppTest:
    return open_app("pages/raw.py")


def figure(at: AppTest) -> dict:
    charts = [e for e in at.main if type(e).__name__ == "UnknownElement" and e.type == "plotly_chart"]
    assert len(charts) == 1
    return json.loads(charts[0].proto.spec)


def test_without_a_log_the_page_says_what_to_do(page):
    assert page.title[0].value == "Raw log"
    assert any("Upload a raw log" in i.value for i in page.info)
    assert not page.dataframe


def test_a_sample_log_shows_its_strokes_trajectory_and_feedback(page):
    page.selectbox(key="raw.sample").set_value("novice_N02_30hz.csv").run()
    assert not page.exception, page.exception
    expected = log_to_strokes(load_raw_log(RAW / "novice_N02_30hz.csv"))
    metrics = {m.label: m.value for m in page.metric}
    assert metrics["Strokes found"] == str(len(expected.strokes))
    table = page.dataframe[0].value
    assert len(table) == len(expected.strokes)
    assert list(table["start (s)"]) == [round(s.start_time, 3) for s in expected.strokes]
    novice = table["rated"] == "novice"
    assert int(metrics["Rated novice"]) == int(novice.sum()) > 0
    assert (table.loc[novice, "NNFB suggestion"].str.len() > 0).all()
    assert (table.loc[~novice, "NNFB suggestion"] == "").all()
    spec = figure(page)
    strokes = [t for t in spec["data"] if t.get("name", "").startswith("stroke ") and t["mode"] == "lines"]
    assert len(strokes) == len(expected.strokes)
    # red for a novice stroke, green for an expert-like one (the colour follows the confidence)
    p = table[CONFIDENCE].to_numpy()
    lo, hi = int(np.argmin(p)), int(np.argmax(p))
    assert _rgb(strokes[lo]["line"]["color"])[0] > _rgb(strokes[lo]["line"]["color"])[1]
    assert _rgb(strokes[hi]["line"]["color"])[1] > _rgb(strokes[hi]["line"]["color"])[0]


def _rgb(colour: str) -> tuple[float, ...]:
    if colour.startswith("#"):
        return tuple(int(colour[i : i + 2], 16) for i in (1, 3, 5))
    return tuple(float(v) for v in colour[colour.index("(") + 1 : -1].split(","))


def test_an_uploaded_log_with_two_sessions_picks_one(page):
    a = (RAW / "expert_E03_30hz.csv").read_text().splitlines()
    b = (RAW / "novice_N02_30hz.csv").read_text().splitlines()
    page.file_uploader(key="raw.upload").set_value(
        ("two.csv", ("\n".join(a + b[1:]) + "\n").encode(), "text/csv")
    ).run()
    assert not page.exception, page.exception
    choice = page.selectbox(key="raw.session")
    assert choice.options == ["E03 / E03-R1", "N02 / N02-R1"]
    choice.set_value("N02 / N02-R1").run()
    assert not page.exception, page.exception
    assert set(page.dataframe[0].value["participant"]) == {"N02"}
    assert page.dataframe[0].value["participant"].iloc[0] == "N02"


@pytest.mark.parametrize(
    ("content", "match"),
    [
        ("time,x,y\n0,1,2\n", "column 'z' is missing"),
        ("time,x,y,z\n0,0,0,0\n0,0,0,0\n", "repeats line 2"),
        ("time,x,y,z,force\n" + "".join(f"{i / 30},1,1,1,0.3\n" for i in range(90)), "no strokes found"),
        ("time,x,y,z\n" + "".join(f"{i / 30},{i * 0.3},1,1\n" for i in range(90)), "drill_force"),
    ],
)
def test_a_bad_log_gives_one_message_and_no_exception(page, content, match):
    page.file_uploader(key="raw.upload").set_value(("bad <b>log</b>.csv", content.encode(), "text/csv")).run()
    assert not page.exception, page.exception
    shown = [e.value for e in page.error] + [t.value for t in page.text]
    assert any(match in s for s in shown), shown
    assert not page.dataframe
    # the file name is a user string: never HTML/Markdown (it is in a text element, or escaped in a box)
    assert all("<b>" not in e.value for e in page.error if "\\<" not in e.value)


def test_ids_from_the_log_are_shown_as_text(page):
    text = (RAW / "novice_N02_30hz.csv").read_text().replace("N02-R1", "**bold** [x](http://e.x)")
    page.file_uploader(key="raw.upload").set_value(("N02.csv", text.encode(), "text/csv")).run()
    assert not page.exception, page.exception
    assert any("**bold** [x](http://e.x)" in t.value for t in page.text)
    assert page.dataframe[0].value["session"].iloc[0] == "**bold** [x](http://e.x)"


def test_the_drill_path_says_confidence_like_every_other_page():
    # its colour bar read "expert probability" (the figure's words reached the page through the colour bar)
    page = open_app("pages/raw.py")
    page.selectbox(key="raw.sample").set_value("novice_N02_30hz.csv").run()
    words = json.dumps(figure(page)).lower()
    assert "probability" not in words
    bars = [t["marker"]["colorbar"] for t in figure(page)["data"] if "colorbar" in t.get("marker", {})]
    assert bars and "confidence" in json.dumps(bars).lower()


def test_the_suggestion_is_in_view_next_to_the_rating_and_the_session_s_ids_come_last():
    # the table scrolled sideways at 1280 px with the suggestion cut after the participant and session columns
    page = open_app("pages/raw.py")
    page.selectbox(key="raw.sample").set_value("novice_N02_30hz.csv").run()
    columns = list(page.dataframe[0].value.columns)
    assert columns[: columns.index("NNFB suggestion") + 1] == ["stroke", CONFIDENCE, "rated", "NNFB suggestion"]
    assert columns[-2:] == ["participant", "session"]


def test_a_stroke_s_start_and_end_are_shown_with_as_many_decimals_on_every_row():
    # "12.56" stood above "12.793": the column showed each value's own decimals
    page = open_app("pages/raw.py")
    page.selectbox(key="raw.sample").set_value("novice_N02_30hz.csv").run()
    columns = json.loads(page.dataframe[0].proto.columns)
    assert columns["start (s)"]["type_config"]["format"] == columns["end (s)"]["type_config"]["format"] == "%.2f"


def test_the_sample_log_chosen_is_kept_after_a_visit_to_another_page():
    """The log chosen was forgotten when the educator looked at another page: back on Raw log, "Choose a sample
    log" again, and nothing shown."""
    at = open_app("pages/raw.py")
    at.selectbox(key="raw.sample").set_value("novice_N02_30hz.csv").run()
    strokes = {m.label: m.value for m in at.metric}["Strokes found"]
    at.switch_page("pages/overview.py").run()
    at.switch_page("pages/raw.py").run()
    assert not at.exception, at.exception
    assert at.selectbox(key="raw.sample").value == "novice_N02_30hz.csv"
    assert {m.label: m.value for m in at.metric}["Strokes found"] == strokes


def test_an_uploaded_log_is_kept_after_a_visit_to_another_page_until_it_is_removed():
    """An educator uploaded a log, went to the Tuning page to freeze a metric and came back: the upload was gone
    (Streamlit's uploader keeps nothing across pages), and the log had to be uploaded again."""
    at = open_app("pages/raw.py")
    data = (RAW / "novice_N02_30hz.csv").read_bytes()
    at.file_uploader(key="raw.upload").set_value(("mine.csv", data, "text/csv")).run()
    strokes = {m.label: m.value for m in at.metric}["Strokes found"]
    at.switch_page("pages/tuning.py").run()
    at.switch_page("pages/raw.py").run()
    assert not at.exception, at.exception
    assert {m.label: m.value for m in at.metric}.get("Strokes found") == strokes
    assert any("Showing mine.csv, uploaded before" in unescaped(c.value) for c in at.caption)
    at.button(key="raw.forget").click().run()  # the educator removes it
    assert not at.exception, at.exception
    assert any("Upload a raw log" in i.value for i in at.info)
