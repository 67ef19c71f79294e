"""The dashboard on an educator's own data, unlike the sample's (``tests/app/unseen.py`` makes it): other metric
names and units, 3 or 8 metrics, an integer count, a magnification to freeze, a session that is all expert-like, a
Windows-1252 file with accented names. Each test is a problem an educator saw (the walk of helper "unseenui").
"""

from __future__ import annotations

import re
from collections.abc import Iterator

import pandas as pd
import pytest
import streamlit as st
from streamlit.testing.v1 import AppTest

from tests.app import unseen
from tests.app.apptest import open_app, shown_tables, suggestion, unescaped
from ui.keys import Keys
from ui.raw import SAMPLE_KEY, UPLOAD_KEY
from ui.sessions import CHOSEN


@pytest.fixture(autouse=True)
def library(tmp_path, monkeypatch):
    """A library of the test's own; the models trained on the tables stay cached (same table, same model)."""
    monkeypatch.setenv("NNFB_DB", str(tmp_path / "sessions.db"))
    st.cache_data.clear()


def reviewing(train: bytes, session: bytes | None, page: str = "pages/overview.py", name: str = "mine.csv") -> AppTest:
    """The dashboard after the educator uploaded ``train`` (and ``session``), opened on ``page``."""
    at = open_app()
    at.selectbox(key=Keys.TRAINING).set_value("upload").run()
    at.file_uploader(key=Keys.TRAINING_UPLOAD).set_value(("train.csv", train, "text/csv")).run()
    assert not at.exception, at.exception
    if session is not None:
        at.selectbox(key=Keys.SESSION).set_value("upload").run()
        at.file_uploader(key=Keys.SESSION_UPLOAD).set_value((name, session, "text/csv")).run()
        assert not at.exception, at.exception
    if page != "pages/overview.py":
        at.switch_page(page).run()
        assert not at.exception, at.exception
    return at


def texts(at: AppTest) -> list[str]:
    """Every text of the page's main area, as the reader sees it."""
    parts = [
        e.value for kind in ("markdown", "caption", "text", "info", "warning", "success") for e in at.main.get(kind)
    ]
    return [" ".join(unescaped(str(p)).split()) for p in parts]  # Markdown's line breaks are spaces


SIX_LABELS = ("path length", "jerk", "idle time", "tool tilt", "n corrections", "magnification")


# -- the Overview spoke of drilling and drill force to an educator whose model has neither --------------------------


@pytest.mark.parametrize("session", [None, unseen.csv(unseen.session_all_expert())], ids=["no session", "all expert"])
def test_the_overview_names_the_model_s_own_metrics_and_calls_the_sample_s_example_one(session):
    at = reviewing(unseen.csv(unseen.training_six()), session)
    words = " ".join(texts(at))
    assert "drilling" not in words
    for mention in re.finditer("drill force", words):
        after = words[mention.start() : mention.start() + 200]
        assert "sample data" in after, after  # the illustration is the sample's, and says so
    glossary = next(t for t in texts(at) if "- **Stroke**:" in t)
    assert all(label in glossary for label in SIX_LABELS), glossary
    assert "stroke length" not in glossary


def test_the_overview_of_the_sample_keeps_its_example_unqualified():
    at = open_app()
    words = " ".join(texts(at))
    assert "sample data;" not in words
    assert "drill force" in words


# -- units: "30.6 °" on the Tuning page next to "1–23°" in the sentences ---------------------------------------------


def test_degrees_are_written_as_the_sentences_write_them_on_the_tuning_page():
    at = reviewing(unseen.csv(unseen.training_six()), unseen.csv(unseen.session_for(unseen.SIX)), "pages/tuning.py")
    shown = [t for t in texts(at) if "°" in t]
    assert shown, "the tool tilt's ranges are shown in degrees"
    assert not [t for t in shown if " °" in t], shown


# -- "Held-out accuracy: 86%" on a table of 86% novice strokes: as good as saying "novice" every time ---------------


def _accuracy_caption(at: AppTest) -> str:
    return next(c.value for c in at.sidebar.caption if "Held-out accuracy" in c.value)


def test_a_held_out_accuracy_on_imbalanced_classes_says_what_always_one_class_would_score():
    at = reviewing(unseen.csv(unseen.training_imbalanced()), None)
    caption = unescaped(_accuracy_caption(at))
    assert re.search(r'\d+% are novice strokes: saying "novice" every time would be right \d+% of the time', caption)


