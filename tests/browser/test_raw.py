"""In a real browser: open the Raw log page, upload a raw simulator log, see its strokes on the trajectory and their
feedback; a bad log shows its one-line reason. Saves ``raw_log.png`` (1280×800) in ``$NNFB_SCREENSHOTS_DIR`` when it
is set (``docs/screenshots/``), else in a temporary folder.
"""

from __future__ import annotations

import os
import re
from pathlib import Path

import pytest

from nnfb.trajectory import load_raw_log, log_to_strokes
from tests.browser.dashboard import CHROMIUM, CHROMIUM_ARGS, ROOT, settle, start_dashboard, stop, wait_healthy

SHOTS_ENV = "NNFB_SCREENSHOTS_DIR"
RAW_LOG = ROOT / "sample_data" / "raw" / "novice_N02_30hz.csv"
DEEP_LINK_PROBE = re.compile(r"status of 404 \(Not Found\) \(http://[^/]+/[\w-]+/_stcore/(health|host-config)\)$")
STARTUP_TIMEOUT = 60
FIRST_PAGE_TIMEOUT = 180_000  # ms: the first page trains the models

pytestmark = pytest.mark.browser

if not CHROMIUM.exists():
    pytest.skip(
        "Chromium is not installed at /usr/bin/chromium (sudo apt-get install -y chromium)", allow_module_level=True
    )
sync_api = pytest.importorskip("playwright.sync_api", reason="the playwright Python package is not installed")


@pytest.fixture(scope="module")
def server(tmp_path_factory):
    log = (tmp_path_factory.mktemp("streamlit") / "server.log").open("w")
    env = {
        **os.environ,
        "NNFB_APP_TRAIN_ROWS": os.environ.get("NNFB_APP_TRAIN_ROWS", "4000"),
        "NNFB_MODEL_CACHE": str(tmp_path_factory.mktemp("models")),
        "NNFB_DB": str(tmp_path_factory.mktemp("library") / "sessions.db"),
        "PYTHONPATH": str(ROOT),
    }
    process, url = start_dashboard(env, log)
    if not wait_healthy(process, url, STARTUP_TIMEOUT):
        process.kill()
        log.close()
        pytest.fail(f"streamlit did not start; see {log.name}")
    yield url
    stop(process)
    log.close()


@pytest.fixture(scope="module")
def shots(tmp_path_factory) -> Path:
    chosen = os.environ.get(SHOTS_ENV, "").strip()
    folder = Path(chosen) if chosen else tmp_path_factory.mktemp("screenshots")
    folder.mkdir(parents=True, exist_ok=True)
    return folder


@pytest.fixture(scope="module")
def page(server):
    with sync_api.sync_playwright() as playwright:
        browser = playwright.chromium.launch(executable_path=str(CHROMIUM), args=CHROMIUM_ARGS)
        tab = browser.new_context(viewport={"width": 1280, "height": 800}).new_page()
        tab.console_errors = []
        tab.on(
            "console",
            lambda m: m.type == "error" and tab.console_errors.append(f"{m.text} ({m.location.get('url', '')})"),
        )
        tab.on("pageerror", lambda error: tab.console_errors.append(str(error)))
        tab.goto(f"{server}/raw", timeout=FIRST_PAGE_TIMEOUT)
        # The first run trains the sample model before the page draws (no status widget shows meanwhile).
        tab.get_by_role("heading", name="Raw log").wait_for(timeout=FIRST_PAGE_TIMEOUT)
        settle(tab)
        yield tab
        browser.close()


def check_clean(page, name: str) -> None:
    assert page.locator('[data-testid="stException"]').count() == 0, f"{name}: the page shows an exception"
    errors = [e for e in page.console_errors if not DEEP_LINK_PROBE.search(e)]
    assert not errors, f"{name}: browser console errors: {errors}"


def upload(page, path: Path) -> None:
    page.locator('[data-testid="stMain"] input[type="file"]').set_input_files(str(path))
    settle(page)


def test_upload_a_raw_log_and_see_its_strokes_and_feedback(page, shots):
    assert page.get_by_role("heading", name="Raw log").count() == 1
    upload(page, RAW_LOG)
    check_clean(page, "raw log uploaded")
    expected = len(log_to_strokes(load_raw_log(RAW_LOG)).strokes)
    found = page.locator('[data-testid="stMetric"]').filter(has_text="Strokes found")
    assert found.locator('[data-testid="stMetricValue"]').inner_text().strip() == str(expected)
    chart = page.locator('[data-testid="stPlotlyChart"]')
    sync_api.expect(chart).to_have_count(1, timeout=30_000)
    # one coloured line per stroke (plus the grey path between them) drawn in the chart's SVG
    chart.scroll_into_view_if_needed()
    page.wait_for_timeout(1500)
    assert chart.locator("g.scatterlayer g.trace").count() >= expected
    table = page.locator('[data-testid="stDataFrame"]')
    sync_api.expect(table).to_have_count(1, timeout=30_000)
    cells = table.locator("td").all_inner_texts()
    assert any(re.search(r" from .+ to ", c) for c in cells), "a novice stroke's suggestion is on screen"
    page.screenshot(path=str(shots / "raw_log.png"))


def test_a_bad_log_shows_its_reason(page, tmp_path):
    bad = tmp_path / "bad.csv"
    bad.write_text("time,x,y\n0,1,2\n")
    upload(page, bad)
    main = page.locator('[data-testid="stMain"]')
    sync_api.expect(main).to_contain_text("column 'z' is missing", timeout=60_000)
    sync_api.expect(page.locator('[data-testid="stPlotlyChart"]')).to_have_count(0)
    check_clean(page, "bad raw log")
