"""AppTest tests of the Sessions and Progress pages on a real session library in a temporary file (NNFB_DB)."""

from __future__ import annotations

import os

import pytest
from streamlit.testing.v1 import AppTest

from nnfb import SessionStore
from tests.app.apptest import ROOT, open_app, unescaped

SAMPLES = sorted((ROOT / "sample_data" / "sessions").glob("*.csv"))


@pytest.fixture
def library(tmp_path) -> SessionStore:
    """A library holding every sample session, and the app pointed at it."""
    store = SessionStore(tmp_path / "sessions.db")
    for path in SAMPLES:
        store.import_file(path)
    os.environ["NNFB_DB"] = str(store.path)
    return store


def open_page(page: str) -> AppTest:
    return open_app(page)


def sessions_table(at: AppTest):
    return next(df.value for df in at.dataframe if "source file" in df.value.columns)


def test_sessions_page_lists_what_was_imported_and_searches(library):
    at = open_page("pages/sessions.py")
    assert at.title[0].value == "Sessions"
    table = sessions_table(at)
    stored = library.list_sessions()
    assert list(table["id"]) == [s.id for s in stored]
    assert {"N13-S1", "N13-S2", "N13-S3", "N13-S4", "E03-S7"} <= set(table["session"])
    row = table[table["session"] == "N13-S4"].iloc[0]  # no labels in this file: the share comes from the model
    assert row["from"] == "model" and 0.0 <= row["novice share"] <= 1.0
    labelled = table[table["session"] == "E03-S7"].iloc[0]
    assert labelled["from"] == "labels" and labelled["novice share"] == 0.0
    at.text_input(key="sessions.search").input("n13 s2").run()
    assert list(sessions_table(at)["session"]) == ["N13-S2"]


def test_the_search_is_kept_after_a_visit_to_another_page(library):
    """An educator searched the library, looked at another page and came back: the search box was empty and every
    session listed again."""
    at = open_page("pages/sessions.py")
    at.text_input(key="sessions.search").input("n13 s2").run()
    at.switch_page("pages/progress.py").run()
    at.switch_page("pages/sessions.py").run()
    assert not at.exception, at.exception
    assert at.text_input(key="sessions.search").value == "n13 s2"
    assert list(sessions_table(at)["session"]) == ["N13-S2"]


def test_import_button_fills_an_empty_library(tmp_path):
    os.environ["NNFB_DB"] = str(tmp_path / "empty.db")
    at = open_page("pages/sessions.py")
    assert "empty" in at.info[0].value
    at.button(key="sessions.import_samples").click().run()
    assert not at.exception, at.exception
    assert len(sessions_table(at)) == len(SAMPLES)
    at.button(key="sessions.import_samples").click().run()  # a second time: recognised, nothing added
    assert len(SessionStore(tmp_path / "empty.db").list_sessions()) == len(SAMPLES)
    # Nothing happened, so it is said as information, not celebrated as a success.
    assert not at.success
    assert at.info[-1].value == f"Nothing new to import: all {len(SAMPLES)} sample files are stored already."


def test_opening_a_session_reviews_it_on_the_session_page(library):
    target = next(s for s in library.list_sessions() if s.session == "N13-S3")
    at = open_page("pages/sessions.py")
    at.selectbox(key="sessions.chosen").set_value(target.id).run()
    at.button(key="sessions.open").click().run()
    assert not at.exception, at.exception
    table, label, session_id, source = at.session_state["_nnfb.opened_session"]
    assert label == f"Library #{target.id}: N13 · N13-S3" and len(table) == target.n_strokes
    assert session_id == target.id and source == "sample_data/sessions/novice13_session3.csv"
    # The session now remembers the model it is reviewed with (kept in the library).
    assert library.session_model(target.id).status == "stored"
    assert at.title[0].value == "Session"  # switched to the Session page, reviewing the stored session
    assert any(label in unescaped(c.value) for c in at.caption)


