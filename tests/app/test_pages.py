"""AppTest tests of the dashboard: the entry point and every page load, show their elements and react to widgets.

Each test runs ``app.py`` started on its page (``tests/app/apptest.py``); the environment (a small training
subset, no model files) is ``tests/app/conftest.py``'s.
"""

from __future__ import annotations

import json
import re

import pandas as pd
from streamlit.testing.v1 import AppTest

from nnfb import NOVICE_THRESHOLD, get_method
from tests.app.apptest import APP, ROOT, TIMEOUT, shown_tables, suggestion, unescaped
from tests.app.apptest import open_app as open_page

NNFB = get_method("nnfb")
SESSION_CSV = ROOT / "sample_data" / "sessions" / "novice13_session2.csv"


def nnfb_sentence(at: AppTest) -> str:
    return suggestion(at)[2]


TABLE_COLUMNS = {  # AppTest reports no key for display-only dataframes: find each table by a column of its own
    "session.table": "NNFB suggestion",
    "stroke.methods": "confidence after (network)",
    "tuning.stroke": "confidence after (network)",
    "benchmark.table1": "mean",
}


def method_table(at: AppTest, key: str):
    return next(df.value for df in shown_tables(at) if df.key == key or TABLE_COLUMNS[key] in df.value.columns)


def test_entry_point_opens_on_the_sample_data_with_a_trained_model():
    at = AppTest.from_file(APP, default_timeout=TIMEOUT).run()
    assert not at.exception, at.exception
    assert at.title[0].value == "Feedback for simulator strokes"
    metrics = {m.label: m.value for m in at.metric}
    assert metrics["Strokes in this session"] == "320"
    assert at.selectbox(key="nnfb.training_choice").value == "mastoidectomy.csv"
    assert at.selectbox(key="nnfb.session_choice").value == "novice13_session1.csv"
    assert at.number_input(key="nnfb.max_changes").value == 1
    assert set(at.pills(key="nnfb.methods").value) == {"rr", "ri", "sv", "ilp"}
    assert at.select_slider(key="nnfb.lam").value == NNFB.lam
    assert at.session_state["nnfb.eps"] == NNFB.eps  # the step size's slider is in the research view only
    assert not any(s.key == "nnfb.eps" for s in at.select_slider)
    summary = " ".join(unescaped(c.value) for c in at.caption)
    assert "trained on 2,500 strokes" in summary and "novice13_session1" in summary


def time_window(at: AppTest):
    """The Session page's time filter (its key ends with the session's fingerprint)."""
    return next(s for s in at.slider if s.label == "Time in the session (s)")


def test_session_page_shows_timeline_table_and_filters():
    at = open_page("pages/session.py")
    assert at.title[0].value == "Session"
    table = method_table(at, "session.table")
    assert {"stroke", "time (s)", "confidence", "NNFB suggestion", "drill force (N)", "duration (s)"} <= set(
        table.columns
    )
    assert len(table) == 320
    novice_count = int(at.metric[1].value.replace(",", ""))
    at.toggle(key="session.only_novice").set_value(True).run()
    assert not at.exception
    table = method_table(at, "session.table")
    assert len(table) == novice_count
    assert (table["confidence"] < NOVICE_THRESHOLD).all()
    assert table["NNFB suggestion"].str.len().gt(0).all()
    window = time_window(at)
    window.set_value((window.min, window.min + 30.0)).run()
    times = method_table(at, "session.table")["time (s)"]
    assert 0 < len(times) < novice_count and times.max() <= window.min + 30.0


def test_the_session_page_s_filters_are_kept_after_opening_a_stroke_and_coming_back():
    """An educator keeps the novice strokes whose suggestion is enough, in a time window, opens one of them and comes
    back: every filter was back to "all" (widget values are dropped when their page is left)."""
    at = open_page("pages/session.py")
    at.toggle(key="session.only_novice").set_value(True).run()
    at.selectbox(key="session.reach").set_value("reached").run()
    window = time_window(at)
    window.set_value((window.min, window.min + 100.0)).run()
    shown = at.metric[0].value
    assert not shown.startswith("320 of")
    at.button(key="session.open").click().run()
    assert at.title[0].value.startswith("Stroke ")
    at.switch_page("pages/session.py").run()
    assert not at.exception, at.exception
    assert at.toggle(key="session.only_novice").value is True
    assert at.selectbox(key="session.reach").value == "reached"
    assert time_window(at).value == (window.min, window.min + 100.0)
    assert at.metric[0].value == shown
    at.selectbox(key="nnfb.session_choice").set_value("novice13_session2.csv").run()  # another session's times
    assert not at.exception, at.exception
    other = time_window(at)
    assert other.value == (other.min, other.max)


