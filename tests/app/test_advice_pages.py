"""The advice on the dashboard (issue 13): whether a suggestion is enough, shown honestly; why a stroke is novice
(drivers) and what else could be coached (alternatives); the ranges a suggestion is kept in, listed on the Tuning
page and shaded in the charts; what λ does; the model's held-out accuracy; and user strings shown as text.

Each test runs ``app.py`` started on its page (``tests/app/apptest.py``) on the sample data, with the small
training subset of ``tests/app/conftest.py``.
"""

from __future__ import annotations

import io
import json

import numpy as np
import pandas as pd
import pytest
from streamlit.testing.v1 import AppTest

from nnfb import LAMBDA_GRID, FeatureSpec, FeedbackSettings, generate_feedback, load_strokes
from nnfb.evaluation import DEFAULT_LAMBDAS
from tests.app.apptest import ROOT, open_app, shown_tables, suggestion, unescaped

FEATURES = ("stroke_length", "drill_speed", "acceleration", "duration", "straightness", "drill_force")
SESSION_CSV = ROOT / "sample_data" / "sessions" / "novice13_session1.csv"


def frame_with(at: AppTest, column: str) -> pd.DataFrame:
    """The first dataframe on the page with ``column`` (AppTest reports no key for display-only dataframes)."""
    return next(df.value for df in shown_tables(at) if column in df.value.columns)


def frames_with(at: AppTest, column: str) -> list[pd.DataFrame]:
    return [df.value for df in shown_tables(at) if column in df.value.columns]


def charts(at: AppTest) -> list[dict]:
    return [json.loads(node.proto.spec) for node in at.get("plotly_chart")]


def bands(figure: dict) -> dict[str, tuple[str, float, float]]:
    """The shaded band of every panel of a session figure: panel axis → (legend name, lower, upper)."""
    out = {}
    for trace in figure["data"]:
        if str(trace.get("legendgroup", "")).startswith("band: "):  # the violins are filled outlines too
            out[trace.get("yaxis", "y")] = (trace["name"], min(trace["y"]), max(trace["y"]))
    return out


def sample_bundle():
    """The models the app trained on the sample data for these tests (the server's shared cache, not retrained)."""
    from ui import cache

    table = cache.sample_table("mastoidectomy.csv")
    return cache.trained_bundle(table, 2500, 0, persist=False)


def open_session_filtered(choice: str, **state) -> AppTest:
    at = open_app("pages/session.py", **state)
    at.selectbox(key="session.reach").set_value(choice).run()
    assert not at.exception, at.exception
    return at


# -- honest outcomes ------------------------------------------------------------------------------------------


def test_a_stroke_whose_suggestion_is_not_enough_shows_a_warning_and_no_success_box():
    at = open_session_filtered("not_enough")
    column = frame_with(at, "makes it expert-like")["makes it expert-like"]
    assert len(column) > 0 and column.str.startswith("no").all(), column.tolist()
    at.button(key="session.open").click().run()
    assert not at.exception, at.exception
    kind, words, sentence = suggestion(at)
    assert kind == "warning" and not at.main.success, (kind, words)
    assert words.startswith("Not enough on its own")
    assert sentence.startswith(
        "No single change within the experts' range makes this stroke expert-like; the closest is to "
    ), sentence


def test_suggestions_that_reach_expert_are_a_success_and_the_filter_keeps_only_them():
    at = open_session_filtered("reached")
    column = frame_with(at, "makes it expert-like")["makes it expert-like"]
    assert len(column) > 0 and (column == "yes").all()
    at.button(key="session.open").click().run()
    kind, words, sentence = suggestion(at)
    assert kind == "success" and not at.main.warning
    assert words.startswith("This change makes the stroke expert-like") and sentence.startswith(
        ("Increase", "Decrease")
    )


def test_a_smaller_change_chosen_by_lambda_is_a_distinct_note():
    at = open_session_filtered("not_enough", **{"nnfb.lam": 0.3})
    picker = at.selectbox(key="session.pick")
    smaller = next(i for i, label in enumerate(picker.options) if "smaller change chosen" in label)
    picker.select_index(smaller).run()
    at.button(key="session.open").click().run()
    kind, words, sentence = suggestion(at)
    assert kind == "warning" and not at.main.success
    assert words.startswith("Smaller than needed") and "λ = 0.3" in words
    assert "the preference for small changes chose this smaller change" in sentence
    assert "; to make it expert-like, " in sentence


def test_with_every_metric_frozen_the_page_says_no_change_is_possible_and_marks_every_driver_frozen():
    at = open_app("pages/stroke.py", **{"nnfb.frozen": list(FEATURES)})
    kind, words, sentence = suggestion(at)
    assert kind == "info" and not at.main.success
    assert words.startswith("No change possible") and sentence.startswith("Every metric is frozen")
    everything = frames_with(at, "adds to confidence")[-1]
    assert len(everything) == len(FEATURES) and (everything["can it change?"] == "frozen: never changed").all()
    assert any("A frozen metric is among the three" in w.value for w in at.main.warning)