def test_deleting_asks_for_confirmation(library):
    target = library.list_sessions()[0]
    at = open_page("pages/sessions.py")
    at.selectbox(key="sessions.chosen").set_value(target.id).run()
    at.button(key="sessions.delete").click().run()
    assert "can be restored for 30 days" in at.warning[0].value
    assert len(library.list_sessions()) == len(SAMPLES)
    at.button(key="sessions.delete_no").click().run()
    assert not at.warning and len(library.list_sessions()) == len(SAMPLES)
    at.button(key="sessions.delete").click().run()
    at.button(key="sessions.delete_yes").click().run()
    assert not at.exception, at.exception
    assert target.id not in [s.id for s in library.list_sessions()]
    assert target.id not in list(sessions_table(at)["id"])
    # Deleting is recoverable: the bin lists it and restores it.
    at.selectbox(key="sessions.binned").set_value(target.id).run()
    at.button(key="sessions.restore").click().run()
    assert not at.exception, at.exception
    assert target.id in [s.id for s in library.list_sessions()]


def test_progress_draws_for_a_trainee_with_several_sessions(library):
    at = open_page("pages/progress.py")
    assert at.title[0].value == "Progress"
    assert at.selectbox(key="progress.trainee").value == "N13"  # the trainee with the most sessions
    charts = at.get("plotly_chart")
    assert len(charts) == 2
    table = next(df.value for df in at.dataframe if "most frequent advice" in df.value.columns)
    assert len(table) == len(library.list_sessions(trainee="N13")) >= 4
    assert (table["most frequent advice"] != "").any()
    assert set(table.loc[table["direction"] != "", "direction"]) <= {"increase", "decrease"}
    # The advice was computed once and kept: every session now has a stored NNFB run, reused on the next visit.
    runs = {s.id: s.n_runs for s in library.list_sessions(trainee="N13")}
    assert set(runs.values()) == {1}
    open_page("pages/progress.py")
    assert {s.id: s.n_runs for s in library.list_sessions(trainee="N13")} == runs


def test_files_added_on_the_sessions_page_are_read_against_the_model_once(tmp_path):
    os.environ["NNFB_DB"] = str(tmp_path / "added.db")
    at = open_page("pages/sessions.py")
    good = SAMPLES[0].read_bytes()
    bad = b"participant,session,stroke,drill_force\nN1,S1,1,0.3\n"
    at.file_uploader(key="sessions.upload").set_value(
        [("first.csv", good, "text/csv"), ("short.csv", bad, "text/csv")]
    ).run()
    assert not at.exception, at.exception
    assert any(unescaped(c.value).startswith("Stored first.csv as session") for c in at.caption)
    errors = [unescaped(e.value) for e in at.error]
    assert errors and errors[0].startswith("Not stored — 'short.csv': column 'stroke_length' is missing"), errors
    store = SessionStore(tmp_path / "added.db")
    (stored,) = store.list_sessions()
    assert stored.source_name == "first.csv"
    model_features = ("stroke_length", "drill_speed", "acceleration", "duration", "straightness", "drill_force")
    assert store.session_table(stored.id).feature_names == model_features  # the table read against the model
    at.run()  # a rerun shows the first outcome again instead of importing the file a second time
    assert any(unescaped(c.value).startswith("Stored first.csv as session") for c in at.caption)
    assert len(store.list_sessions()) == 1


def test_shares_in_the_library_s_tables_are_whole_percents_as_in_their_metrics(library):
    # Streamlit's percent format showed "68.75%" and "10.67%" in the tables where the metrics said "69%"
    def percent_columns(at: AppTest) -> list:
        return [
            df.value[c]
            for df in at.dataframe
            for c in df.value.columns
            if "share" in c or "rated novice (model)" in c or "of novice strokes" in c or "in experts' range" in c
        ]

    for page in ("pages/sessions.py", "pages/progress.py"):
        columns = percent_columns(open_page(page))
        assert columns, page
        for values in columns:
            shares = values.dropna().astype(float)
            assert ((shares * 100).round(6) % 1 == 0).all(), (page, values.name, list(shares))