def _shown(at: AppTest) -> str:
    """The stroke the Session page's "Open a stroke" picker shows, as it reads."""
    picker = at.selectbox(key="session.pick")
    return picker.options[picker.index]


def test_the_session_page_s_stroke_picker_follows_the_filters_and_the_session():
    """The "Open a stroke" picker kept the stroke it showed when the filters were set back (the first stroke of the
    narrowed list, not the stroke open on the Stroke page) and when another session was chosen (the same row number
    of another session, a stroke nobody picked). It shows the open stroke when the list has it, else the list's
    first; a stroke the educator picks stays while the list holds it."""
    at = open_page("pages/session.py")
    opened = _shown(at)  # the stroke the Stroke page opens (the session's first novice one)
    at.selectbox(key="session.reach").set_value("not_enough").run()
    narrowed = at.selectbox(key="session.pick").options
    assert opened not in narrowed and _shown(at) == narrowed[0]
    at.selectbox(key="session.reach").set_value("all").run()
    assert _shown(at) == opened
    at.selectbox(key="session.pick").select_index(3).run()
    chosen = _shown(at)
    assert chosen != opened and "novice" in chosen
    at.toggle(key="session.only_novice").set_value(True).run()  # the chosen (novice) stroke is still listed
    assert _shown(at) == chosen
    at.selectbox(key="nnfb.session_choice").set_value("novice13_session2.csv").run()
    assert not at.exception, at.exception
    first = at.selectbox(key="session.pick").options[0]
    assert _shown(at) == first and "novice" in first  # this session's first novice stroke
    at.button(key="session.open").click().run()
    assert at.title[0].value == first.split(" — ")[0]


def _every_text(at: AppTest) -> list[str]:
    """What the reader sees on the page and in the sidebar: texts, boxes, metrics and select boxes' choices."""
    kinds = ("markdown", "caption", "text", "info", "success", "warning", "error", "title", "subheader")
    out = [unescaped(str(e.value)) for kind in kinds for e in at.get(kind)]
    out += [f"{m.label} {m.value}" for m in at.metric]
    out += [str(o) for box in at.selectbox for o in box.options]
    return out


def test_a_session_of_one_stroke_is_one_stroke_on_every_page(tmp_path, monkeypatch):
    """A session of one stroke read "1 strokes" in the sidebar, the page captions, the session pickers, the Live
    page and the Tuning page's "1 novice strokes"."""
    import io

    from nnfb import load_strokes

    monkeypatch.setenv("NNFB_DB", str(tmp_path / "sessions.db"))
    frame = pd.read_csv(SESSION_CSV).head(1)
    frame["session"] = "one"
    table = load_strokes(io.BytesIO(frame.to_csv(index=False).encode()), name="one.csv")
    state = {"_nnfb.uploaded_session": (table, "one.csv"), "nnfb.session_choice": "upload", "nnfb.methods": []}
    at = open_page("pages/overview.py", **state)
    seen = {}
    for page in ("session", "stroke", "report", "tuning", "live", "sessions"):
        at.switch_page(f"pages/{page}.py").run()
        assert not at.exception, at.exception
        seen[page] = [t for t in _every_text(at) if re.search(r"(?<![\d,.])1 (novice )?strokes", t)]
    assert not {k: v for k, v in seen.items() if v}, seen
    assert any("1 stroke" in t for t in _every_text(at))  # the Sessions page lists it, in the singular


def test_session_page_opens_the_chosen_stroke():
    at = open_page("pages/session.py")
    picker = at.selectbox(key="session.pick")
    novice = [i for i, label in enumerate(picker.options) if "novice" in label]
    assert len(novice) >= 2  # novice strokes are listed first
    chosen = picker.options[novice[1]]
    picker.select_index(novice[1]).run()
    at.button(key="session.open").click().run()
    assert not at.exception
    assert at.title[0].value == chosen.split(" — ")[0]


