"""End to end in a real browser: ``streamlit run app.py``, upload a session, open a novice stroke, move λ.

What AppTest cannot see: that the pages really render in Chromium, that the upload widget works, and that the
browser console stays free of errors. Saves a screenshot of every page under ``docs/screenshots/``.
Runs wherever Debian's Chromium is at /usr/bin/chromium (CI installs it); skipped, with the reason, elsewhere.
"""

from __future__ import annotations

import os
import re
import socket
import subprocess
import sys
import time
import urllib.request
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
CHROMIUM = Path("/usr/bin/chromium")
SHOTS = ROOT / "docs" / "screenshots"
SESSION_CSV = ROOT / "sample_data" / "sessions" / "novice13_session2.csv"
CHROMIUM_ARGS = [
    "--headless",
    "--no-sandbox",
    "--disable-gpu",
    "--disable-background-networking",
    "--disable-component-update",
    "--no-first-run",
]
STARTUP_TIMEOUT = 60  # seconds until the server answers its health check
FIRST_PAGE_TIMEOUT = 180_000  # ms: the first page trains the models

pytestmark = pytest.mark.browser

if not CHROMIUM.exists():
    pytest.skip(
        "Chromium is not installed at /usr/bin/chromium (sudo apt-get install -y chromium)", allow_module_level=True
    )
sync_api = pytest.importorskip("playwright.sync_api", reason="the playwright Python package is not installed")


def free_port() -> int:
    with socket.socket() as sock:
        sock.bind(("127.0.0.1", 0))
        return sock.getsockname()[1]


@pytest.fixture(scope="module")
def server(tmp_path_factory):
    port = free_port()
    log = (tmp_path_factory.mktemp("streamlit") / "server.log").open("w")
    env = {
        **os.environ,
        "NNFB_APP_TRAIN_ROWS": os.environ.get("NNFB_APP_TRAIN_ROWS", "4000"),
        "NNFB_MODEL_CACHE": str(tmp_path_factory.mktemp("models")),  # trains afresh, leaves no files behind
        "PYTHONPATH": str(ROOT),
    }
    process = subprocess.Popen(
        [
            sys.executable,
            "-m",
            "streamlit",
            "run",
            "app.py",
            "--server.headless",
            "true",
            "--server.port",
            str(port),
            "--server.address",
            "127.0.0.1",
            "--browser.gatherUsageStats",
            "false",
        ],
        cwd=ROOT,
        env=env,
        stdout=log,
        stderr=subprocess.STDOUT,
    )
    url = f"http://127.0.0.1:{port}"
    deadline = time.monotonic() + STARTUP_TIMEOUT
    while True:
        try:
            with urllib.request.urlopen(f"{url}/_stcore/health", timeout=2) as response:
                if response.read().strip() == b"ok":
                    break
        except OSError:
            pass
        if process.poll() is not None or time.monotonic() > deadline:
            process.kill()
            log.close()
            pytest.fail(f"streamlit did not start; see {log.name}")
        time.sleep(0.3)
    yield url
    process.terminate()
    try:
        process.wait(timeout=10)
    except subprocess.TimeoutExpired:
        process.kill()
    log.close()


@pytest.fixture(scope="module")
def page(server):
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
        tab.goto(server)
        yield tab
        browser.close()


def settle(page) -> None:
    """Wait until Streamlit has finished the current run (no running indicator, no spinner)."""
    page.wait_for_timeout(300)
    page.wait_for_function(
        "() => !document.querySelector('[data-testid=\"stStatusWidget\"]') "
        "&& !document.querySelector('[data-testid=\"stSpinner\"]')",
        timeout=FIRST_PAGE_TIMEOUT,
    )
    page.wait_for_timeout(300)


def check_clean(page, name: str) -> None:
    assert page.locator('[data-testid="stException"]').count() == 0, f"{name}: the page shows an exception"
    assert not page.console_errors, f"{name}: browser console errors: {page.console_errors}"
    SHOTS.mkdir(parents=True, exist_ok=True)
    page.wait_for_timeout(1500)  # tables and charts draw on a canvas a moment after the run ends
    page.screenshot(path=str(SHOTS / f"{name}.png"))


def open_page(page, title: str) -> None:
    page.locator('[data-testid="stSidebarNav"]').get_by_text(title, exact=True).click()
    settle(page)


def test_upload_open_a_novice_stroke_and_move_lambda(page):
    expect = sync_api.expect
    expect.set_options(timeout=30_000)  # a busy CI machine: charts load lazily
    expect(page.get_by_role("heading", name="Feedback for simulator strokes")).to_be_visible(timeout=FIRST_PAGE_TIMEOUT)
    settle(page)
    check_clean(page, "overview")

    # Upload a session through the sidebar.
    sidebar = page.locator('[data-testid="stSidebar"]')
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
    expect(page.get_by_text(re.compile(r"NNFB ran with λ = 0\.001,"))).to_be_visible(timeout=30_000)
    main = page.locator('[data-testid="stMain"]')
    suggestion = main.locator('[data-testid="stAlertContentSuccess"], [data-testid="stAlertContentInfo"]').first
    expect(suggestion).to_contain_text(re.compile(r"(Increase|Decrease) .+ from .+ to |no change|No change"))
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