def test_the_two_sessions_compared_are_a_and_b_in_the_tables_as_in_the_boxes_above_them(library):
    # every header carried the session's name and id ("N13-S1 (#2): in experts' range"): at 1280 px the table was
    # wider than the page and cut its last column's numbers
    at = open_page("pages/progress.py")
    metrics = next(df.value for df in at.dataframe if "experts' range" in df.value.columns)
    assert list(metrics.columns) == [
        "metric",
        "experts' range",
        "A: median",
        "A: in experts' range",
        "B: median",
        "B: in experts' range",
    ]
    advice = next(df.value for df in at.dataframe if "recurs" in df.value.columns)
    assert list(advice.columns) == ["advice", "A: of novice strokes", "B: of novice strokes", "recurs"]
    at.selectbox(key="progress.compare_b").set_value(at.selectbox(key="progress.compare_a").value).run()
    assert any("two different sessions" in c.value for c in at.caption)


def test_progress_keeps_the_trainee_and_the_two_sessions_chosen_after_a_visit_to_another_page(library):
    # both went back to the trainee with the most sessions and to its first and latest session
    at = open_page("pages/progress.py")
    at.selectbox(key="progress.compare_a").select_index(1).run()
    at.selectbox(key="progress.compare_b").select_index(2).run()
    chosen = at.selectbox(key="progress.compare_a").value, at.selectbox(key="progress.compare_b").value
    at.switch_page("pages/sessions.py").run()
    at.switch_page("pages/progress.py").run()
    assert not at.exception, at.exception
    assert (at.selectbox(key="progress.compare_a").index, at.selectbox(key="progress.compare_b").index) == (1, 2)
    assert (at.selectbox(key="progress.compare_a").value, at.selectbox(key="progress.compare_b").value) == chosen
    at.selectbox(key="progress.trainee").set_value("E03").run()
    at.switch_page("pages/sessions.py").run()
    at.switch_page("pages/progress.py").run()
    assert at.selectbox(key="progress.trainee").value == "E03"


def test_the_library_file_is_shown_as_text_for_administrators_only(tmp_path):
    """The file's path is the administrator's (NNFB_DB) and any string: text, never Markdown (a path with `**`
    or a backtick rendered as formatting in the page's caption), and not in the educator's caption."""
    folder = tmp_path / "a `b` **c**"
    folder.mkdir()
    os.environ["NNFB_DB"] = str(folder / "sessions.db")
    at = open_page("pages/sessions.py")
    assert not at.exception, at.exception
    (admin,) = [e for e in at.expander if e.label.startswith("Where the library is kept")]
    outside = [c.value for c in at.caption if c not in admin.caption]
    assert outside and not any("NNFB_DB" in c or str(folder) in c for c in outside)
    assert [t.value for t in admin.text] == [f"File: {folder / 'sessions.db'}"]
    assert "NNFB_DB" in admin.caption[0].value


def test_a_file_added_on_the_sessions_page_shows_the_loader_s_warnings_as_text(tmp_path):
    """``sessions import`` prints the loader's warnings (ignored columns, values out of range); the page's upload
    said only "Stored …", so a notes column vanished silently. The warnings quote the file's column names: text."""
    import pandas as pd

    os.environ["NNFB_DB"] = str(tmp_path / "warned.db")
    at = open_page("pages/sessions.py")
    frame = pd.read_csv(SAMPLES[0])
    frame["**note** [x](http://evil.example)"] = "re-positioned"
    frame.loc[0, "drill_force"] = 99.0  # outside the valid range
    at.file_uploader(key="sessions.upload").set_value([("noted.csv", frame.to_csv(index=False).encode(), "text/csv")])
    at.run()
    assert not at.exception, at.exception
    assert any(unescaped(c.value).startswith("Stored noted.csv as session") for c in at.caption)
    said = "\n".join(t.value for t in at.main.text)
    assert "Ignored column '**note** [x](http://evil.example)':" in said, said
    assert "Column 'drill_force' has 1 value outside its range" in said, said
    assert not any("evil" in m.value for m in [*at.main.markdown, *at.main.warning, *at.main.caption])
    at.run()  # a rerun shows them again with the first outcome
    assert "Ignored column" in "\n".join(t.value for t in at.main.text)


