"""Bad and hostile uploads in the dashboard (catalogue: tests/nnfb/bad_inputs), through AppTest's file uploader.

For every catalogued file uploaded as a session or as a training table: no exception; a rejected file's message
(the library's, after "Not loaded — ") is shown in the sidebar right under its uploader; the data under review,
the model and the settings stay exactly as they were. A file that loads replaces the data and says so.
The upload size limit is Streamlit's ``server.maxUploadSize`` (enforced by the browser and the upload endpoint,
which AppTest bypasses) backed by the loader's own ``max_bytes`` limit, tested here with a lowered limit.
"""

from __future__ import annotations

import re
import tomllib

import pytest
from streamlit.testing.v1 import AppTest

import nnfb.limits
from tests.app.apptest import ROOT, open_app, unescaped
from tests.nnfb.bad_inputs import BY_ID, CATALOGUE, PICKLE_MARKER, SCHEMAS, session_frame, to_csv
from tests.processes import fresh_python

SESSIONS = [c for c in CATALOGUE if c.role == "session"]
TRAINING = [c for c in CATALOGUE if c.role == "training"]


@pytest.fixture(scope="module", autouse=True)
def never_unpickled():
    PICKLE_MARKER.unlink(missing_ok=True)
    yield
    assert not PICKLE_MARKER.exists(), "a hostile upload was unpickled"


def _app() -> AppTest:
    at = open_app("pages/overview.py")
    # Settings that must survive every upload.
    at.select_slider(key="nnfb.lam").set_value(0.3).run()
    at.number_input(key="nnfb.max_changes").set_value(2).run()
    return at


def _state(at: AppTest) -> dict:
    return {
        # model summary and the session under review, as the reader sees them (user strings are escaped)
        "caption": [unescaped(c.value) for c in at.sidebar.caption],
        "lam": at.session_state["nnfb.lam"],
        "max_changes": at.session_state["nnfb.max_changes"],
        "bounds": at.session_state["nnfb.bounds"],
    }


def _message_under(at: AppTest, uploader_key: str, offset: int = 1):
    """The sidebar element ``offset`` places after the uploader (its message comes first, then its warnings)."""
    elements = list(at.sidebar)
    position = next(i for i, e in enumerate(elements) if getattr(e, "key", None) == uploader_key)
    return elements[position + offset]


def _upload(at: AppTest, key: str, name: str, data: bytes) -> None:
    at.file_uploader(key=key).set_value((name, data, "text/csv")).run()
    assert not at.exception, at.exception


def _upload_case(at: AppTest, key: str, case) -> tuple[str, dict, dict]:
    """Upload catalogue ``case`` with uploader ``key``: (file name, state before, state after)."""
    before = _state(at)
    name = f"{case.id}.csv"
    _upload(at, key, name, case.make())
    return name, before, _state(at)


@pytest.fixture(scope="module")
def session_app() -> AppTest:
    at = _app()
    at.selectbox(key="nnfb.session_choice").set_value("upload").run()
    _upload(at, "nnfb.session_upload", "good.csv", to_csv(session_frame()))
    assert "Reviewing:** Uploaded: good.csv — 12 strokes" in _state(at)["caption"][0]
    return at


@pytest.fixture(scope="module")
def training_app() -> AppTest:
    at = _app()
    at.selectbox(key="nnfb.training_choice").set_value("upload").run()
    return at


@pytest.mark.parametrize("case", SESSIONS, ids=lambda c: c.id)
def test_session_upload(case, session_app):
    at = session_app
    name, before, after = _upload_case(at, "nnfb.session_upload", case)
    shown = _message_under(at, "nnfb.session_upload")
    assert (after["lam"], after["max_changes"], after["bounds"]) == (
        before["lam"],
        before["max_changes"],
        before["bounds"],
    )
    model_before, model_after = (s["caption"][0].split("**Reviewing:**")[0] for s in (before, after))
    assert model_after == model_before  # a session upload never touches the model
    if not case.loads:
        assert type(shown).__name__ == "Error", shown
        assert unescaped(shown.value).startswith(f"Not loaded — {name!r}"), unescaped(shown.value)
        assert re.search(case.error, unescaped(shown.value)), (case.error, unescaped(shown.value))
        assert after["caption"] == before["caption"]  # the previous session stays under review
        return
    assert type(shown).__name__ == "Success" and f"Loaded 12 strokes from {name}" in unescaped(shown.value), shown
    # A file with several (participant, session) pairs is reviewed one session at a time: the first one.
    reviewed = "12 strokes" if "It holds" not in unescaped(shown.value) else "strokes"
    assert f"Reviewing:** Uploaded: {name}" in after["caption"][0] and reviewed in after["caption"][0]
    if case.warning:
        notes = _message_under(at, "nnfb.session_upload", offset=2)
        assert type(notes).__name__ == "Warning" and re.search(case.warning, unescaped(notes.value)), notes


