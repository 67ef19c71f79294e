"""End to end in a real browser: ``streamlit run app.py``, a deep link first, the sample session's advice (varied;
a stroke whose suggestion is not enough, with its warning, drivers and alternatives), upload a session, open a
novice stroke, move λ.

What AppTest cannot see: that the pages really render in Chromium, that a deep link (``/stroke``) as the very
first visit of a fresh server opens the page with its sidebar, that the upload widget works, and that the browser
console stays free of errors. Saves a screenshot of every page in a temporary folder, or in ``$NNFB_SCREENSHOTS_DIR``
(``./dev.sh screenshots`` makes the README's, in ``docs/screenshots/``).
Runs wherever Debian's Chromium is at /usr/bin/chromium (CI installs it); skipped, with the reason, elsewhere.
"""

from __future__ import annotations

import os
import re
from pathlib import Path

import pytest

from tests.browser.dashboard import CHROMIUM, CHROMIUM_ARGS, ROOT, start_dashboard, stop, wait_healthy

SHOTS_ENV = "NNFB_SCREENSHOTS_DIR"
SESSION_CSV = ROOT / "sample_data" / "sessions" / "novice13_session2.csv"
# Streamlit's frontend, opened on a page's URL, first probes that page's path for its server endpoints and then the
# root (streamlit/streamlit#7074, open): two 404s in the console that say nothing about the app.
DEEP_LINK_PROBE = re.compile(r"status of 404 \(Not Found\) \(http://[^/]+/[\w-]+/_stcore/(health|host-config)\)$")
STARTUP_TIMEOUT = 60  # seconds until the server answers its health check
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
        "NNFB_MODEL_CACHE": str(tmp_path_factory.mktemp("models")),  # trains afresh, leaves no files behind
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
    """Where the screenshots go: ``$NNFB_SCREENSHOTS_DIR`` if set, else a temporary folder (the tree stays clean)."""
    chosen = os.environ.get(SHOTS_ENV, "").strip()
    folder = Path(chosen) if chosen else tmp_path_factory.mktemp("screenshots")
    folder.mkdir(parents=True, exist_ok=True)
    return folder


@pytest.fixture(scope="module")
def page(server, shots):
    with sync_api.sync_playwright() as playwright:
        browser = playwright.chromium.launch(executable_path=str(CHROMIUM), args=CHROMIUM_ARGS)
        context = browser.new_context(viewport={"width": 1500, "height": 1100})
        tab = context.new_page()
        tab.console_errors = []
        tab.on(
            "console",
            lambda message: (
                message.type == "error"
                and tab.console_errors.append(f"{message.text} ({message.location.get('url', '')})")
            ),
        )
        tab.on("pageerror", lambda error: tab.console_errors.append(str(error)))
        tab.server, tab.shots = server, shots
        yield tab
        browser.close()


def settle(page) -> None:
    """Wait until Streamlit has finished the current run (no running indicator, no spinner). Twice, 0.8 s apart:
    the running indicator shows a moment after a run starts, so one look right after a click can miss it."""
    for pause in (300, 800):
        page.wait_for_timeout(pause)
        page.wait_for_function(
            "() => !document.querySelector('[data-testid=\"stStatusWidget\"]') "
            "&& !document.querySelector('[data-testid=\"stSpinner\"]')",
            timeout=FIRST_PAGE_TIMEOUT,
        )
    page.wait_for_timeout(300)


def check_clean(page, name: str, screenshot: bool = True) -> None:
    assert page.locator('[data-testid="stException"]').count() == 0, f"{name}: the page shows an exception"
    errors = [e for e in page.console_errors if not DEEP_LINK_PROBE.search(e)]
    assert not errors, f"{name}: browser console errors: {errors}"
    if screenshot:
        page.wait_for_timeout(1500)  # tables and charts draw on a canvas a moment after the run ends
        page.screenshot(path=str(page.shots / f"{name}.png"))


def visible_cells(page, pattern: str) -> list[str]:
    """The texts of the table cells on screen that match ``pattern`` (the grid draws on a canvas; its accessible
    table holds the rows in view)."""
    cells = page.locator('[data-testid="stDataFrame"] td').all_inner_texts()
    return [c for c in cells if re.search(pattern, c)]


def open_page(page, title: str) -> None:
    page.locator('[data-testid="stSidebarNav"]').get_by_text(title, exact=True).click()
    settle(page)


