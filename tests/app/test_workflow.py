"""The educator's workflow (issue 14), each bug of the walk with the test that showed it, and what was built on top:
one session of a file at a time, uploads kept in the library only when the educator says so, the models and
training tables a review used kept in the library (so "Open for review" works after a restart), decisions on the
Stroke page in the library and the report, plain words with a research view, and the Progress page's comparison.

The "held-out" data here is like the walk's: other metrics than the sample model's (``tip_force`` instead of
``drill_force``, and ``magnification``), a training table of 3,000 strokes and a file with three sessions of one
trainee (P11).
"""

from __future__ import annotations

import json
import re
import shlex

import pandas as pd
import pytest
import streamlit as st
from streamlit.testing.v1 import AppTest

from nnfb import SessionStore
from nnfb.export import plain_floats
from tests.app.apptest import ROOT, SESSIONS, heldout_training, open_app, shown_tables, three_sessions, unescaped

FEATURES = ("stroke_length", "drill_speed", "acceleration", "duration", "straightness", "drill_force")


@pytest.fixture
def library(tmp_path, monkeypatch) -> SessionStore:
    """An empty library of this test's own, and a fresh server (no model or table of another test in memory)."""
    monkeypatch.setenv("NNFB_DB", str(tmp_path / "sessions.db"))
    restart()
    return SessionStore(tmp_path / "sessions.db")


def restart() -> None:
    """What a server restart forgets: every cached model, table and result (the library file stays)."""
    st.cache_resource.clear()
    st.cache_data.clear()


def upload_training(at: AppTest, data: bytes, name: str = "train.csv") -> None:
    at.selectbox(key="nnfb.training_choice").set_value("upload").run()
    at.file_uploader(key="nnfb.training_upload").set_value((name, data, "text/csv")).run()
    assert not at.exception, at.exception


def upload_session(at: AppTest, data: bytes, name: str) -> None:
    at.selectbox(key="nnfb.session_choice").set_value("upload").run()
    at.file_uploader(key="nnfb.session_upload").set_value((name, data, "text/csv")).run()
    assert not at.exception, at.exception


def rerun_report_command(code: str, folder, out, monkeypatch) -> dict:
    """Run the Report page's printed command in ``folder`` (where its file names point), writing JSON to ``out``."""
    from nnfb.cli import main

    argv = shlex.split(code)[3:]
    argv[argv.index("--out") + 1] = str(out)
    monkeypatch.chdir(folder)
    assert main(argv) == 0
    return json.loads(out.read_text(encoding="utf-8"))


def model_caption(at: AppTest) -> str:
    return next(c.value for c in at.sidebar.caption if c.value.startswith("**Model:**"))


def table_with(at: AppTest, column: str) -> pd.DataFrame:
    return next(df.value for df in shown_tables(at) if column in df.value.columns)


# -- bug 1: the what-if editor after leaving the Stroke page -------------------------------------------------------


def test_what_if_keeps_the_stroke_values_after_leaving_the_stroke_page():
    at = open_app("pages/stroke.py")
    values = {f: at.number_input(key=f"whatif.{f}").value for f in FEATURES}
    assert all(v > 0 for v in values.values()), values
    at.switch_page("pages/session.py").run()
    at.switch_page("pages/stroke.py").run()
    assert not at.exception, at.exception
    assert {f: at.number_input(key=f"whatif.{f}").value for f in FEATURES} == values  # not 0 for every metric
    assert not any("Outside the range" in w.value for w in at.warning)
    # An edit survives the round trip too; opening another stroke fills the inputs from that stroke.
    at.number_input(key="whatif.drill_force").set_value(values["drill_force"] + 0.1).run()
    at.switch_page("pages/tuning.py").run()
    at.switch_page("pages/stroke.py").run()
    assert at.number_input(key="whatif.drill_force").value == pytest.approx(values["drill_force"] + 0.1)
    at.button(key="stroke.next").click().run()
    assert at.number_input(key="whatif.drill_force").value != pytest.approx(values["drill_force"] + 0.1)