def test_stroke_page_suggestion_reacts_to_lambda_and_c():
    at = open_page("pages/stroke.py", **{"nnfb.lam": 0.0, "nnfb.research": True})
    assert at.title[0].value.startswith("Stroke ")
    free = nnfb_sentence(at)
    assert " from " in free and "**" not in free  # the library's sentence, as text
    labels = [m.label for m in at.metric]
    assert "Confidence (neural network)" in labels and "Second opinion (random forest)" in labels
    table = method_table(at, "stroke.methods")
    assert {"method", "suggestion", "confidence after (network)", "second opinion (forest)", "time"} <= set(
        table.columns
    )
    assert table["time"].str.fullmatch(r"[\d,.]+ ms").all()
    assert len(table) == 1 + len(at.pills(key="nnfb.methods").value)
    assert (table["changes"] <= 1).all()

    assert any(
        c.value.startswith(
            f"NNFB ran with λ = 0 (preference for small changes), ε = {NNFB.eps:g} (step size) and at most C = 1"
        )
        for c in at.caption
    )
    at.select_slider(key="nnfb.lam").set_value(1.0).run()
    assert not at.exception
    # The caption is read back from the result's recorded parameters, so this proves the search reran with λ = 1.
    assert any(c.value.startswith("NNFB ran with λ = 1 (preference for small changes), ε = ") for c in at.caption)

    at.select_slider(key="nnfb.lam").set_value(0.0).run()
    at.number_input(key="nnfb.max_changes").set_value(3).run()
    assert not at.exception
    table = method_table(at, "stroke.methods")
    assert (table["changes"] <= 3).all()
    assert table["changes"].max() >= 2  # with λ = 0 and C = 3, some method uses more than one change


def test_stroke_page_navigation_and_what_if():
    at = open_page("pages/stroke.py")
    first = at.title[0].value
    at.button(key="stroke.next").click().run()
    assert at.title[0].value != first
    at.button(key="stroke.prev").click().run()
    assert at.title[0].value == first

    before = {m.label: m.value for m in at.metric}
    force = at.number_input(key="whatif.drill_force")
    at.number_input(key="whatif.drill_force").set_value(force.value + 0.4).run()
    assert not at.exception
    after = [m for m in at.metric if m.label == "Confidence (random forest)"]
    assert after and "from" in after[0].proto.delta
    assert any("drill force" in c.value for c in at.caption if unescaped(c.value).startswith("Changed:"))
    assert before  # the page showed its metrics before the edit too


def test_freezing_a_feature_removes_it_from_every_suggestion():
    at = open_page("pages/tuning.py")
    assert at.title[0].value == "Tuning"
    table = method_table(at, "tuning.stroke")
    suggested = table["suggestion"].iloc[0]  # NNFB's
    feature = next(
        f
        for f in ("stroke_length", "drill_speed", "acceleration", "duration", "straightness", "drill_force")
        if f.replace("_", " ") in suggested
    )
    label = feature.replace("_", " ")
    at.toggle(key=f"tuning.frozen.{feature}").set_value(True).run()
    assert not at.exception
    table = method_table(at, "tuning.stroke")
    # No sentence changes it (it may still be named as what holds a stroke back: "… which the suggestions may not
    # change").
    changes_it = rf"(?i)(?:increase|decrease) {label}"
    assert not table["suggestion"].str.contains(changes_it).any(), table["suggestion"].tolist()
    assert any(unescaped(c.value).startswith("In use — frozen: " + label) for c in at.caption)
    # The setting is shared: the Session page's suggestions for every novice stroke leave it alone too.
    at.switch_page("pages/session.py").run()
    assert not at.exception
    suggestions = method_table(at, "session.table")["NNFB suggestion"]
    assert suggestions.str.len().gt(0).any()
    assert not suggestions.str.contains(changes_it).any()


def test_tuning_rejects_an_inverted_range_and_keeps_the_settings():
    at = open_page("pages/tuning.py")
    at.number_input(key="tuning.lo.drill_force").set_value(5.0).run()
    assert not at.exception
    assert any("above the highest" in e.value for e in at.error)
    assert at.session_state["nnfb.bounds"] == {}
    at.number_input(key="tuning.lo.drill_force").set_value(0.5).run()
    assert not at.error
    assert at.session_state["nnfb.bounds"]["drill_force"][0] == 0.5
    table = method_table(at, "tuning.stroke")
    assert table["suggestion"].str.len().gt(0).all()
    at.button(key="tuning.reset").click().run()
    assert at.session_state["nnfb.bounds"] == {}