def test_deep_link_then_upload_open_a_novice_stroke_and_move_lambda(page):
    expect = sync_api.expect
    expect.set_options(timeout=30_000)  # a busy CI machine: charts load lazily

    # The server's very first visit is a deep link: the Stroke page opens with the shared sidebar and its menu.
    page.goto(f"{page.server}/stroke")
    expect(page.get_by_role("heading", name="NNFB's suggestion")).to_be_visible(timeout=FIRST_PAGE_TIMEOUT)
    settle(page)
    sidebar = page.locator('[data-testid="stSidebar"]')
    expect(sidebar.get_by_text("1 · Training data")).to_be_visible()
    expect(sidebar.get_by_text(re.compile(r"trained on [\d,]+ strokes"))).to_be_visible()
    expect(page.locator('[data-testid="stSidebarNav"]').get_by_text("Tuning", exact=True)).to_be_visible()
    expect(page.get_by_text("Page not found")).to_have_count(0)
    assert page.url.rstrip("/").endswith("/stroke"), page.url
    check_clean(page, "deep link to /stroke", screenshot=False)
    page.get_by_role("button", name="Next novice stroke →").click()  # the first click after a deep link counts
    settle(page)
    expect(page.get_by_text(re.compile(r"novice stroke 2 of"))).to_be_visible()
    check_clean(page, "deep link, next stroke", screenshot=False)

    page.goto(page.server)
    expect(page.get_by_role("heading", name="Feedback for simulator strokes")).to_be_visible(timeout=FIRST_PAGE_TIMEOUT)
    settle(page)
    check_clean(page, "overview")

    # The sample session's advice: varied, and honest where it is not enough.
    open_page(page, "Session")
    main = page.locator('[data-testid="stMain"]')
    main.get_by_text("Novice strokes only").click()
    settle(page)
    sentences = visible_cells(page, r"^(Increase|Decrease) .+ from .+ to ")
    targets = {re.sub(r" \(experts: .*", "", s.split(" to ", 1)[1]) for s in sentences}
    assert len(sentences) >= 5 and len(targets) >= 2, sentences  # not one sentence for every stroke
    main.locator('[data-testid="stSelectbox"]').filter(has_text="NNFB's suggestion").click()
    page.get_by_role("option", name="Suggestion is not enough").click()
    settle(page)
    page.get_by_role("button", name="Open stroke").click()
    settle(page)
    expect(page.get_by_role("heading", name="NNFB's suggestion")).to_be_visible(timeout=60_000)
    expect(main.locator('[data-testid="stAlertContentWarning"]').first).to_contain_text("Not enough on its own")
    expect(main.locator('[data-testid="stAlertContentSuccess"]')).to_have_count(0)
    expect(main.locator('[data-testid="stText"]').filter(
        has_text="No single change within the experts' range makes this stroke expert-like")).to_be_visible()
    expect(page.get_by_role("heading", name="Why this stroke is novice-like")).to_be_visible()
    page.get_by_role("heading", name="Other changes to coach").scroll_into_view_if_needed()
    expect(page.get_by_role("heading", name="Other changes to coach")).to_be_visible()
    page.wait_for_timeout(1500)  # the tables draw a moment after they come into view
    assert visible_cells(page, r"^(acceleration|straightness|drill force|stroke length|duration|drill speed)"), \
        "the drivers table lists the stroke's metrics"
    assert visible_cells(page, r"^(Increase|Decrease) .+ from "), "the alternatives table lists other changes"
    check_clean(page, "stroke, not enough", screenshot=False)

    # Upload a session through the sidebar.
    sidebar.locator('[data-testid="stSelectbox"]').filter(has_text="Trainee session").click()
    page.get_by_role("option", name="Upload a session (CSV)…").click()
    settle(page)
    sidebar.locator('input[type="file"]').set_input_files(str(SESSION_CSV))
    expect(sidebar.get_by_text("Loaded 300 strokes from novice13_session2.csv")).to_be_visible(timeout=60_000)
    settle(page)

    open_page(page, "Session")
    expect(page.get_by_role("heading", name="Session", exact=True)).to_be_visible()
    expect(page.get_by_text("300 of 300")).to_be_visible()
    expect(page.locator('[data-testid="stPlotlyChart"]').first).to_be_visible()
    check_clean(page, "session")

    # Open the first novice stroke (the picker lists novice strokes first).
    page.get_by_role("button", name="Open stroke").click()
    settle(page)
    expect(page.get_by_role("heading", name="NNFB's suggestion")).to_be_visible(timeout=60_000)
    expect(page.get_by_text(re.compile(r"rated expert-like|novice stroke 1 of"))).to_be_visible()
    expect(page.get_by_text(re.compile(r"NNFB ran with λ = 0,"))).to_be_visible()  # the library's default

    # Move λ one step with the keyboard and see the suggestion recomputed with the new value.
    lam = sidebar.locator('[data-testid="stSlider"]').filter(has_text="λ — preference for small changes")
    lam.get_by_role("slider").focus()
    page.keyboard.press("ArrowRight")
    settle(page)
    expect(page.get_by_text(re.compile(r"NNFB ran with λ = 0\.01,"))).to_be_visible(timeout=30_000)
    box = main.locator('[data-testid="stAlertContentSuccess"], [data-testid="stAlertContentWarning"], '
                       '[data-testid="stAlertContentInfo"]').first
    expect(box).to_contain_text(re.compile(r"expert-like|No change possible"))
    sentence = main.locator('[data-testid="stText"]').filter(
        has_text=re.compile(r"^((Increase|Decrease) .+ from .+ to |No |Expert-like|Every metric)"))
    expect(sentence.first).to_be_visible()
    check_clean(page, "stroke")

    open_page(page, "Tuning")
    expect(page.get_by_role("heading", name="Allowed ranges (original units)")).to_be_visible()
    check_clean(page, "tuning")

    if page.locator('[data-testid="stSidebarNav"]').get_by_text("Report", exact=True).count():
        open_page(page, "Report")
        check_clean(page, "report")

    # A tiny run of the evaluation protocol, so the screenshot shows Tables 1-2 and Figure 4.
    open_page(page, "Benchmark")
    page.get_by_role("spinbutton", name="Training strokes per data set").fill("2500")
    page.get_by_role("spinbutton", name="Strokes scored per held-out novice").fill("10")
    page.get_by_role("button", name="Run the evaluation").click()
    expect(page.get_by_role("heading", name="Table 1 · Effectiveness")).to_be_visible(timeout=FIRST_PAGE_TIMEOUT)
    settle(page)
    expect(page.get_by_role("heading", name="Figure 4 · Effectiveness against time per suggestion")).to_be_visible()
    check_clean(page, "benchmark")