def test_the_what_if_confidence_is_written_as_every_other_confidence():
    """An edit that leaves the stroke far from expert read "0.00" in the what-if box (two decimals of its own), where
    the sentences, the outcome box and the pickers write a tiny confidence with one significant digit."""
    at = open_app("pages/stroke.py")
    far = {"acceleration": 3000.0, "stroke_length": 30.0, "duration": 0.05, "straightness": 0.3, "drill_force": 1.5}
    for feature, value in far.items():
        at.number_input(key=f"whatif.{feature}").set_value(value)
    at.run()
    assert not at.exception, at.exception
    network = [m for m in at.metric if m.label == "Confidence (neural network)"][-1]  # the what-if's, after NNFB's
    assert re.fullmatch(r"< 0\.0001|0\.000[1-9]|0\.00[1-4]", network.value), network.value


# -- bug 2: the report reproduces itself ---------------------------------------------------------------------------


def test_the_report_page_command_reproduces_its_records_with_the_narrowed_ranges(tmp_path, monkeypatch):
    at = open_app("pages/report.py", **{"nnfb.methods": ["rr"], "nnfb.lam": 0.03})
    shown = json.loads(next(j.value for j in at.json))
    bounds = shown["effective_bounds"]
    for name, entry in bounds.items():  # the experts' range, inside the valid range, is what was applied
        assert entry["source"] == "experts", (name, entry)
        assert entry["valid"][0] <= entry["lower"] < entry["upper"] <= entry["valid"][1]
    assert any(entry["upper"] < entry["valid"][1] for entry in bounds.values())  # narrowed, not the valid range
    code = next(c.value for c in at.code if c.value.startswith("python -m nnfb report"))
    assert "--train-rows 2500" in code and "--expert-range 0.05" in code and "--lambda 0.03" in code
    again = rerun_report_command(code, ROOT, tmp_path / "again.json", monkeypatch)
    assert again["settings"]["model_id"] == shown["model_id"]  # the same model: same subset, same seed
    assert again["settings"]["effective_bounds"] == plain_floats(bounds)  # as the report's JSON writes numbers
    messages = {(r["stroke"], r["method"]): r["message"] for r in again["records"]}
    strokes = table_with(at, "NNFB suggestion")
    page = {
        str(s): m
        for s, m in zip(strokes["stroke"], strokes["NNFB suggestion"], strict=True)
        if re.match(r"(Increase|Decrease|No )", m)
    }
    assert page and all(messages[(stroke, "nnfb")] == message for stroke, message in page.items())


# -- bug 3: a dead end after a server restart ----------------------------------------------------------------------


def test_after_a_restart_a_stored_session_opens_with_the_model_it_was_reviewed_with(library, monkeypatch):
    at = open_app("pages/overview.py")
    upload_training(at, heldout_training())
    upload_session(at, three_sessions(), "p11.csv")
    assert any("Stored in the session library as sessions" in unescaped(s.value) for s in at.sidebar.success)
    stored = library.list_sessions(trainee="P11")
    assert [s.session for s in stored] == ["P11-S1", "P11-S2", "P11-S3"]
    assert {library.session_model(s.id).status for s in stored} == {"stored"}
    assert len(library.training_tables()) == 1 and library.training_tables()[0].name == "train.csv"

    restart()  # the uploaded table and its model are gone from memory; the library keeps them
    import ui.cache

    trained, real = [], ui.cache.load_or_train

    def load_or_train(table, *args, **kwargs):
        trained.append(table.name)
        return real(table, *args, **kwargs)

    monkeypatch.setattr(ui.cache, "load_or_train", load_or_train)
    at = open_app("pages/sessions.py")
    at.selectbox(key="sessions.chosen").set_value(stored[1].id).run()
    at.button(key="sessions.open").click().run()
    assert not at.exception, at.exception
    assert not at.error, [e.value for e in at.error]
    assert at.title[0].value == "Session" and "train.csv" not in trained  # the stored model, not retrained
    assert "Library #" in model_caption(at) or "kept in the session library" in model_caption(at)
    # trained on the uploaded table, not on the session it was opened with ("strokes of Library #2: P11 · P11-S2")
    trained_on = unescaped(model_caption(at)).split("**Reviewing:**")[0]
    assert "strokes of Library: train.csv" in trained_on and "P11-S2" not in trained_on, trained_on
    assert "magnification" in table_with(at, "NNFB suggestion").columns  # the session's own metrics
    assert at.selectbox(key="nnfb.training_choice").value == "stored-model"