def test_a_kept_bound_the_simulator_cannot_produce_is_said_once_and_no_longer_once_it_is_fixed():
    """A bound kept from another model (here a lowest allowed drill force of -5) is ignored, and said so above every
    page. On the Tuning page it was said twice (by the frame, and again by the page after another change); once the
    educator had put it right, the frame still said "Ignoring the custom bounds: … -5 …"."""
    at = open_page("pages/tuning.py", **{"nnfb.bounds": {"drill_force": (-5.0, None)}})

    def ignored() -> list[str]:
        return [unescaped(w.value) for w in at.warning if "Ignoring the custom bounds" in unescaped(w.value)]

    assert len(ignored()) == 1 and "-5" in ignored()[0], ignored()
    at.toggle(key="tuning.frozen.duration").set_value(True).run()  # another change, the bad bound still there
    assert len(ignored()) == 1, ignored()
    at.number_input(key="tuning.lo.drill_force").set_value(0.1).run()
    assert not at.exception, at.exception
    assert not ignored()
    assert at.session_state["nnfb.bounds"] == {"drill_force": (0.1, None)}
    at.switch_page("pages/stroke.py").run()
    assert not ignored()


def test_one_bound_the_simulator_cannot_produce_is_refused_and_the_other_bounds_stay_applied():
    """With drill force capped at 0.6 N, a lowest allowed duration of -1 s was stored, and then every bound the
    educator had set was ignored (the inputs still showed 0.6 N). It is refused like an inverted range: the
    settings stay as they were, and the page says which bound and why."""
    at = open_page("pages/tuning.py")
    at.number_input(key="tuning.hi.drill_force").set_value(0.6).run()
    assert at.session_state["nnfb.bounds"] == {"drill_force": (None, 0.6)}
    at.number_input(key="tuning.lo.duration").set_value(-1.0).run()
    assert not at.exception, at.exception
    errors = [unescaped(e.value) for e in at.error]
    assert any(e.startswith("Not applied") and "duration" in e and "-1" in e for e in errors), errors
    assert at.session_state["nnfb.bounds"] == {"drill_force": (None, 0.6)}
    assert not [w for w in at.warning if "Ignoring the custom bounds" in unescaped(w.value)]
    at.number_input(key="tuning.lo.duration").set_value(0.1).run()
    assert not at.error
    assert at.session_state["nnfb.bounds"] == {"drill_force": (None, 0.6), "duration": (0.1, None)}


def test_an_upload_s_file_and_column_names_are_text_in_the_sidebar_never_markdown():
    """The sidebar's "Loaded … from FILE" and the file's warnings quote the user's file and column names: a column
    "**note** [x](http://evil.example)" is shown as written (escaped), not bold, not a link."""
    import pandas as pd

    hostile = "**note** [x](http://evil.example)"
    at = open_page("pages/session.py")
    at.selectbox(key="nnfb.session_choice").set_value("upload").run()
    frame = pd.read_csv(SESSION_CSV).assign(**{hostile: 1.0})
    at.file_uploader(key="nnfb.session_upload").set_value(("**x**.csv", frame.to_csv(index=False).encode(), "text/csv"))
    at.run()
    assert not at.exception, at.exception
    (loaded,) = [s.value for s in at.sidebar.success if "Loaded 300 strokes" in unescaped(s.value)]
    assert "from **x**.csv" in unescaped(loaded) and "**x**" not in loaded  # escaped: shown with its stars
    warned = [w.value for w in at.sidebar.warning if hostile in unescaped(w.value)]
    assert warned and all("**note**" not in w and "](http" not in w for w in warned), warned


def test_uploading_a_session_and_a_bad_file():
    at = open_page("pages/session.py")
    at.selectbox(key="nnfb.session_choice").set_value("upload").run()
    at.file_uploader(key="nnfb.session_upload").set_value(("mine.csv", SESSION_CSV.read_bytes(), "text/csv")).run()
    assert not at.exception
    assert any("Loaded 300 strokes from mine.csv" in unescaped(s.value) for s in at.sidebar.success)
    assert at.metric[0].value == "300 of 300"
    bad = b"participant,stroke,drill_force\nN1,1,abc\n"
    at.file_uploader(key="nnfb.session_upload").set_value(("broken.csv", bad, "text/csv")).run()
    assert not at.exception
    errors = [unescaped(e.value) for e in at.sidebar.error]
    assert errors and errors[0].startswith("Not loaded — ") and "broken.csv" in errors[0]
    assert at.metric[0].value == "300 of 300"  # the previous session stays under review
    # The uploaded session stays under review on the next page.
    at.button(key="session.open").click().run()
    assert not at.exception
    assert "session Uploaded: mine.csv" in unescaped(at.caption[0].value)