def test_progress_of_a_trainee_with_a_session_of_other_metrics_says_what_it_can_and_offers_nothing_absent(tmp_path):
    """A trainee with a session of the sample's metrics and one recorded with other metrics (and no stored model):
    the page said "Only one session so far" of a trainee with two, and "choose their model below" above nothing."""
    import pandas as pd

    from tests.app import unseen

    store = SessionStore(tmp_path / "sessions.db")
    mine = pd.read_csv(SAMPLES[0]).assign(participant="Mixed", session="M-S1")
    mine.to_csv(tmp_path / "m1_2026-01-05.csv", index=False)
    other = unseen.session_for(unseen.THREE, participant="Mixed").assign(session="M-S2")
    other.to_csv(tmp_path / "m2_2026-02-05.csv", index=False)
    for name in ("m1_2026-01-05.csv", "m2_2026-02-05.csv"):
        store.import_file(tmp_path / name)
    os.environ["NNFB_DB"] = str(store.path)
    at = open_page("pages/progress.py")
    assert not at.exception, at.exception
    said = " ".join(unescaped(e.value) for kind in ("info", "warning") for e in at.main.get(kind))
    assert "Only one session so far" not in said
    assert "1 of this trainee's 2 sessions can be rated" in said
    assert "below" not in said and not [b for b in at.button if b.key == "progress.use_model"]


def test_progress_of_a_trainee_with_one_session_compares_it_with_nothing(tmp_path):
    """One stored session: its metrics said "same as the first" under the novice share and the confidence, as if
    it had been compared with an earlier session."""
    store = SessionStore(tmp_path / "sessions.db")
    store.import_file(SAMPLES[0])
    os.environ["NNFB_DB"] = str(store.path)
    at = open_page("pages/progress.py")
    assert not at.exception, at.exception
    assert any("Only one session so far" in unescaped(i.value) for i in at.main.info)
    shown = {m.label: m for m in at.metric}
    assert shown["Sessions"].value == "1"
    assert not shown["Rated novice, latest session"].delta and not shown["Mean confidence, latest"].delta


def test_deleting_the_session_under_review_stops_reviewing_it(library):
    # It stayed under review in the browser (the pages kept showing its strokes) after the educator deleted it.
    from ui.config import OPENED
    from ui.keys import Keys

    target = next(s for s in library.list_sessions() if s.session == "N13-S2")
    table = library.session_table(target.id)
    opened = (table, f"Library #{target.id}: N13 · N13-S2", target.id, "novice13_session2.csv")
    at = open_app("pages/sessions.py", **{Keys.OPENED_SESSION: opened, Keys.SESSION: OPENED})
    at.selectbox(key="sessions.chosen").set_value(target.id).run()
    at.button(key="sessions.delete").click().run()
    at.button(key="sessions.delete_yes").click().run()
    assert not at.exception, at.exception
    assert Keys.OPENED_SESSION not in at.session_state
    assert at.session_state[Keys.SESSION] != OPENED
    assert "no longer under review" in " ".join(t.value for t in at.toast)


def test_the_stroke_page_of_a_session_deleted_from_the_library_says_so_instead_of_a_traceback(library):
    """A session opened for review, then deleted (on the Sessions page, in another tab, from the command line): the
    Stroke page's decision panel raised "There is no stored session 1 in '…/sessions.db'" as a traceback."""
    from ui.config import OPENED
    from ui.keys import Keys

    target = next(s for s in library.list_sessions() if s.session == "N13-S2")
    table = library.session_table(target.id)
    library.delete_session(target.id)
    opened = (table, f"Library #{target.id}: N13 · N13-S2", target.id, "novice13_session2.csv")
    at = open_app("pages/stroke.py", **{Keys.OPENED_SESSION: opened, Keys.SESSION: OPENED})
    assert not at.exception, at.exception
    said = " ".join(unescaped(w.value) for w in at.main.warning)
    assert "no longer in the session library" in said and "Restore it on the Sessions page" in said
    assert not [b for b in at.button if b.key == "decision.save"]