def test_when_the_model_is_really_gone_the_message_says_so_and_what_to_do(library):
    at = open_app("pages/overview.py")
    upload_training(at, heldout_training())
    upload_session(at, three_sessions(), "p11.csv")
    (first, *_) = library.list_sessions(trainee="P11")
    library.erase_trainee("E01")  # a trainee of the training table: the models trained on it go with it
    assert library.session_model(first.id).status == "gone"
    restart()
    at = open_app("pages/sessions.py")
    at.selectbox(key="sessions.chosen").set_value(first.id).run()
    at.button(key="sessions.open").click().run()
    assert not at.exception, at.exception
    said = " ".join(t.value for t in at.main.text)
    assert "is no longer stored" in said and "retrain" in said, said
    assert "Rename or add the column" not in said
    # The sample model lacks the session's seventh metric: no "open with the current model" offer, and the
    # Sessions table and Progress say why it cannot rate them, instead of a bare "Left out" or "None".
    assert not any(b.key == "sessions.open_current" for b in at.button)
    frame = table_with(at, "source file")
    assert (frame.loc[frame["trainee"] == "P11", "current model"] == "other metrics (missing: drill force)").all()
    assert not frame.astype(str).isin(["None", "nan"]).any().any() or frame["rated novice (model)"].isna().any()
    assert all(df.proto.placeholder == "" and df.proto.HasField("placeholder") for df in at.dataframe)
    at.switch_page("pages/progress.py").run()
    at.selectbox(key="progress.trainee").set_value("P11").run()
    assert not at.exception, at.exception
    assert not any(w.value.startswith("Left out") for w in at.warning)
    assert any("P11-S1" in t.value and "missing drill force" in t.value for t in at.main.text)


# -- bug 4: a training upload does not review its own participants ------------------------------------------------


def test_a_training_upload_reviews_none_of_its_participants_and_says_once_what_to_upload(library):
    at = open_app("pages/session.py")
    upload_training(at, heldout_training())
    caption = model_caption(at)
    assert "participant" not in caption.split("**Reviewing:**")[1] and "no session yet" in caption, caption
    notes = [n.value for n in [*at.warning, *at.info] if "sample session" in n.value.lower()]
    assert len(notes) == 1 and "upload a session recorded with them" in notes[0], notes
    assert not any("does not fit" in w.value for w in at.warning)
    upload_session(at, three_sessions(), "p11.csv")
    assert not any("sample session" in n.value.lower() for n in [*at.warning, *at.info])
    assert at.title[0].value == "Session"


# -- bug 5: one session of a file at a time ------------------------------------------------------------------------


def test_a_file_with_several_sessions_is_reviewed_one_session_at_a_time(library):
    at = open_app("pages/session.py")
    upload_session(at, three_sessions(with_magnification=False), "p11.csv")
    assert any("It holds 3 sessions" in unescaped(s.value) for s in at.sidebar.success)
    picker = at.selectbox(key="nnfb.pick")
    assert picker.options == ["P11 · P11-S1 (320 strokes)", "P11 · P11-S2 (300 strokes)", "P11 · P11-S3 (280 strokes)"]
    assert len(table_with(at, "NNFB suggestion")) == 320
    picker.select_index(2).run()
    assert len(table_with(at, "NNFB suggestion")) == 280
    for page in ("pages/stroke.py", "pages/live.py", "pages/report.py"):  # the same session on every page
        at.switch_page(page).run()
        assert not at.exception, (page, at.exception)
        assert at.selectbox(key="nnfb.pick").value == 2, page
    assert "Feedback report: P11, session P11-S3" in [t.value for t in at.text]