def test_a_held_out_accuracy_on_balanced_classes_is_said_alone():
    at = reviewing(unseen.csv(unseen.training_six()), None)
    assert "every time" not in _accuracy_caption(at)


# -- freezing the metric the advice used most: the advice avoids it and says so, and the box says what to unfreeze --


def _freeze(at: AppTest, feature: str) -> None:
    at.switch_page("pages/tuning.py").run()
    at.toggle(key=f"tuning.frozen.{feature}").set_value(True).run()
    assert not at.exception, at.exception
    assert feature in at.session_state[Keys.FROZEN]


def each_stroke(at: AppTest, n: int) -> Iterator[int]:
    """Open the Stroke page on each of the session's first ``n`` strokes in turn (its rows), yielding each row."""
    at.switch_page("pages/stroke.py").run()
    session_key = at.session_state[Keys.SESSION_KEY]
    for row in range(n):
        at.session_state[Keys.STROKE] = (session_key, row)
        at.run()
        yield row


def _suggestions(at: AppTest) -> list[str]:
    at.switch_page("pages/session.py").run()
    table = next(t.value for t in shown_tables(at) if "NNFB suggestion" in t.value.columns)
    return [s for s in table["NNFB suggestion"].astype(str) if s]


def test_a_frozen_metric_is_never_changed_and_the_stroke_it_holds_back_says_to_unfreeze_it():
    at = reviewing(unseen.csv(unseen.training_six()), unseen.csv(unseen.session_for(unseen.SIX)))
    changes = [s.split(". ")[0] for s in _suggestions(at)]
    assert any("jerk" in c for c in changes), "unfrozen, jerk is what the advice changes most often"
    _freeze(at, "jerk_m_s3")
    said = _suggestions(at)
    for sentence in said:  # jerk is only ever named as what may not change
        assert sentence.count("jerk") == sentence.count("which the suggestions may not change"), sentence
    assert any("What holds it back most is jerk" in s for s in said)
    boxes = []
    for _ in each_stroke(at, 30):
        kind, box, sentence = suggestion(at)
        if kind == "warning" and "What holds it back most is jerk" in sentence:
            boxes.append(box)
    assert boxes, "some strokes are held back most by the frozen jerk"
    assert all("unfreeze jerk on the Tuning page" in unescaped(b) for b in boxes), boxes


# -- the Raw log page let an educator pick a log, cut it, and only then said their model cannot rate its strokes ----


def test_the_raw_log_page_says_at_once_that_a_model_of_other_metrics_cannot_rate_a_log():
    at = reviewing(unseen.csv(unseen.training_six()), None, "pages/raw.py")
    said = " ".join(texts(at))
    assert "trained on other metrics" in said and "path length" in said, said
    assert UPLOAD_KEY not in [w.key for w in at.main.get("file_uploader")]
    assert SAMPLE_KEY not in [w.key for w in at.main.selectbox]


def test_the_raw_log_page_of_the_sample_model_offers_its_logs():
    at = open_app("pages/raw.py")
    assert SAMPLE_KEY in [w.key for w in at.main.selectbox]
    assert "trained on other metrics" not in " ".join(texts(at))


# -- the Report page's coaching points: "0–89.82 m/s³" beside a sentence that says "experts: 0–90 m/s³" -------------


def test_the_coaching_points_target_ranges_are_written_as_their_sentences_write_them():
    at = reviewing(unseen.csv(unseen.training_eight()), unseen.csv(unseen.session_for(unseen.EIGHT, seed=15)))
    at.switch_page("pages/report.py").run()
    assert not at.exception, at.exception
    table = next(t.value for t in shown_tables(at) if "coaching point" in t.value.columns)
    assert len(table) >= 2
    for _, row in table.iterrows():
        label = row["coaching point"].split(" ", 1)[1]
        quoted = re.findall(re.escape(label) + r" [^()]*\(experts: ([^;)]*)", row["its suggestion"])
        assert quoted, row["its suggestion"]
        assert row["target range"] == quoted[0], (row["target range"], row["its suggestion"])


# -- the what-if editor of 8 metrics: the 7th input sat under the 1st, and a long name pushed its input down --------


