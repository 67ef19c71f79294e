"""End to end in a real browser, at 1280×800 (a laptop screen).

1. ``streamlit run app.py``, a deep link first, the sample session's advice (varied; a stroke whose suggestion is not
   enough, with its warning, drivers and alternatives), upload a session, open a novice stroke, move λ, the Tuning,
   Report and (in the research view) Benchmark pages.
2. The educator's whole workflow (issue 14): upload a training table and a file with three sessions, pick one, open
   its strokes, move λ, accept a suggestion with a note, restart the server, reopen the session from the library
   (with the model it was reviewed with), see the decision again, compare sessions on Progress and download the
   debrief.

What AppTest cannot see: that the pages really render in Chromium, that a deep link (``/stroke``) as the very
first visit of a fresh server opens the page with its sidebar, that the upload widget works, that nothing is cut at
1280 px, that a download arrives, and that the browser console stays free of errors. Saves a screenshot of every
page in a temporary folder, or in ``$NNFB_SCREENSHOTS_DIR`` (``./dev.sh screenshots`` makes the README's, in
``docs/screenshots/``).
Runs wherever Debian's Chromium is at /usr/bin/chromium (CI installs it); skipped, with the reason, elsewhere.
"""

from __future__ import annotations

import contextlib
import os
import re
from pathlib import Path

import pytest

from tests.app.apptest import heldout_training, three_sessions
from tests.browser.dashboard import (
    ROOT,
    SHOTS_ENV,
    browser_api,
    console_errors,
    new_page,
    running,
    settle,
    until,
)

SESSION_CSV = ROOT / "sample_data" / "sessions" / "novice13_session2.csv"
VIEWPORT = {"width": 1280, "height": 800}
FIRST_PAGE_TIMEOUT = 180_000  # ms: a first page trains the models (the sample models are loaded: see app_env)
NOTE = "Lighter pressure first, then speed <b>ok</b>"  # a note as an educator types it, markup included

pytestmark = pytest.mark.browser
sync_api = browser_api()


def new_tab(browser, url: str, shots: Path):
    """A new browser session (its own cookies and Streamlit session) at 1280×800, collecting console errors."""
    tab = new_page(browser, viewport=VIEWPORT, accept_downloads=True)
    tab.server, tab.shots = url, shots
    return tab


@pytest.fixture(scope="module")
def page(browser, server, shots):
    tab = new_tab(browser, server, shots)
    yield tab
    tab.context.close()


# Elements whose text is cut when it does not fit: buttons, tabs, metric values and labels, select boxes; with
# ``tables``, a table that scrolls sideways (a session's table of every metric may; the Stroke page's may not).
CUT = """(tables) => {
  const cut = [];
  const selectors = '[data-testid="stButton"] button p, [data-testid="stDownloadButton"] button p, '
    + '[data-testid="stMetricValue"] div, [data-testid="stMetricLabel"] p, [data-testid="stSelectbox"] div[value], '
    + 'button[role="tab"] p, [data-testid="stSidebarNav"] span';
  for (const el of document.querySelectorAll(selectors)) {
    if (el.offsetParent !== null && el.scrollWidth > el.clientWidth + 1) cut.push(el.innerText.trim());
  }
  for (const grid of tables ? document.querySelectorAll('[data-testid="stDataFrame"] .dvn-scroller') : []) {
    if (grid.scrollWidth > grid.clientWidth + 1) cut.push('a table wider than its frame');
  }
  return cut;
}"""


def check_clean(page, name: str, screenshot: bool = True, tables: bool = False) -> None:
    assert page.locator('[data-testid="stException"]').count() == 0, f"{name}: the page shows an exception"
    errors = console_errors(page)
    assert not errors, f"{name}: browser console errors: {errors}"
    cut = page.evaluate(CUT, tables)
    assert not cut, f"{name}: cut at {VIEWPORT['width']} px: {cut}"
    if screenshot:
        if os.environ.get(SHOTS_ENV):  # the README's: tables and charts draw on a canvas a moment after the run ends
            page.wait_for_timeout(1500)
        page.screenshot(path=str(page.shots / f"{name}.png"))