# -- bug 6: uploads are stored only when the educator says so, and it says so --------------------------------------


def test_uploads_are_stored_only_with_the_switch_on_and_the_switch_is_remembered(library):
    at = open_app("pages/session.py")
    at.selectbox(key="nnfb.session_choice").set_value("upload").run()
    assert at.toggle(key="nnfb.store_uploads").value is True
    at.toggle(key="nnfb.store_uploads").set_value(False).run()
    upload_session(at, (SESSIONS / "novice13_session2.csv").read_bytes(), "mine.csv")
    message = next(unescaped(s.value) for s in at.sidebar.success if "mine" in s.value)
    assert "Not stored in the session library" in message
    assert library.list_sessions() == []
    at.switch_page("pages/tuning.py").run()
    at.switch_page("pages/session.py").run()
    assert at.toggle(key="nnfb.store_uploads").value is False  # remembered across pages
    at.toggle(key="nnfb.store_uploads").set_value(True).run()
    upload_session(at, (SESSIONS / "novice13_session3.csv").read_bytes(), "again.csv")
    message = next(unescaped(s.value) for s in at.sidebar.success if "again" in s.value)
    (stored,) = library.list_sessions()
    assert f"Stored in the session library as session {stored.id}." in message


# -- educator decisions --------------------------------------------------------------------------------------------


def test_a_decision_is_stored_with_who_and_when_shown_and_put_in_the_report(library):
    at = open_app("pages/stroke.py", **{"nnfb.methods": ["rr"]})
    assert any(b.key == "decision.store" for b in at.button)  # the sample session is not in the library yet
    at.button(key="decision.store").click().run()
    assert not at.exception, at.exception
    (session,) = library.list_sessions()
    at.text_area(key="decision.note").input("Pressure first, then speed.").run()
    at.button(key="decision.save").click().run()
    assert not at.exception, at.exception
    (decision,) = library.decisions(session.id)
    assert decision.action == "accept" and decision.method == "nnfb" and decision.note == "Pressure first, then speed."
    assert decision.educator is None and decision.created_at  # local install: shown as "local"
    shown = " ".join(t.value for t in at.main.text)
    assert "Accepted the suggestion (NNFB: neural network, a value experts use) — local, " in shown, shown
    assert "— local, " in shown and "Pressure first, then speed." in shown
    assert {b.key for b in at.get("download_button")} >= {"decision.csv", "decision.json"}
    # An edit is the educator's own change, marked as theirs.
    at.radio(key="decision.action").set_value("edit").run()
    at.selectbox(key="decision.metric").set_value("drill_force").run()
    at.number_input(key="decision.value").set_value(0.5).run()
    at.button(key="decision.save").click().run()
    assert not at.exception, at.exception
    (edited,) = library.decisions(session.id)
    assert edited.action == "edit" and edited.suggested_by == "educator" and edited.changes[0].to_value == 0.5
    assert len(library.decisions(session.id, history=True)) == 2  # history kept
    assert "the educator's advice, not a method's" in " ".join(t.value for t in at.main.text)
    at.switch_page("pages/report.py").run()
    assert not at.exception, at.exception
    assert any("1 educator decision from" in c.value for c in at.caption)
    strokes = table_with(at, "NNFB suggestion")
    assert strokes["decision"].str.len().gt(0).sum() == 1 if "decision" in strokes.columns else True


# -- plain words and the research view -----------------------------------------------------------------------------

RESEARCH_WORDS = re.compile(r"H\(x|x_f|L1 weight|ε|searched on|expert probability|effectiveness \(share", re.I)