@pytest.mark.parametrize("case", TRAINING, ids=lambda c: c.id)
def test_training_upload(case, training_app):
    at = training_app
    name, before, after = _upload_case(at, "nnfb.training_upload", case)
    assert (after["lam"], after["max_changes"]) == (before["lam"], before["max_changes"])
    if not case.loads:
        errors = [unescaped(e.value) for e in at.sidebar.error]
        assert errors and errors[0].startswith(f"Not loaded — {name!r}"), errors
        assert re.search(case.error, errors[0]), (case.error, errors[0])
        assert after["caption"] == before["caption"]  # same model, same session
        return
    assert f"trained on 60 strokes of Uploaded: {name}" in after["caption"][0], after["caption"]
    if case.warning:
        assert any(re.search(case.warning, unescaped(w.value)) for w in at.sidebar.warning), [
            w.value for w in at.sidebar.warning
        ]


def test_loader_limit_behind_the_upload(session_app, monkeypatch):
    """An upload over the loader's limit is refused with the size in the message, and nothing is replaced."""
    at = session_app
    before = _state(at)
    monkeypatch.setattr(nnfb.limits, "DEFAULT_MAX_BYTES", 500)
    data = to_csv(session_frame())
    _upload(at, "nnfb.session_upload", "large.csv", data)
    shown = _message_under(at, "nnfb.session_upload")
    assert type(shown).__name__ == "Error"
    assert re.search(
        rf"'large\.csv' is {len(data)} bytes, over the 500 bytes limit; split it", unescaped(shown.value)
    ), shown
    assert _state(at)["caption"] == before["caption"]


def _server_option(name: str) -> tuple[object, str]:
    """``server.<name>`` as the dashboard's .streamlit/config.toml sets it, and as Streamlit reads it (printed)."""
    config = tomllib.loads((ROOT / ".streamlit" / "config.toml").read_text(encoding="utf-8"))
    return config["server"][name], fresh_python(
        f"import streamlit.config as c; print(c.get_option('server.{name}'))", ROOT
    )


def test_streamlit_upload_limit_is_configured_and_read():
    limit_mb, read = _server_option("maxUploadSize")
    assert isinstance(limit_mb, int) and 1 <= limit_mb <= nnfb.limits.DEFAULT_MAX_BYTES // 2**20
    assert read == str(limit_mb)


def test_the_dashboard_watches_no_files():
    """A file watcher would walk the virtual environment inside the checkout at every start (BENCHMARKS.md,
    Dashboard): the dashboard's configuration turns it off, and Streamlit reads it so."""
    assert _server_option("fileWatcherType") == ("none", "none")


def test_hostile_pickle_upload_is_never_unpickled(session_app):
    # Renamed to .csv: the uploader's type filter already refuses a .pkl name.
    _upload(session_app, "nnfb.session_upload", "session.csv", BY_ID["pickle"].make())
    assert "is a Python pickle" in _message_under(session_app, "nnfb.session_upload").value
    assert not PICKLE_MARKER.exists()


@pytest.mark.parametrize("case", SCHEMAS, ids=lambda c: c.id)
def test_schema_upload(case, training_app):
    """A bad schema next to a good training table: the table is not used, the message names the schema file."""
    at = training_app
    _upload(at, "nnfb.training_upload", "good_train.csv", BY_ID["train_numeric_labels"].make())
    before = _state(at)
    try:
        at.file_uploader(key="nnfb.schema_upload").set_value((f"{case.id}.json", case.text, "application/json")).run()
        assert not at.exception, at.exception
        errors = [unescaped(e.value) for e in at.sidebar.error]
        assert errors and errors[0].startswith("Not loaded — ") and f"{case.id}.json" in errors[0], errors
        assert _state(at)["caption"] == before["caption"]
    finally:
        at.file_uploader(key="nnfb.schema_upload").set_value(None).run()