def visible_cells(page, pattern: str) -> list[str]:
    """The texts of the table cells on screen that match ``pattern`` (a dataframe's grid draws on a canvas; its
    accessible table holds the rows in view; a static table's cells are HTML)."""
    cells = page.locator('[data-testid="stDataFrame"] td, [data-testid="stTable"] td').all_inner_texts()
    return [c for c in cells if re.search(pattern, c)]


def open_page(page, title: str) -> None:
    page.locator('[data-testid="stSidebarNav"]').get_by_text(title, exact=True).click()
    settle(page)


def choose(page, container, label: str, option: str) -> None:
    """Pick ``option`` of the select box labelled ``label`` in ``container``."""
    box = container.locator('[data-testid="stSelectbox"]').filter(has_text=label).get_by_role("combobox")
    listed = page.get_by_role("option", name=option, exact=True)
    try:
        for _ in range(3):  # a click that lands while the box scrolls into view only focuses it
            box.click()
            with contextlib.suppress(sync_api.TimeoutError):
                page.get_by_role("listbox").wait_for(timeout=3000)
                break
        listed.click()
    except sync_api.TimeoutError as err:  # say what was offered instead
        page.screenshot(path=str(page.shots / "failed-choice.png"))
        raise AssertionError(
            f"{label!r} offers {page.get_by_role('option').all_inner_texts()}, not {option!r}"
        ) from err
    settle(page)


def upload(page, label: str, name: str, data: bytes) -> None:
    sidebar = page.locator('[data-testid="stSidebar"]')
    field = sidebar.locator('[data-testid="stFileUploader"]').filter(has_text=label)
    field.locator('input[type="file"]').set_input_files({"name": name, "mimeType": "text/csv", "buffer": data})