def _texts(at: AppTest) -> list[str]:
    from google.protobuf.json_format import MessageToDict

    out = []
    for element in [*at.main, *at.sidebar]:
        proto = getattr(element, "proto", None)
        if proto is not None:
            out.append(json.dumps(MessageToDict(proto), ensure_ascii=False))
    for df in at.dataframe:
        out.extend(map(str, df.value.columns))
    return out


@pytest.mark.parametrize("page", ["overview", "session", "stroke", "tuning", "report", "live", "progress"])
def test_the_educator_s_path_has_no_research_words(page):
    at = open_app(f"pages/{page}.py")
    found = [m.group(0) for text in _texts(at) for m in [RESEARCH_WORDS.search(text)] if m]
    assert not found, found


def test_the_research_view_is_one_remembered_switch():
    from ui.nav import available_pages

    assert "pages/benchmark.py" not in available_pages(research=False)
    assert "pages/benchmark.py" in available_pages(research=True)
    at = open_app("pages/stroke.py", **{"nnfb.methods": ["ilp"]})
    assert "searched on" not in table_with(at, "suggestion").columns
    assert not any(s.key == "nnfb.eps" for s in at.select_slider)
    at.toggle(key="nnfb.research").set_value(True).run()
    assert {"searched on", "proven optimal", "time", "paper's name"} <= set(table_with(at, "suggestion").columns)
    assert any(s.key == "nnfb.eps" for s in at.select_slider)
    at.switch_page("pages/tuning.py").run()
    assert at.toggle(key="nnfb.research").value is True  # remembered across pages
    assert any(t.key == "tuning.figure3" for t in at.toggle)
    method = table_with(at, "suggestion")["method"].tolist()
    assert "random forest: best single split" in method  # ILP by what it does


# -- Progress: one stated model, two sessions side by side, the cohort ---------------------------------------------


def test_progress_compares_two_sessions_and_shows_the_cohort(library):
    for path in sorted(SESSIONS.glob("*.csv")):
        library.import_file(path)
    at = open_app("pages/progress.py")
    assert not at.exception, at.exception
    assert any("Every session is rated by one model" in unescaped(c.value) for c in at.caption)
    metrics = table_with(at, "experts' range")
    assert len(metrics) == len(FEATURES)
    a_label, b_label = at.selectbox(key="progress.compare_a").value, at.selectbox(key="progress.compare_b").value
    assert a_label != b_label
    inside = [c for c in metrics.columns if c.endswith("in experts' range")]
    assert len(inside) == 2 and metrics[inside].apply(lambda c: c.between(0, 1)).all().all()
    advice = table_with(at, "recurs")
    assert len(advice) >= 1 and advice["advice"].str.match(r"^(Increase|Decrease) ").all()
    cohort = table_with(at, "novice share, latest")
    assert set(cohort["trainee"]) == {"N13", "E03"}
    assert not cohort["change"].str.contains("-0|−0", regex=True).any()
    deltas = [m.proto.delta for m in at.metric]
    assert not any(re.fullmatch(r"[-−]0(\.0+)?( .*)?", d) for d in deltas), deltas


def test_metric_deltas_that_round_to_zero_are_grey_and_never_minus_zero():
    from ui.widgets import metric_delta

    assert metric_delta(-0.001, "-0.00 since the first") == {
        "delta": "no change",
        "delta_color": "off",
        "delta_arrow": "off",
    }
    assert metric_delta(-0.2, "-0.20 since the first")["delta_color"] == "normal"
    assert metric_delta(0.05, "+5 points", inverse=True)["delta_color"] == "inverse"


def test_times_are_milliseconds_with_two_significant_digits():
    from ui.figures import ms_table
    from ui.widgets import ms_text

    assert ms_text(0.000123) == "0.12 ms" and ms_text(0.0456) == "46 ms" and ms_text(1.234) == "1,200 ms"
    table = pd.DataFrame({"D1": ["0.000123456789 ± 0.000045678", "–"]}, index=["nnfb", "ilp"])
    assert ms_table(table)["D1"].tolist() == ["0.12 ± 0.046 ms", "–"]