def test_sidebar_settings_survive_a_page_switch():
    at = open_page("pages/overview.py")
    at.select_slider(key="nnfb.lam").set_value(0.3).run()
    at.number_input(key="nnfb.max_changes").set_value(2).run()
    at.button(key="overview.open_session").click().run()
    assert not at.exception and at.title[0].value == "Session"
    at.button(key="session.open").click().run()
    assert not at.exception
    assert any(
        c.value.startswith("NNFB ran with λ = 0.3 (preference for small changes) and at most C = 2") for c in at.caption
    )


def test_uploading_a_bad_training_table_keeps_the_model():
    at = open_page("pages/overview.py")
    at.selectbox(key="nnfb.training_choice").set_value("upload").run()
    assert not at.exception
    at.file_uploader(key="nnfb.training_upload").set_value(("train.csv", SESSION_CSV.read_bytes(), "text/csv")).run()
    assert not at.exception
    errors = [unescaped(e.value) for e in at.sidebar.error]
    assert errors and "novice" in errors[0]  # a single novice's session cannot train a model
    assert any("trained on 2,500 strokes" in c.value for c in at.sidebar.caption)


def test_benchmark_page_runs_a_small_protocol():
    at = open_page("pages/benchmark.py", **{"nnfb.research": True})
    assert at.title[0].value == "Benchmark"
    at.number_input(key="benchmark.rows").set_value(1000)
    at.number_input(key="benchmark.strokes").set_value(10)
    at.multiselect(key="benchmark.methods").set_value(["nnfb", "rr"])
    at.button[0].click().run(timeout=300)
    assert not at.exception
    # A sample of 1,000 strokes is enough: the held-out novice still has the 10 strokes asked for scored (if not,
    # the data no longer tests this run).
    (result,) = at.session_state["benchmark.results"]
    for fold in result.folds:
        assert fold.n_evaluated == 10 and fold.n_train + fold.n_test == 1000, fold
    assert [s.value for s in at.subheader][:2] == ["Table 1 · Effectiveness", "Table 2 · Time per suggestion"]
    table = method_table(at, "benchmark.table1")
    # the methods by the names the form and the figure give them, not the library's ids
    assert list(table.index.get_level_values("method")) == ["NNFB", "RR"]
    # one held-out novice (the default): the means alone, not "0.87 ± 0.00"
    assert not table.map(lambda cell: "±" in cell).any().any(), table
    assert table.map(lambda cell: 0 <= float(cell) <= 1).all().all()
    times = next(df.value for df in at.dataframe if list(df.value.index) == ["NNFB", "RR"])
    legend = [t["name"] for t in json.loads(at.get("plotly_chart")[0].proto.spec)["data"] if t.get("showlegend", True)]
    assert legend and all(name.split(" · ")[0] in {"NNFB", "RR"} for name in legend), legend
    assert times.map(lambda cell: bool(re.fullmatch(r"[\d,.]+ ± [\d,.]+ ms", cell))).all().all(), times
    assert not times.map(lambda cell: cell.startswith("0.000")).any().any()


def _small_benchmark(at: AppTest) -> None:
    at.number_input(key="benchmark.rows").set_value(1000)
    at.number_input(key="benchmark.strokes").set_value(10)
    at.multiselect(key="benchmark.methods").set_value(["nnfb", "rr"])


def test_the_benchmark_form_and_an_unfinished_run_are_kept_and_said_after_a_visit_to_another_page(monkeypatch):
    """The form was back to its defaults after a visit to another page (1 novice, 60 strokes, 8,000 rows, every
    method) under the results of the options chosen before; and a run stopped half-way (the educator left the page
    while it ran) left the earlier results on the page as if they were its own."""
    at = open_page("pages/benchmark.py", **{"nnfb.research": True})
    _small_benchmark(at)
    at.button[0].click().run(timeout=300)
    assert not at.exception, at.exception
    (done,) = at.session_state["benchmark.results"]
    at.switch_page("pages/overview.py").run()
    at.switch_page("pages/benchmark.py").run()
    assert at.number_input(key="benchmark.rows").value == 1000
    assert at.number_input(key="benchmark.strokes").value == 10
    assert at.multiselect(key="benchmark.methods").value == ["nnfb", "rr"]
    assert not at.warning

    import streamlit as st

    import ui.benchmark

    def stopped(*args, **kwargs):  # what leaving the page does to a run: Streamlit stops the script there
        st.stop()

    monkeypatch.setattr(ui.benchmark, "run_protocol", stopped)
    at.button[0].click().run(timeout=300)
    at.switch_page("pages/overview.py").run()
    at.switch_page("pages/benchmark.py").run()
    assert not at.exception, at.exception
    said = [unescaped(w.value) for w in at.main.warning]
    assert any("The last run did not finish" in w and "the results below are from the run before it" in w for w in said)
    assert at.session_state["benchmark.results"] == [done]
    at.run()  # said once: the next rerun is about the results as they are
    assert not at.main.warning