def lambda_right(page) -> None:
    """Move λ one step up with the keyboard."""
    lam = page.locator('[data-testid="stSidebar"] [data-testid="stSlider"]').filter(
        has_text="λ — preference for small changes"
    )
    lam.get_by_role("slider").focus()
    page.keyboard.press("ArrowRight")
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
    page.get_by_role("button", name="Next novice →").click()  # the first click after a deep link counts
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
    advice = r"^(Increase|Decrease) .+ from .+ to "
    until(page, lambda: len(visible_cells(page, advice)) >= 5)  # the grid draws a moment after the run
    sentences = visible_cells(page, advice)
    targets = {re.sub(r" \(experts: .*", "", s.split(" to ", 1)[1]) for s in sentences}
    assert len(sentences) >= 5 and len(targets) >= 2, sentences  # not one sentence for every stroke
    choose(page, main, "NNFB's suggestion", "Suggestion is not enough")
    page.get_by_role("button", name="Open stroke").click()
    settle(page)
    expect(page.get_by_role("heading", name="NNFB's suggestion")).to_be_visible(timeout=60_000)
    expect(main.locator('[data-testid="stAlertContentWarning"]').first).to_contain_text("Not enough on its own")
    expect(main.locator('[data-testid="stAlertContentSuccess"]')).to_have_count(0)
    expect(
        main.locator('[data-testid="stText"]').filter(
            has_text="No single change within the experts' range makes this stroke expert-like"
        )
    ).to_be_visible()
    expect(page.get_by_role("heading", name="Why this stroke is novice-like")).to_be_visible()
    page.get_by_role("heading", name="Other changes to coach").scroll_into_view_if_needed()
    expect(page.get_by_role("heading", name="Other changes to coach")).to_be_visible()
    # the tables draw a moment after they come into view
    drivers = r"^(acceleration|straightness|drill force|stroke length|duration|drill speed)"
    assert until(page, lambda: visible_cells(page, drivers)), "the drivers table lists the stroke's metrics"
    assert until(page, lambda: visible_cells(page, r"^(Increase|Decrease) .+ from ")), (
        "the alternatives table lists other changes"
    )
    check_clean(page, "stroke, not enough", screenshot=False)

    # Back on the Session page, its filters are as they were left (novice strokes whose suggestion is not enough).
    open_page(page, "Session")
    expect(page.get_by_text(re.compile(r"^\d+ of 320$"))).to_be_visible()
    expect(page.get_by_text("320 of 320")).to_have_count(0)
    choose(page, main, "NNFB's suggestion", "Every stroke")
    main.get_by_text("Novice strokes only").click()
    settle(page)
    expect(page.get_by_text("320 of 320")).to_be_visible()

    # Upload a session through the sidebar.
    choose(page, sidebar, "Trainee session", "Upload a session (CSV)…")
    upload(page, "Session CSV", SESSION_CSV.name, SESSION_CSV.read_bytes())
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
    expect(page.get_by_text(re.compile(r"NNFB ran with λ = 0 "))).to_be_visible()  # the library's default

    # Move λ one step with the keyboard and see the suggestion recomputed with the new value.
    lambda_right(page)
    expect(page.get_by_text(re.compile(r"NNFB ran with λ = 0\.01 "))).to_be_visible(timeout=30_000)
    box = main.locator(
        '[data-testid="stAlertContentSuccess"], [data-testid="stAlertContentWarning"], '
        '[data-testid="stAlertContentInfo"]'
    ).first
    expect(box).to_contain_text(re.compile(r"expert-like|No change possible"))
    sentence = main.locator('[data-testid="stText"]').filter(
        has_text=re.compile(r"^((Increase|Decrease) .+ from .+ to |No |Expert-like|Every metric)")
    )
    expect(sentence.first).to_be_visible()
    check_clean(page, "stroke", tables=True)

    open_page(page, "Tuning")
    expect(page.get_by_role("heading", name="Allowed ranges (original units)")).to_be_visible()
    check_clean(page, "tuning")
    # NNFB's β under the ranges: the model's own by default, with its value and how it was set.
    beta = main.locator('[data-testid="stSelectbox"]').filter(has_text="β — preference for values typical of experts")
    beta.scroll_into_view_if_needed()
    shown = re.compile(r"the model.s \(\d+(\.\d+)?, chosen on its training strokes\)")
    expect(beta.locator("input")).to_have_value(shown)  # the selected choice is the value of its input
    check_clean(page, "tuning-typicality")

    if page.locator('[data-testid="stSidebarNav"]').get_by_text("Report", exact=True).count():
        open_page(page, "Report")
        check_clean(page, "report")

    # A tiny run of the evaluation protocol, so the screenshot shows Tables 1-2 and Figure 4: research view only.
    expect(page.locator('[data-testid="stSidebarNav"]').get_by_text("Benchmark", exact=True)).to_have_count(0)
    sidebar.get_by_text("Research view").click()
    settle(page)
    open_page(page, "Benchmark")
    page.get_by_role("spinbutton", name="Training strokes per data set").fill("2500")
    page.get_by_role("spinbutton", name="Strokes scored per held-out novice").fill("10")
    page.get_by_role("button", name="Run the evaluation").click()
    expect(page.get_by_role("heading", name="Table 1 · Effectiveness")).to_be_visible(timeout=FIRST_PAGE_TIMEOUT)
    settle(page)
    expect(page.get_by_role("heading", name="Figure 4 · Effectiveness against time per suggestion")).to_be_visible()
    check_clean(page, "benchmark")