def upload_table_with_schema(tmp_path, page: str = "pages/overview.py") -> tuple[AppTest, dict[str, bytes]]:
    """The held-out training table uploaded with a schema of other units (tip force in mN) and a frozen
    magnification, and trainee P11's sessions, all also written to ``tmp_path`` for the printed command; the app
    open on ``page``, with RR beside NNFB (a forest method: the command trains the dashboard's model kinds)."""
    schema = json.loads((ROOT / "sample_data" / "schema.json").read_text(encoding="utf-8"))
    schema["features"]["tip_force"] = {**schema["features"].pop("drill_force"), "unit": "mN"}
    schema["features"]["magnification"] = {"unit": "×", "mutable": False}
    files = {"train.csv": heldout_training(), "units.json": json.dumps(schema).encode(), "p11.csv": three_sessions()}
    for name, data in files.items():
        (tmp_path / name).write_bytes(data)
    at = open_app(page, **{"nnfb.methods": ["rr"]})
    at.selectbox(key="nnfb.training_choice").set_value("upload").run()
    at.file_uploader(key="nnfb.schema_upload").set_value(("units.json", files["units.json"], "application/json"))
    at.file_uploader(key="nnfb.training_upload").set_value(("train.csv", files["train.csv"], "text/csv")).run()
    assert not at.exception, at.exception
    upload_session(at, files["p11.csv"], "p11.csv")
    return at, files


def test_the_report_command_names_the_schema_uploaded_with_the_training_table(library, tmp_path, monkeypatch):
    """A schema uploaded beside the training table changes the model (here: magnification may not change, tip
    force is in mN), so the printed command must give it, or it trains another model (another id, other advice)."""
    at, _ = upload_table_with_schema(tmp_path, "pages/report.py")
    shown = json.loads(next(j.value for j in at.json))
    code = next(c.value for c in at.code if c.value.startswith("python -m nnfb report"))
    assert "--schema units.json" in code
    again = rerun_report_command(code, tmp_path, tmp_path / "again.json", monkeypatch)
    assert again["settings"]["model_id"] == shown["model_id"]  # the schema's model, not the schemaless one
    assert again["settings"]["effective_bounds"] == plain_floats(shown["effective_bounds"])
    assert (
        shown["effective_bounds"]["tip_force"]["unit"] == "mN"
        and not shown["effective_bounds"]["magnification"]["mutable"]
    )


# -- the printed command reproduces the report whatever the methods, and after a restart ---------------------------


def page_report(monkeypatch) -> list:
    """The reports the Report page builds from now on (appended as they are built), to compare with a rerun."""
    import ui.report

    made, real = [], ui.report.build_report

    def build_report(*args, **kwargs):
        made.append(real(*args, **kwargs))
        return made[-1]

    monkeypatch.setattr(ui.report, "build_report", build_report)
    return made


def records_of(document: dict) -> list[dict]:
    """A report JSON's records without their timings."""
    return [{k: v for k, v in r.items() if k != "seconds"} for r in document["records"]]


@pytest.mark.parametrize("baselines", [[], ["ilp"]], ids=["nnfb", "nnfb+ilp"])
def test_the_report_command_reproduces_the_model_and_records_of_a_subset_of_methods(baselines, tmp_path, monkeypatch):
    """The dashboard trains the network and the forest whatever the methods; the printed command must give the
    same model (same id) when the report has NNFB only, not a network-only model of another id."""
    from nnfb import render_report

    made = page_report(monkeypatch)
    at = open_app("pages/report.py", **{"nnfb.methods": baselines})
    code = next(c.value for c in at.code if c.value.startswith("python -m nnfb report"))
    assert f"--method {','.join(['nnfb', *baselines])} " in code
    page = json.loads(render_report(made[-1], "json"))
    assert page["settings"]["methods"] == ["nnfb", *baselines] and records_of(page)
    again = rerun_report_command(code, ROOT, tmp_path / "again.json", monkeypatch)
    assert again["settings"]["model_id"] == page["settings"]["model_id"]
    assert records_of(again) == records_of(page)