# -- drivers and alternatives ---------------------------------------------------------------------------------


def test_the_stroke_page_shows_the_drivers_and_the_alternatives_and_marks_a_frozen_driver():
    at = open_app("pages/stroke.py")
    top, everything = frames_with(at, "adds to confidence")
    assert len(top) == 3 and len(everything) == len(FEATURES)
    assert everything["adds to confidence"].is_monotonic_decreasing  # the metric holding the stroke back most first
    assert top.equals(everything.head(3))
    assert not everything["can it change?"].str.startswith("frozen").any()
    assert (
        everything.loc[everything["metric"] == "drill speed (mm/s)", "can it change?"]
        == "follows from stroke length / duration"
    ).all()
    alternatives = frame_with(at, "other change")
    assert 1 <= len(alternatives) <= 3
    assert alternatives["confidence after"].between(0, 1).all()
    assert (
        alternatives["makes it expert-like"] == np.where(alternatives["confidence after"] >= 0.5, "yes", "no")
    ).all()
    assert alternatives["other change"].str.match(r"(Increase|Decrease) ").all()
    _, _, sentence = suggestion(at)
    said_twice = alternatives["other change"].str.contains(r"\(confidence|confidence then", regex=True)
    assert not said_twice.any()  # said in its column
    assert alternatives["other change"].str.endswith(".").all()
    assert sentence not in set(alternatives["other change"])

    # Freeze the metric that holds the stroke back most: it stays a driver, marked, and the page says what it means.
    driver = top["metric"].iloc[0]
    feature = next(f for f in FEATURES if driver.startswith(f.replace("_", " ")))
    at = open_app("pages/stroke.py", **{"nnfb.frozen": [feature]})
    top = frames_with(at, "adds to confidence")[0]
    assert top["metric"].iloc[0] == driver and top["can it change?"].iloc[0] == "frozen: never changed"
    assert any("A frozen metric is among the three" in w.value for w in at.main.warning)
    assert feature.replace("_", " ") not in suggestion(at)[2].split(";")[0]


def test_a_metric_that_moves_with_the_change_is_shown_next_to_the_confidence():
    # With the other metrics frozen, the suggestion changes stroke length or duration, and drill speed follows.
    at = open_app("pages/stroke.py", **{"nnfb.frozen": ["acceleration", "straightness", "drill_force"]})
    for _ in range(20):  # the first novice stroke whose suggestion changes one of them
        _, _, sentence = suggestion(at)
        if "then becomes" in sentence:
            break
        at.button(key="stroke.next").click().run()
    assert "drill speed then becomes" in sentence, sentence
    follows = [t.value for t in at.main.text if t.value.startswith("What follows from the change: ")]
    assert len(follows) == 1 and "drill speed (mm/s): " in follows[0], follows
    assert follows[0].endswith("(it is stroke length / duration).")


# -- ranges: listed on the Tuning page, shaded in the charts --------------------------------------------------


def _ranges_of_the_run(bounds=None) -> dict:
    bundle = sample_bundle()
    session = load_strokes(SESSION_CSV, features=list(bundle.feature_names), schema=bundle.schema)
    settings = FeedbackSettings.create(max_changes=1, bounds=bounds or {})
    return generate_feedback(bundle, session, settings=settings, rows=[0]).settings["advice_ranges"]


def _check_ranges_table(at: AppTest, expected: dict) -> pd.DataFrame:
    table = frame_with(at, "applied from")
    assert len(table) == len(FEATURES)
    for (_, row), (name, ranges) in zip(table.iterrows(), expected["features"].items(), strict=True):
        assert row["metric"].startswith(name.replace("_", " "))
        for side in ("valid", "experts", "applied"):
            assert (row[f"{side} from"], row[f"{side} to"]) == pytest.approx(tuple(ranges[side]))
    return table


