"""AppTest of the Report page: it previews the report of one session — debrief, outcomes, charts, every stroke —
offers four downloads, names the model and the advice range in its command, picks a session out of a file that
holds several (or all sessions of a trainee), and shows ids and notes as text."""

from __future__ import annotations

import io
from pathlib import Path

import pandas as pd
import pytest
from streamlit.testing.v1 import AppTest

from nnfb import load_strokes
from tests.app.apptest import open_app

ROOT = Path(__file__).resolve().parents[2]
SESSIONS = ROOT / "sample_data" / "sessions"
HOSTILE_ID = "**N13** [x](http://127.0.0.1:9/t) <b>b</b>"


def open_report(**state) -> AppTest:
    # RR is the cheapest baseline: the page's behaviour with baselines is the same for all of them.
    return open_app("pages/report.py", **{"nnfb.methods": ["rr"], **state})


def table_with(at: AppTest, *columns: str) -> pd.DataFrame:
    # AppTest does not expose the key of a read-only dataframe: find it by its columns.
    return next(df.value for df in at.dataframe if set(columns) <= set(df.value.columns))


def uploaded(frame: pd.DataFrame, name: str) -> dict:
    """Session state that reviews ``frame`` as an accepted session upload."""
    schema = ROOT / "sample_data" / "schema.json"
    table = load_strokes(io.BytesIO(frame.to_csv(index=False).encode()), name=name, schema=schema)
    return {"_nnfb.uploaded_session": (table, name), "nnfb.session_choice": "upload"}


@pytest.fixture(scope="module")
def page() -> AppTest:
    return open_report()


def test_report_page_previews_debrief_outcomes_charts_and_every_stroke(page):
    assert page.title[0].value == "Report"
    metrics = {m.label: m.value for m in page.metric}
    assert metrics["Strokes"] == "320"  # the default sample session, novice13_session1
    reached, searched = (int(x) for x in metrics["Suggestions that reach expert"].split(" of "))
    assert 0 < searched <= 320 and int(metrics["Do not reach expert"]) == searched - reached
    assert len(page.get("plotly_chart")) == 2
    strokes = table_with(page, "#", "NNFB suggestion", "outcome", "top drivers", "best alternative", "RR")
    assert len(strokes) == 320
    assert (strokes["outcome"].str.startswith("✓").sum(), strokes["outcome"].str.startswith("✗").sum()) == (
        reached,
        searched - reached,
    )
    outcomes = table_with(page, "method", "reach expert", "not reached", "smaller change preferred")
    assert outcomes["novice strokes"].tolist()[0] == searched and outcomes["reach expert"].tolist()[0] == reached
    coaching = table_with(page, "coaching point", "target range", "novice strokes", "example stroke")
    assert 1 <= len(coaching) <= 3 and coaching["coaching point"].str.match(r"^(Increase|Decrease) ").all()
    assert "Feedback report: N13, session N13-S1" in [t.value for t in page.text]
    # drill speed is derived in the sample schema (length / duration): a driver, never "frozen"
    assert not strokes["top drivers"].str.contains("drill speed (frozen)", regex=False).any()


def test_report_page_offers_four_downloads(page):
    labels = [b.proto.label for b in page.get("download_button")]
    assert len(labels) == 4
    assert labels == ["HTML report", "Debrief (one page)", "CSV", "JSON"]  # short: nothing cut at 1280 px


def test_report_page_command_names_the_model_and_the_advice_range(page):
    code = next(c.value for c in page.code if c.value.startswith("python -m nnfb report"))
    assert "--train sample_data/mastoidectomy.csv --train-rows 2500" in code and "--seed 0" in code
    assert "--session sample_data/sessions/novice13_session1.csv" in code
    assert "--method nnfb,rr" in code and "--expert-range 0.05" in code and "--reference" not in code


def test_report_page_without_baselines_reports_nnfb_only():
    at = open_report(**{"report.baselines": False})
    strokes = table_with(at, "#", "NNFB suggestion")
    assert "RR" not in strokes.columns and len(strokes) == 320
    assert not any("--method nnfb,rr" in c.value for c in at.code)


