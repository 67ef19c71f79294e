"""In a real browser: open the Raw log page, upload a raw simulator log, see its strokes on the trajectory and their
feedback; a bad log shows its one-line reason. Saves ``raw_log.png`` (1280×800) in ``$NNFB_SCREENSHOTS_DIR`` when it
is set (``docs/screenshots/``), else in a temporary folder.
"""

from __future__ import annotations

import re
from pathlib import Path

import pytest

from nnfb.trajectory import load_raw_log, log_to_strokes
from tests.browser.dashboard import ROOT, browser_api, console_errors, new_page, settle, until

RAW_LOG = ROOT / "sample_data" / "raw" / "novice_N02_30hz.csv"
FIRST_PAGE_TIMEOUT = 180_000  # ms: the first page (the sample models are loaded: see app_env)

pytestmark = pytest.mark.browser
sync_api = browser_api()


@pytest.fixture(scope="module")
def page(server, browser):
    tab = new_page(browser, viewport={"width": 1280, "height": 800})
    tab.goto(f"{server}/raw", timeout=FIRST_PAGE_TIMEOUT)
    # The first run loads (or trains) the sample model before the page draws (no status widget shows meanwhile).
    tab.get_by_role("heading", name="Raw log").wait_for(timeout=FIRST_PAGE_TIMEOUT)
    settle(tab)
    yield tab
    tab.context.close()


def check_clean(page, name: str) -> None:
    assert page.locator('[data-testid="stException"]').count() == 0, f"{name}: the page shows an exception"
    errors = console_errors(page)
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
    traces = chart.locator("g.scatterlayer g.trace")
    assert until(page, lambda: traces.count() >= expected)
    table = page.locator('[data-testid="stDataFrame"]')
    sync_api.expect(table).to_have_count(1, timeout=30_000)
    cells = table.locator("td")
    assert until(page, lambda: any(re.search(r" from .+ to ", c) for c in cells.all_inner_texts())), (
        "a novice stroke's suggestion is on screen"
    )
    page.screenshot(path=str(shots / "raw_log.png"))


def test_a_bad_log_shows_its_reason(page, tmp_path):
    bad = tmp_path / "bad.csv"
    bad.write_text("time,x,y\n0,1,2\n")
    upload(page, bad)
    main = page.locator('[data-testid="stMain"]')
    sync_api.expect(main).to_contain_text("column 'z' is missing", timeout=60_000)
    sync_api.expect(page.locator('[data-testid="stPlotlyChart"]')).to_have_count(0)
    check_clean(page, "bad raw log")