def test_the_educator_s_workflow_survives_a_server_restart(browser, shots, app_env, tmp_path):
    """Upload a training table and a three-session file, pick a session, open strokes, move λ, accept with a note;
    restart the server; reopen the session from the library; the decision is still there; export the debrief."""
    expect = sync_api.expect
    expect.set_options(timeout=60_000)
    env = app_env(tmp_path / "first")
    log = tmp_path / "server.log"
    with running(env, log) as url:
        page = new_tab(browser, url, shots)
        page.goto(url)
        expect(page.get_by_role("heading", name="Feedback for simulator strokes")).to_be_visible(
            timeout=FIRST_PAGE_TIMEOUT
        )
        settle(page)
        sidebar, main = page.locator('[data-testid="stSidebar"]'), page.locator('[data-testid="stMain"]')
        expect(main.get_by_role("heading", name="Glossary")).to_be_visible()

        choose(page, sidebar, "Labelled strokes the models learn from", "Upload my own labelled table (CSV)…")
        expect(sidebar.get_by_text("Keep my uploads in the session library")).to_be_visible()
        upload(page, "Training table CSV", "train.csv", heldout_training())
        expect(sidebar.get_by_text("Loaded 3,000 strokes from train.csv")).to_be_visible(timeout=FIRST_PAGE_TIMEOUT)
        settle(page)
        choose(page, sidebar, "Trainee session", "Upload a session (CSV)…")
        upload(page, "Session CSV", "p11.csv", three_sessions())
        expect(
            sidebar.get_by_text(re.compile(r"It holds 3 sessions.*Stored in the session library as sessions"))
        ).to_be_visible(timeout=FIRST_PAGE_TIMEOUT)
        settle(page)

        open_page(page, "Session")
        choose(page, main, "This file holds 3 sessions", "P11 · P11-S2 (300 strokes)")
        expect(page.get_by_text("300 of 300")).to_be_visible()
        check_clean(page, "session-picker")
        page.get_by_role("button", name="Open stroke").click()
        settle(page)
        expect(page.get_by_role("heading", name="NNFB's suggestion")).to_be_visible()
        page.get_by_role("button", name="Next novice →").click()
        settle(page)
        expect(page.get_by_text(re.compile(r"novice stroke 2 of"))).to_be_visible()
        lambda_right(page)
        expect(page.get_by_text(re.compile(r"NNFB ran with λ = 0\.01 "))).to_be_visible()

        page.get_by_role("heading", name="Your decision").scroll_into_view_if_needed()
        main.get_by_label("Note (optional, plain text)").fill(NOTE)
        page.keyboard.press("Control+Enter")  # the text area's value reaches the server before the button's click
        settle(page)
        page.get_by_role("button", name="Save the decision").click()
        settle(page)
        decided = main.locator('[data-testid="stText"]').filter(has_text="Accepted the suggestion (NNFB")
        expect(decided).to_contain_text(NOTE)  # the note as typed: text, never markup
        check_clean(page, "stroke-decision", tables=True)
        page.context.close()

    # A restart: a new server, a model cache of its own (the sample models only: the uploaded training table's model
    # is never kept there), the same library. The session opens with its stored model.
    env = app_env(tmp_path / "second", NNFB_DB=env["NNFB_DB"])
    with running(env, log) as url:
        page = new_tab(browser, url, shots)
        page.goto(f"{url}/sessions")
        expect(page.get_by_role("heading", name="Sessions", exact=True)).to_be_visible(timeout=FIRST_PAGE_TIMEOUT)
        settle(page)
        sidebar, main = page.locator('[data-testid="stSidebar"]'), page.locator('[data-testid="stMain"]')
        check_clean(page, "sessions")
        choose(page, main, "Session", re.compile(r"#\d+ · P11 · P11-S2 · 300 strokes"))
        page.get_by_role("button", name="Open for review").click()
        settle(page)
        expect(page.get_by_role("heading", name="Session", exact=True)).to_be_visible()
        expect(main.locator('[data-testid="stAlertContentError"]')).to_have_count(0)
        expect(sidebar.get_by_text("kept in the session library")).to_be_visible()
        expect(page.get_by_text("300 of 300")).to_be_visible()

        open_page(page, "Stroke")
        page.get_by_role("button", name="Next novice →").click()
        settle(page)
        decided = main.locator('[data-testid="stText"]').filter(has_text="Accepted the suggestion (NNFB")
        expect(decided).to_contain_text(NOTE)

        open_page(page, "Report")
        expect(main.get_by_text(re.compile(r"1 educator decision from"))).to_be_visible()
        check_clean(page, "report-reopened")
        with page.expect_download(timeout=60_000) as download:
            page.get_by_role("button", name="Debrief (one page)").click()
        settle(page)  # a download button reruns the page: the next one is clicked on the new run's page
        debrief = Path(download.value.path()).read_text(encoding="utf-8")
        assert download.value.suggested_filename.endswith("_debrief.html")
        assert "P11-S2" in debrief and "<script" not in debrief
        assert "Lighter pressure first, then speed &lt;b&gt;ok&lt;/b&gt;" in debrief  # the note, escaped
        for label in ("CSV", "JSON"):  # the decision, with its note, in the exports
            with page.expect_download(timeout=60_000) as download:
                page.get_by_role("button", name=label, exact=True).click()
            settle(page)
            exported = Path(download.value.path()).read_text(encoding="utf-8")
            assert NOTE in exported and "accept" in exported, label

        open_page(page, "Progress")
        expect(main.get_by_text(re.compile(r"Every session is rated by one model"))).to_be_visible()
        check_clean(page, "progress")
        page.context.close()