def report_of(at: AppTest, switch: bool = True) -> tuple[dict, str]:
    """The Report page's recorded settings and its printed command (``switch``: switch to the page first)."""
    if switch:
        at.switch_page("pages/report.py").run()
    assert not at.exception, at.exception
    code = next(c.value for c in at.code if c.value.startswith("python -m nnfb report"))
    return json.loads(next(j.value for j in at.json)), code


def test_a_table_kept_before_the_library_recorded_schema_names_says_to_name_the_schema(library, tmp_path, monkeypatch):
    """A training table kept with a schema by a library from before version 5 has no schema file name: after a
    restart its printed command names a placeholder, not nothing (which trained a model without the schema's
    units and frozen metric, under another id), and the page says to replace it; replaced, it is the same model."""
    import sqlite3

    at, files = upload_table_with_schema(tmp_path)
    before, _ = report_of(at)
    (kept,) = library.training_tables()
    with sqlite3.connect(library.path) as conn:  # as a version-4 library upgraded to 5 holds it
        conn.execute("UPDATE training_tables SET schema_name = NULL")

    restart()
    at = open_app("pages/overview.py", **{"nnfb.methods": ["rr"]})
    at.selectbox(key="nnfb.training_choice").set_value(f"table:{kept.key}").run()
    upload_session(at, files["p11.csv"], "p11.csv")
    shown, code = report_of(at)
    assert "--schema SCHEMA.json" in code, code
    assert any("replace SCHEMA.json" in t.value for t in at.text), [t.value for t in at.text]  # the page's notes
    assert shown["model_id"] == before["model_id"]
    again = rerun_report_command(code.replace("SCHEMA.json", "units.json"), tmp_path, tmp_path / "a.json", monkeypatch)
    assert again["settings"]["model_id"] == shown["model_id"]


def test_a_library_training_table_s_report_command_names_its_schema_after_a_restart(library, tmp_path, monkeypatch):
    """A training table uploaded with a schema and kept in the library: after a restart, chosen from the library,
    or its stored model opened with a session, the printed command still gives the schema file, so it trains the
    same model (same id, same units, the frozen metric still frozen)."""
    at, files = upload_table_with_schema(tmp_path)
    before, code = report_of(at)
    assert "--schema units.json" in code
    (kept,) = library.training_tables()
    stored = library.list_sessions(trainee="P11")

    restart()  # a new server: the uploaded table, its schema's name and its model are gone from memory
    at = open_app("pages/overview.py", **{"nnfb.methods": ["rr"]})
    at.selectbox(key="nnfb.training_choice").set_value(f"table:{kept.key}").run()
    assert not at.exception, at.exception
    upload_session(at, files["p11.csv"], "p11.csv")
    shown, code = report_of(at)
    assert "--train train.csv" in code and "--schema units.json" in code, code
    assert shown["model_id"] == before["model_id"]  # the library's model of the table, with its schema
    again = rerun_report_command(code, tmp_path, tmp_path / "again.json", monkeypatch)
    assert again["settings"]["model_id"] == shown["model_id"]
    assert again["settings"]["effective_bounds"] == plain_floats(shown["effective_bounds"])
    assert not shown["effective_bounds"]["magnification"]["mutable"]

    restart()  # and the stored model, opened with a stored session on the Sessions page
    at = open_app("pages/sessions.py", **{"nnfb.methods": ["rr"]})
    at.selectbox(key="sessions.chosen").set_value(stored[1].id).run()
    at.button(key="sessions.open").click().run()
    assert not at.exception, at.exception
    assert at.selectbox(key="nnfb.training_choice").value == "stored-model"
    # The Report page with what opening put in the session state (AppTest cannot switch pages here: it formats
    # the sidebar's "Opened: …" choice outside the script run, where that label cannot be found).
    keys = ("nnfb.training_choice", "_nnfb.pinned_model", "nnfb.session_choice", "_nnfb.opened_session")
    at = open_app("pages/report.py", **{"nnfb.methods": ["rr"]}, **{k: at.session_state[k] for k in keys})
    shown, code = report_of(at, switch=False)
    assert "--schema units.json" in code, code
    again = rerun_report_command(code, tmp_path, tmp_path / "stored.json", monkeypatch)
    assert again["settings"]["model_id"] == shown["model_id"] == before["model_id"]
    assert again["settings"]["effective_bounds"] == plain_floats(shown["effective_bounds"])