def test_the_tuning_page_lists_the_valid_experts_and_applied_range_of_every_metric_as_the_run_applied_them():
    at = open_app("pages/tuning.py")
    table = _check_ranges_table(at, _ranges_of_the_run())
    assert (table["set by"] == "experts' range").all()
    captions = [unescaped(c.value) for c in at.main.caption]
    assert captions.count("experts' range") == len(FEATURES)  # who set each applied range, next to its inputs
    assert sum(c.startswith("valid ") for c in captions) == len(FEATURES)
    assert sum(c.startswith("experts ") and " · all " in c for c in captions) == len(FEATURES)
    for j, name in enumerate(FEATURES):
        assert at.number_input(key=f"tuning.lo.{name}").value == pytest.approx(table["applied from"].iloc[j])
        assert at.number_input(key=f"tuning.hi.{name}").value == pytest.approx(table["applied to"].iloc[j])

    # An educator's bound is applied for that side only, and said to be the educator's.
    at.number_input(key="tuning.hi.drill_force").set_value(0.7).run()
    assert not at.exception, at.exception
    assert at.session_state["nnfb.bounds"] == {"drill_force": (None, 0.7)}
    table = _check_ranges_table(at, _ranges_of_the_run({"drill_force": (None, 0.7)}))
    force = table[table["metric"] == "drill force (N)"].iloc[0]
    assert force["applied to"] == 0.7 and force["set by"] == "lowest: experts' range; highest: your bound"
    at.button(key="tuning.reset").click().run()
    assert at.session_state["nnfb.bounds"] == {}
    assert at.number_input(key="tuning.hi.drill_force").value == pytest.approx(table["experts to"].iloc[5])


def test_the_charts_shade_the_applied_range_named_by_who_set_it():
    expected = _ranges_of_the_run()["features"]
    at = open_app("pages/stroke.py")
    profile = next(c for c in charts(at) if "This stroke against" in c["layout"]["title"]["text"])
    shaded = bands(profile)
    assert len(shaded) == len(FEATURES)
    for (name, low, high), feature in zip(shaded.values(), FEATURES, strict=True):
        assert name == "experts' range (5th–95th percentile)"
        assert (low, high) == pytest.approx(tuple(expected[feature]["applied"]))

    at = open_app("pages/session.py", **{"nnfb.bounds": {"drill_force": (0.3, 0.7)}})
    ranges = next(c for c in charts(at) if "metric by metric" in c["layout"]["title"]["text"])
    shaded = list(bands(ranges).values())
    assert [n for n, _, _ in shaded] == ["experts' range (5th–95th percentile)"] * 5 + ["allowed range"]
    assert shaded[-1][1:] == pytest.approx((0.3, 0.7))


# -- λ ----------------------------------------------------------------------------------------------------------


def test_the_advice_curve_shows_smaller_changes_as_lambda_rises():
    at = open_app("pages/tuning.py", **{"nnfb.research": True})
    curve = frame_with(at, "median change (experts' spreads)")
    assert list(curve["λ"]) == list(LAMBDA_GRID)
    size = curve["median change (experts' spreads)"].to_numpy()
    assert (np.diff(size) <= 1e-12).all(), size  # non-increasing in λ
    assert size[0] >= 3 * size[-1]  # across the slider the median change differs at least threefold
    assert curve["share made expert-like"].between(0, 1).all()
    figure = next(c for c in charts(at) if "preference for small changes" in c["layout"]["xaxis"]["title"]["text"])
    assert figure["layout"]["yaxis"]["title"]["text"] == "median change (experts' spreads)"
    assert not frames_with(at, "mean metrics changed")  # the paper's Figure 3 waits until asked for
    at.toggle(key="tuning.figure3").set_value(True).run()
    assert not at.exception, at.exception
    assert list(frame_with(at, "mean metrics changed")["λ"]) == list(DEFAULT_LAMBDAS)
    # Figure 3's log axis has a tick at every λ swept, written as the value (not a log axis' "2 5 2 5").
    figure3 = next(c for c in charts(at) if "λ — preference" in c["layout"]["xaxis"]["title"]["text"])
    assert figure3["layout"]["xaxis"]["ticktext"] == [f"{v:g}" for v in sorted(DEFAULT_LAMBDAS)]
    assert all("H(x_f)" not in str(t.get("name")) for t in figure3["data"])


def test_figure_3_is_in_the_research_view_only():
    at = open_app("pages/tuning.py")
    assert not any(t.key == "tuning.figure3" for t in at.toggle)


# -- the model's held-out accuracy ------------------------------------------------------------------------------


def test_the_sidebar_shows_the_models_held_out_accuracy():
    at = open_app("pages/overview.py")
    validation = sample_bundle().validation
    caption = next(c.value for c in at.sidebar.caption if c.value.startswith("**Held-out accuracy:**"))
    n = len(validation["participants"])
    assert f"{validation['accuracy']:.0%} right on {validation['n_strokes']:,} strokes of {n} participants" in caption


# -- user strings stay text -------------------------------------------------------------------------------------

HOSTILE_NAMES = {
    "stroke_length": "len **bold** _it_",
    "drill_force": "force [x](http://127.0.0.1:9/t.png)",
    "acceleration": "acc <b>x</b> :material/home:",
    "straightness": "www.evil.example",
}
HOSTILE_IDS = ["**7**", "www.x.example", ":material/home:", "![p](http://127.0.0.1:9/p.png)", "<img src=x>"]
HOSTILE_PIECES = ("**bold**", "](http", "<b>", ":material/home:", "www.", "![p]", "<img", "**7**")