def _input_rows(at: AppTest) -> list[list[tuple[str, bool]]]:
    """The what-if inputs row by row: (key, whether its column aligns its content at the bottom)."""
    rows = []

    def walk(node) -> None:
        children = list(getattr(node, "children", {}).values())
        columns = [c for c in children if type(c).__name__ == "Column"]
        row = []
        for column in columns:
            for child in column.children.values():
                if type(child).__name__ == "NumberInput" and str(child.key).startswith("whatif."):
                    row.append((child.key, column.proto.vertical_alignment != 0))
        if row:
            rows.append(row)
        for child in children:
            if child not in columns:
                walk(child)

    walk(at.main)
    return rows


def test_the_what_if_inputs_of_many_metrics_are_rows_aligned_at_the_bottom():
    at = reviewing(
        unseen.csv(unseen.training_eight()), unseen.csv(unseen.session_for(unseen.EIGHT, seed=15)), "pages/stroke.py"
    )
    rows = _input_rows(at)
    names = [m.name for m in unseen.EIGHT]
    assert [key for row in rows for key, _ in row] == [f"whatif.{n}" for n in names]  # read left to right
    assert len(rows) == 2 and all(len(row) <= 6 for row in rows)
    assert all(bottom for row in rows for _, bottom in row)


# -- Progress opened on a sample trainee the educator's model cannot rate, not on the trainee under review ----------


def test_progress_opens_on_the_trainee_under_review_not_on_sample_sessions_of_other_metrics():
    parts = []
    for i in range(3):
        part = unseen.session_for(unseen.SIX, participant="T05", seed=30 + i)
        part["session"] = f"T05-S{i + 1}"
        parts.append(part)
    at = reviewing(unseen.csv(unseen.training_six()), unseen.csv(pd.concat(parts)), "pages/sessions.py")
    at.button(key="sessions.import_samples").click().run()  # 6 sample sessions, 5 of them of trainee N13
    assert not at.exception, at.exception
    at.switch_page("pages/progress.py").run()
    assert not at.exception, at.exception
    assert at.selectbox(key=Keys.PROGRESS_TRAINEE).value == "T05"
    assert not at.main.warning, [w.value for w in at.main.warning]  # every session shown is rated


# -- opening a sample session with the educator's model: "has the metrics ['stroke_length', ...]" (Python lists) ------


def test_a_session_of_other_metrics_says_which_in_plain_names_when_it_cannot_be_opened():
    at = reviewing(unseen.csv(unseen.training_six()), None, "pages/sessions.py")
    at.button(key="sessions.import_samples").click().run()
    choice = at.selectbox(key=CHOSEN)
    sample = next(i for i in choice.options if "N13" in str(i))
    choice.select(sample).run()
    at.button(key="sessions.open").click().run()
    assert not at.exception, at.exception
    said = [t.value for t in at.main.text if "recorded with other metrics" in t.value]
    assert said, [t.value for t in at.main.text]
    assert "[" not in said[0] and "stroke length" in said[0] and "path length" in said[0], said[0]


# -- few participants: "held out" strokes of the very trainees it trained on, and "calibrated on trainees it never saw"


def test_with_too_few_participants_to_hold_out_the_accuracy_and_calibration_say_whose_strokes_they_are():
    at = reviewing(unseen.csv(unseen.training_imbalanced()), None)  # 2 experts, 4 novices
    assert "participants it trained on" in _accuracy_caption(at)
    words = " ".join(texts(at))
    assert "calibrated on trainees it never saw" not in words
    assert "but of the trainees it trained on" in words


def test_with_participants_held_out_the_calibration_is_on_trainees_it_never_saw():
    at = reviewing(unseen.csv(unseen.training_six()), None)
    assert "participants it trained on" not in _accuracy_caption(at)
    assert "calibrated on trainees it never saw" in " ".join(texts(at))


# -- other scales: "%.4g" showed 21,500 µm as "2.15e+04" in the Tuning and what-if inputs ---------------------------


def _shown(widget) -> str:
    """A number input's value as it shows it (its printf format)."""
    return widget.proto.format % widget.value


@pytest.mark.parametrize("page", ["pages/tuning.py", "pages/stroke.py"])
def test_number_inputs_of_large_and_tiny_metrics_show_plain_numbers(page):
    at = reviewing(unseen.csv(unseen.training_scales()), unseen.csv(unseen.session_for(unseen.SCALES, seed=16)), page)
    inputs = [w for w in at.main.number_input if "tip_travel" in str(w.key) or "tremor" in str(w.key)]
    assert len(inputs) >= 2, [w.key for w in at.main.number_input]
    for widget in inputs:
        shown = _shown(widget)
        assert "e" not in shown.lower(), (widget.key, shown)
        assert widget.value == 0 or float(shown) != 0, (widget.key, shown)  # a tiny value keeps its digits
        assert abs(float(shown) - widget.value) <= 0.01 * abs(widget.value) + 1e-12, (widget.key, shown)