def test_the_same_training_table_kept_under_two_schemas_is_two_library_choices(library, tmp_path, monkeypatch):
    """The library kept a training table once by its strokes: ``train.csv`` kept with ``units.json``, then
    uploaded again with a corrected ``b.schema.json`` (tip force in N, magnification changeable), trained with B
    for that run but came back from the library with A's schema and A's ``--schema`` after a restart. Now the
    sidebar offers both, each loads the model of its own schema and each one's command names its own schema."""
    at, files = upload_table_with_schema(tmp_path)
    first, code = report_of(at)
    assert "--schema units.json" in code
    schema = json.loads(files["units.json"])
    schema["features"]["tip_force"]["unit"] = "N"
    schema["features"]["magnification"]["mutable"] = True
    files["b.schema.json"] = json.dumps(schema).encode()
    (tmp_path / "b.schema.json").write_bytes(files["b.schema.json"])
    at.file_uploader(key="nnfb.schema_upload").set_value(("b.schema.json", files["b.schema.json"], "application/json"))
    at.file_uploader(key="nnfb.training_upload").set_value(("train.csv", files["train.csv"], "text/csv")).run()
    second, code = report_of(at, switch=False)
    assert "--schema b.schema.json" in code and second["model_id"] != first["model_id"]
    kept = {t.schema_name: t for t in library.training_tables()}
    assert set(kept) == {"units.json", "b.schema.json"}
    assert kept["units.json"].fingerprint == kept["b.schema.json"].fingerprint  # the same strokes

    restart()  # a new server: only the library remembers
    import ui.cache

    trained, real = [], ui.cache.load_or_train

    def load_or_train(table, *args, **kwargs):
        trained.append(table.name)
        return real(table, *args, **kwargs)

    monkeypatch.setattr(ui.cache, "load_or_train", load_or_train)
    for name, before, unit, frozen in (("b.schema.json", second, "N", False), ("units.json", first, "mN", True)):
        at = open_app("pages/overview.py", **{"nnfb.methods": ["rr"]})
        choice = at.selectbox(key="nnfb.training_choice")
        assert {o for o in choice.options if o.startswith("Library:")} == {
            "Library: train.csv (3,000 strokes, schema units.json)",
            "Library: train.csv (3,000 strokes, schema b.schema.json)",
        }
        choice.set_value(f"table:{kept[name].key}").run()
        assert not at.exception, at.exception
        upload_session(at, files["p11.csv"], "p11.csv")
        shown, code = report_of(at)
        assert "--train train.csv " in code and f"--schema {name} " in code, code
        assert shown["model_id"] == before["model_id"]  # the library's model of this schema, not retrained
        assert shown["effective_bounds"]["tip_force"]["unit"] == unit
        assert shown["effective_bounds"]["magnification"]["mutable"] is not frozen
    assert "train.csv" not in trained
    again = rerun_report_command(code, tmp_path, tmp_path / "again.json", monkeypatch)  # units.json's, as printed
    assert again["settings"]["model_id"] == first["model_id"]