def _csv(frame: pd.DataFrame) -> bytes:
    buffer = io.StringIO()
    frame.to_csv(buffer, index=False)
    return buffer.getvalue().encode()


def test_hostile_metric_names_and_stroke_ids_are_shown_as_text_never_as_markdown():
    sample = pd.read_csv(ROOT / "sample_data" / "mastoidectomy.csv")
    training = sample.groupby("participant").head(250).rename(columns=HOSTILE_NAMES)
    session = pd.read_csv(SESSION_CSV).head(60).rename(columns=HOSTILE_NAMES)
    session["stroke"] = [HOSTILE_IDS[i % len(HOSTILE_IDS)] + f" {i}" for i in range(len(session))]

    at = open_app("pages/overview.py")
    at.selectbox(key="nnfb.training_choice").set_value("upload").run()
    at.file_uploader(key="nnfb.training_upload").set_value(("hostile.csv", _csv(training), "text/csv")).run()
    assert not at.exception, at.exception
    at.selectbox(key="nnfb.session_choice").set_value("upload").run()
    at.file_uploader(key="nnfb.session_upload").set_value(("session.csv", _csv(session), "text/csv")).run()
    assert not at.exception, at.exception
    at.switch_page("pages/stroke.py").run()
    assert not at.exception, at.exception

    markdown = [
        n.value
        for n in at.main
        if type(n).__name__
        in ("Title", "Header", "Subheader", "Markdown", "Caption", "Success", "Warning", "Info", "Error")
    ]
    markdown += [m.label for m in at.metric]
    for text in markdown:
        assert not any(piece in unescaped(text) for piece in HOSTILE_PIECES), text
    labels = {FeatureSpec(name).label for name in HOSTILE_NAMES.values()}
    _, _, sentence = suggestion(at)
    assert any(label in sentence for label in labels), sentence  # the names, exactly, as text
    assert any(
        t.value.startswith("Stroke id: ") and t.value.removeprefix("Stroke id: ") in session["stroke"].tolist()
        for t in at.main.text
    )
    drivers = frames_with(at, "adds to confidence")[-1]
    assert labels <= set(drivers["metric"])
    alternatives = frame_with(at, "other change")
    assert alternatives["other change"].str.len().gt(0).all()

    for page in ("pages/overview.py", "pages/tuning.py"):
        at.switch_page(page).run()
        assert not at.exception, at.exception
        for node in at.main:
            if type(node).__name__ in ("Title", "Subheader", "Markdown", "Caption", "Success", "Warning", "Info"):
                assert not any(piece in unescaped(node.value) for piece in HOSTILE_PIECES), (page, node.value)
    for node in at.main:
        if type(node).__name__ in ("Title", "Subheader", "Markdown", "Caption", "Success", "Warning", "Info"):
            assert not any(piece in unescaped(node.value) for piece in HOSTILE_PIECES), node.value
    assert labels <= {t.value for t in at.main.text}
    widgets = [w.label for w in at.number_input] + [w.label for w in at.toggle]
    assert not any(piece in label for label in widgets for piece in HOSTILE_PIECES), widgets


def test_the_stroke_page_says_which_weight_of_typical_values_the_model_chose():
    at = open_app("pages/stroke.py")
    assert not at.exception, at.exception
    beta = sample_bundle().advice["plausibility"]
    caption = next(c.value for c in at.caption if c.value.startswith("NNFB ran with"))
    assert f"β = {beta:g}, chosen for this model" in caption


def test_a_schema_unit_is_text_in_the_what_if_inputs_help_also_next_to_a_plain_description():
    """With a plain description, the what-if input's tooltip put the value "as performed" with the schema's unit
    through Markdown unescaped: a unit ``![u](http://…)`` became an image fetched from that address."""
    unit = "![u](http://127.0.0.1:9/u.png)"
    schema = json.loads((ROOT / "sample_data" / "schema.json").read_text())
    schema["features"]["drill_force"].update(unit=unit, description="Force on the drill tip.")
    training = pd.read_csv(ROOT / "sample_data" / "mastoidectomy.csv").groupby("participant").head(250)
    at = open_app("pages/overview.py")
    at.selectbox(key="nnfb.training_choice").set_value("upload").run()
    at.file_uploader(key="nnfb.training_upload").set_value(("t.csv", _csv(training), "text/csv")).run()
    at.file_uploader(key="nnfb.schema_upload").set_value(("t.json", json.dumps(schema).encode(), "application/json"))
    at.run()
    assert not at.exception, at.exception
    at.switch_page("pages/stroke.py").run()
    assert not at.exception, at.exception
    helps = [w.help or "" for w in at.number_input if (w.key or "").startswith("whatif.")]
    assert any("Force on the drill tip." in unescaped(h) for h in helps), helps
    assert not [h for h in helps if "](http" in unescaped(h)], helps