# -- whole-number metrics: the sentences said "0–4" corrections, the Tuning page "valid 0.00–8.00", "this stroke 3.00"


WHOLE = ("n_corrections", "magnification")  # every training stroke of training_six has whole numbers of both


def _captions(at: AppTest, start: str) -> list[str]:
    """The Tuning page's captions that start with ``start``, one per metric in the model's order."""
    return [t for t in texts(at) if t.startswith(start)]


def test_whole_number_metrics_are_written_without_decimals_on_the_tuning_page():
    at = reviewing(unseen.csv(unseen.training_six()), unseen.csv(unseen.session_for(unseen.SIX)), "pages/tuning.py")
    names = [m.name for m in unseen.SIX]
    for start in ("valid ", "experts ", "this stroke "):
        shown = _captions(at, start)
        assert len(shown) == len(names), (start, shown)
        for name, text in zip(names, shown, strict=True):
            if name in WHOLE:
                assert "." not in text, (name, text)  # "valid 0–8", "experts 0–3 · all 0–8", "this stroke 3"
    assert _captions(at, "valid ")[names.index("n_corrections")] == "valid 0–8"
    assert "." in _captions(at, "valid ")[names.index("idle_time_s")]  # other metrics keep their decimals
    for name in WHOLE:
        for side in ("lo", "hi"):
            widget = at.number_input(key=f"tuning.{side}.{name}")
            assert widget.step == 1, (widget.key, widget.step)


def test_the_what_if_and_decision_inputs_of_a_whole_number_metric_step_by_one_without_decimals():
    at = reviewing(unseen.csv(unseen.training_six()), unseen.csv(unseen.session_for(unseen.SIX)), "pages/stroke.py")
    for name in WHOLE:
        widget = at.number_input(key=f"whatif.{name}")
        assert widget.step == 1 and "." not in _shown(widget), (name, widget.step, _shown(widget))
        assert not re.search(r"\d\.\d", unescaped(widget.help)), widget.help  # "As performed: 3."
    assert "." in _shown(at.number_input(key="whatif.idle_time_s"))
    at.radio(key="decision.action").set_value("edit").run()
    at.selectbox(key="decision.metric").set_value("n_corrections").run()
    assert not at.exception, at.exception
    target = at.number_input(key="decision.value")
    assert target.step == 1 and "." not in _shown(target), (target.step, _shown(target))
    assert not re.search(r"\d\.\d", target.label), target.label  # "Target value (3 as performed)"


def test_the_schema_example_of_the_uploader_s_help_keeps_every_metric_of_the_table():
    """The help of 'Feature units and ranges (schema JSON, optional)' offers an example schema of one metric
    (drill_force). Saved next to the sample table, that schema trained a model of drill force alone (the other five
    metrics ignored, held-out accuracy 0.74): an educator who copies the example loses every other metric."""
    import json

    from nnfb.data import validate_frame
    from nnfb.schema import Schema
    from tests.conftest import SAMPLE

    at = open_app()
    at.selectbox(key=Keys.TRAINING).set_value("upload").run()
    example = json.loads(at.file_uploader(key=Keys.SCHEMA_UPLOAD).help.split("Example:", 1)[1])
    frame = pd.read_csv(SAMPLE / "mastoidectomy.csv", nrows=400).astype(str)
    table = validate_frame(frame, name="mine.csv", schema=Schema.from_dict(example), require_labels=True)
    assert len(table.feature_names) == 6, table.feature_names