def test_sample_models_are_saved_and_reused_across_server_starts(tmp_path, monkeypatch):
    from ui import cache

    monkeypatch.setenv("NNFB_MODEL_CACHE", str(tmp_path))
    monkeypatch.setenv("NNFB_APP_TRAIN_ROWS", "1500")  # a model no other test trains
    at = open_page("pages/stroke.py")
    saved = list(tmp_path.iterdir())
    assert len(saved) == 1 and (saved[0] / "metadata.json").is_file()
    suggestion = nnfb_sentence(at)
    cache._trained.clear()  # as after a restart: only the saved files are left
    stamp = (saved[0] / "nn.npz").stat().st_mtime_ns
    at = open_page("pages/stroke.py")
    assert nnfb_sentence(at) == suggestion
    assert (saved[0] / "nn.npz").stat().st_mtime_ns == stamp  # loaded, not retrained and saved again


def test_advice_stays_where_experts_are_by_default_and_the_switch_says_so():
    at = open_page("pages/stroke.py")
    assert any(c.value.startswith("NNFB ran with") and "kept where experts are" in c.value for c in at.caption)
    at.toggle(key="nnfb.expert_range").set_value(False).run()
    assert not at.exception, at.exception
    assert not any("kept where experts are" in c.value for c in at.caption)
    assert nnfb_sentence(at)  # a suggestion, or a plain-words reason why there is none


def test_the_overview_s_quick_start_names_every_page_of_the_menu():
    # Live and Raw log were in the menu but not in the quick start
    from ui.nav import PAGES, RESEARCH_PAGES, available_pages

    at = open_page("pages/overview.py")
    quick_start = next(m.value for m in at.markdown if "**Choose the data**" in m.value)
    titles = [
        title for path, title, *_ in PAGES if path in available_pages(research=False) and path not in RESEARCH_PAGES
    ]
    missing = [t for t in titles if t != "Overview" and f"**{t}**" not in quick_start]
    assert not missing, missing


def test_the_overview_s_example_is_this_session_s_own_advice():
    """The Overview's example sentence was written by hand ("experts: 0.25–0.86 N") and disagreed with the sample
    model's own range (0.25–0.90 N): with a session under review it is NNFB's sentence for one of its strokes."""
    at = open_page("pages/overview.py")
    intro = unescaped(next(m.value for m in at.markdown if "one clear instruction per novice stroke" in m.value))
    found = re.search(r"such as \*“(.+?)”\* \(NNFB's advice for stroke (.+?) of this session\.\)", intro)
    assert found, intro
    example, stroke = found.groups()
    assert "(experts: " in example and "0.25–0.86 N" not in intro
    at.switch_page("pages/stroke.py").run()
    assert not at.exception, at.exception
    box, _, sentence = suggestion(at)
    if at.title[0].value == f"Stroke {stroke}":  # the Stroke page opens the first novice stroke
        assert box == "success" and sentence == example


def test_the_sample_s_expert_session_warns_that_the_model_has_seen_this_trainee():
    """The sample's expert session is a later session of E03, whose earlier sessions train the sample model: the
    Session page says, as a warning, that its confidence is optimistic for this trainee; the default novice
    session (N13, never trained on) does not."""
    at = open_page("pages/session.py", **{"nnfb.session_choice": "expert03_session7.csv"})
    assert not at.exception
    seen = [w.value for w in at.warning if "optimistic" in unescaped(w.value)]
    assert len(seen) == 1 and "E03" in unescaped(seen[0]), [w.value for w in at.warning]
    at = open_page("pages/session.py")
    assert not at.exception and not [w.value for w in at.warning if "optimistic" in unescaped(w.value)]
