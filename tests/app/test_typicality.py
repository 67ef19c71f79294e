"""The Tuning page's β (NNFB's weight of values typical of experts): "the model's" by default, showing its value;
another choice changes the advice every page shows, and the Report page's printed command gives it back."""

from __future__ import annotations

import json

import pytest
from streamlit.testing.v1 import AppTest

from nnfb.plausibility import PLAUSIBILITY_GRID
from tests.app.apptest import ROOT, open_app, shown_tables, suggestion
from tests.app.test_workflow import rerun_report_command

KEY = "nnfb.typicality"
TYPED = "nnfb.typicality_typed"  # the β typed after choosing "another value…" (ui.keys.Keys.TYPICALITY_TYPED)


def stroke_table(at: AppTest):
    return next(df.value for df in shown_tables(at) if "confidence after (network)" in df.value.columns)


def session_suggestions(at: AppTest) -> list[str]:
    return next(df.value for df in shown_tables(at) if "NNFB suggestion" in df.value.columns)[
        "NNFB suggestion"
    ].tolist()


def test_tuning_offers_the_models_beta_by_default_and_a_choice_changes_every_pages_advice():
    at = open_app("pages/tuning.py")
    box = at.selectbox(key=KEY)
    assert box.value == "model"  # the model's own
    assert box.options[0].startswith("the model's (") and "chosen on its training strokes" in box.options[0]
    assert "0 (none)" in box.options and "3" in box.options
    before_stroke = stroke_table(at)["suggestion"].iloc[0]
    at.switch_page("pages/session.py").run()
    before_session = session_suggestions(at)
    at.switch_page("pages/stroke.py").run()
    assert "chosen for this model" in " ".join(c.value for c in at.caption)

    at.switch_page("pages/tuning.py").run()
    at.selectbox(key=KEY).set_value(3.0).run()
    assert not at.exception, at.exception
    assert at.session_state[KEY] == 3.0
    after_stroke = stroke_table(at)["suggestion"].iloc[0]
    at.switch_page("pages/session.py").run()
    assert not at.exception, at.exception
    after_session = session_suggestions(at)
    assert after_session != before_session  # the Session page's advice follows the Tuning page's β
    at.switch_page("pages/stroke.py").run()
    captions = " ".join(c.value for c in at.caption)
    assert "Weight of typical expert values β = 3." in captions, captions
    assert suggestion(at)[2]
    # Back on the Tuning page the choice is still there (kept for the session, like the sidebar's λ).
    at.switch_page("pages/tuning.py").run()
    assert at.selectbox(key=KEY).value == 3.0
    assert (before_stroke, before_session) != (after_stroke, after_session)
    at.selectbox(key=KEY).set_value("model").run()
    at.switch_page("pages/session.py").run()
    assert session_suggestions(at) == before_session  # back to the model's own: the same advice as before


def test_another_beta_can_be_typed_and_changes_the_advice():
    """Beyond the grid: "another value…" shows a number input (from the model's own β, any β from 0 to 1e6); the
    typed β is the one the advice runs with, on the Tuning page's preview and on the Stroke page."""
    at = open_app("pages/tuning.py")
    assert TYPED not in [field.key for field in at.number_input]  # only once "another value…" is chosen
    before = stroke_table(at)["suggestion"].tolist()
    assert at.selectbox(key=KEY).options[-1] == "another value…"
    at.selectbox(key=KEY).set_value("other").run()
    assert not at.exception, at.exception
    field = at.number_input(key=TYPED)
    assert field.value == PLAUSIBILITY_GRID[0]  # starts at the model's own (on the sample: the grid's first)
    assert (field.min, field.max) == (0.0, 1e6) and "typical" in field.help
    assert stroke_table(at)["suggestion"].tolist() == before  # the model's own value: the same advice
    field.set_value(8.0).run()
    assert not at.exception, at.exception
    assert at.session_state[KEY] == "other" and at.session_state[TYPED] == 8.0
    after = stroke_table(at)["suggestion"].tolist()
    assert after != before
    at.switch_page("pages/stroke.py").run()
    assert "Weight of typical expert values β = 8." in " ".join(c.value for c in at.caption)
    # Kept for the session: back on the Tuning page the typed value is still chosen and still shown.
    at.switch_page("pages/tuning.py").run()
    assert at.selectbox(key=KEY).value == "other" and at.number_input(key=TYPED).value == 8.0
    assert stroke_table(at)["suggestion"].tolist() == after
    at.selectbox(key=KEY).set_value("model").run()
    assert TYPED not in [field.key for field in at.number_input]
    assert stroke_table(at)["suggestion"].tolist() == before


@pytest.mark.parametrize("beta", ["model", 3.0, 8.0])
def test_the_report_pages_command_gives_the_beta_and_reproduces_the_records(beta, tmp_path, monkeypatch):
    # With RR too, as the workflow test does: with NNFB alone the CLI trains the network only (another model id;
    # helper "repro" fixes that). 8.0 is typed ("another value…").
    chosen = {KEY: "other", TYPED: beta} if beta == 8.0 else {KEY: beta}
    at = open_app("pages/report.py", **chosen, **{"nnfb.methods": ["rr"]})
    shown = json.loads(next(j.value for j in at.json))
    code = next(c.value for c in at.code if c.value.startswith("python -m nnfb report"))
    assert ("--typicality" in code) == (beta != "model")
    if beta != "model":
        assert f"--typicality {beta!r}" in code
    again = rerun_report_command(code, ROOT, tmp_path / "again.json", monkeypatch)
    assert again["settings"]["model_id"] == shown["model_id"]
    applied = again["settings"]["method_params"]["nnfb"]["plausibility"]
    # The model's own is the one it chose at training (on the sample: the grid's first, BENCHMARKS.md).
    assert applied == (PLAUSIBILITY_GRID[0] if beta == "model" else beta)
    page = {
        str(s): m
        for s, m in zip(*(stroke_table_col(at, c) for c in ("stroke", "NNFB suggestion")), strict=True)
        if m.startswith(("Increase", "Decrease", "No "))
    }
    messages = {r["stroke"]: r["message"] for r in again["records"] if r["method"] == "nnfb"}
    assert page and all(messages[stroke] == message for stroke, message in page.items())


def stroke_table_col(at: AppTest, column: str) -> list:
    return next(df.value for df in shown_tables(at) if "NNFB suggestion" in df.value.columns)[column].tolist()