def test_a_metric_the_schema_freezes_is_not_said_to_be_unfrozen_on_the_tuning_page():
    """The schema marks jerk as not changeable ("mutable": false). When it held a stroke back, the Stroke page
    said "Unfreeze it on the Tuning page", where its switch is disabled ("The schema marks this metric as not
    changeable"): the educator was sent to a switch that does not move."""
    import json

    schema = {"version": 2, "features": {m.name: {} for m in unseen.SIX}}
    schema["features"]["jerk_m_s3"] = {"mutable": False}
    at = open_app()
    at.selectbox(key=Keys.TRAINING).set_value("upload").run()
    at.file_uploader(key=Keys.SCHEMA_UPLOAD).set_value(
        ("train.schema.json", json.dumps(schema).encode(), "application/json")
    ).run()
    at.file_uploader(key=Keys.TRAINING_UPLOAD).set_value(("train.csv", unseen.csv(unseen.training_six()), "text/csv"))
    at.run()
    at.selectbox(key=Keys.SESSION).set_value("upload").run()
    session = unseen.csv(unseen.session_for(unseen.SIX))
    at.file_uploader(key=Keys.SESSION_UPLOAD).set_value(("mine.csv", session, "text/csv")).run()
    assert not at.exception, at.exception
    said = []
    for _ in each_stroke(at, 40):
        said += [w.value for w in at.main.warning if "among the three that hold this stroke back" in w.value]
    assert said, "jerk holds some strokes back"
    assert not any("Tuning page" in s for s in said), said[0]
    assert all("schema" in s for s in said), said[0]


def test_the_sidebar_says_each_warning_of_an_uploaded_training_table_once(tmp_path):
    """The unseen 8-metric table with its schema has two text columns (trial_id, notes): the sidebar showed the same
    'Ignored column …' box twice, one under the training uploader and one under the model's summary."""
    from tests.nnfb import unseen_tables

    unseen_tables.write(unseen_tables.wide(), tmp_path)
    folder = tmp_path
    at = open_app()
    at.selectbox(key=Keys.TRAINING).set_value("upload").run()
    at.file_uploader(key=Keys.SCHEMA_UPLOAD).set_value(
        ("wide.schema.json", (folder / "wide.schema.json").read_bytes(), "application/json")
    ).run()
    at.file_uploader(key=Keys.TRAINING_UPLOAD).set_value(("wide.csv", (folder / "wide.csv").read_bytes(), "text/csv"))
    at.run()
    assert not at.exception, at.exception
    said = [w.value for w in at.sidebar.warning]
    assert any("Ignored column" in unescaped(w) for w in said), said
    assert len(said) == len(set(said)), said


# -- a metric with negative values: the sentences said "experts: -8 to 11°", the Tuning page "valid -90.0–90.0°"


def test_ranges_with_a_negative_end_read_with_to_on_the_tuning_page():
    """README, "Ranges in words": a range with a negative end is written with "to", where a dash would read as a
    minus sign. The Tuning page's experts' range did; its valid range and the training table's range did not
    ("valid -90.0–90.0°", "all -27.1–24.2°")."""
    angle = unseen.Metric("needle_angle_deg", 1.0, -6.0, 5.0, lower=-90.0)
    metrics = (*unseen.THREE, angle)
    train = unseen.strokes(metrics, unseen.cohort(), seed=21)
    at = reviewing(unseen.csv(train), unseen.csv(unseen.session_for(metrics, seed=22)), "pages/tuning.py")
    valid = _captions(at, "valid ")[3]
    seen = _captions(at, "experts ")[3]
    assert re.fullmatch(r"valid -\d+\.\d to \d+\.\d°", valid), valid
    assert re.fullmatch(r"experts -\d+ to \d+° · all -\d+\.\d to \d+\.\d°", seen), seen
    assert _captions(at, "valid ")[0].count("–") == 1, _captions(at, "valid ")  # positive ranges keep the dash


def test_a_c_kept_from_the_sample_model_is_lowered_to_a_narrower_table_s_metrics_with_a_note():
    """C = 5 set on the sample model (5 changeable metrics), then a table of 3 metrics uploaded: C is lowered to 3,
    said under it, and the pages run at 3 (the sidebar offered up to 6 for any model)."""
    at = open_app()
    at.sidebar.number_input(key=Keys.MAX_CHANGES).set_value(5).run()
    at.selectbox(key=Keys.TRAINING).set_value("upload").run()
    at.file_uploader(key=Keys.TRAINING_UPLOAD).set_value(
        ("three.csv", unseen.csv(unseen.training_three()), "text/csv")
    ).run()
    assert not at.exception, at.exception
    c = at.sidebar.number_input(key=Keys.MAX_CHANGES)
    assert (c.value, c.max) == (3, 3)
    notes = [unescaped(box.value) for box in at.sidebar.info]
    assert any("C is now 3, not 5: this model's suggestions can change at most 3 of its 3 metrics." in n for n in notes)