def test_report_page_follows_the_sidebar_settings():
    at = open_report(**{"nnfb.lam": 0.3, "nnfb.frozen": ["drill_force"], "nnfb.expert_range": False})
    code = next(c.value for c in at.code if c.value.startswith("python -m nnfb report"))
    assert "--lambda 0.3" in code and "--freeze drill_force" in code and "--data-range" in code
    assert "--expert-range" not in code
    strokes = table_with(at, "#", "NNFB suggestion")
    assert not strokes["NNFB suggestion"].str.contains("drill force from").any()


def test_a_file_with_several_sessions_gets_a_session_picker():
    frame = pd.concat([pd.read_csv(SESSIONS / f"novice13_session{i}.csv") for i in (1, 2)], ignore_index=True)
    at = open_report(**uploaded(frame, "n13_both.csv"))
    picker = at.selectbox(key="nnfb.pick")
    assert picker.options == ["N13 · N13-S1 (320 strokes)", "N13 · N13-S2 (300 strokes)"]
    assert len(table_with(at, "#", "NNFB suggestion")) == 320  # the first session only
    picker.select_index(1).run()
    assert not at.exception
    assert "Feedback report: N13, session N13-S2" in [t.value for t in at.text]
    code = next(c.value for c in at.code if c.value.startswith("python -m nnfb report"))
    assert "--participant N13 --session-id N13-S2" in code
    at.toggle(key="report.all_sessions").set_value(True).run()
    assert "All 2 sessions of this trainee, together." in [t.value for t in at.text]
    assert len(table_with(at, "#", "NNFB suggestion")) == len(frame)
    assert table_with(at, "participant", "session", "n_strokes")["session"].tolist() == ["N13-S1", "N13-S2"]


def test_ids_and_the_note_are_shown_as_text():
    frame = pd.read_csv(SESSIONS / "novice13_session1.csv").head(40)
    frame["participant"] = HOSTILE_ID
    at = open_report(**uploaded(frame, "hostile.csv"))
    _note(at).input("**not bold** <i>x</i>").run()
    texts = [t.value for t in at.text]
    assert f"Feedback report: {HOSTILE_ID}, session N13-S1" in texts
    rendered = [m.value for m in at.markdown] + [c.value for c in at.caption]
    assert not any("127.0.0.1:9" in value or "N13**" in value for value in rendered)
    assert _note(at).value == "**not bold** <i>x</i>"


def _note(at: AppTest):
    return next(t for t in at.text_area if t.label.startswith("Educator's note"))


def test_the_note_and_the_choices_are_kept_after_a_visit_to_another_page():
    """An educator types the debrief's note, looks at a stroke and comes back: the note and the toggle were gone
    (widget values are dropped when their page is left), and the debrief was downloaded without the note."""
    at = open_report()
    _note(at).input("Lighter grip first").run()
    at.toggle(key="report.baselines").set_value(False).run()
    for page in ("pages/stroke.py", "pages/report.py"):
        at.switch_page(page).run()
        assert not at.exception, at.exception
    assert _note(at).value == "Lighter grip first"
    assert at.toggle(key="report.baselines").value is False
    assert "RR" not in table_with(at, "#", "NNFB suggestion").columns


def test_a_note_belongs_to_the_session_it_was_written_for():
    """The note written for one session of a file was printed on the debrief of the next one picked."""
    frame = pd.concat([pd.read_csv(SESSIONS / f"novice13_session{i}.csv") for i in (1, 2)], ignore_index=True)
    at = open_report(**uploaded(frame, "n13_both.csv"))
    _note(at).input("For S1 only").run()
    at.selectbox(key="nnfb.pick").select_index(1).run()
    assert not at.exception, at.exception
    assert "Feedback report: N13, session N13-S2" in [t.value for t in at.text]
    assert not _note(at).value
    at.selectbox(key="nnfb.pick").select_index(0).run()
    assert _note(at).value == "For S1 only"
