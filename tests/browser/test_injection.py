"""Markdown and HTML injection through the data, in a real browser: a training table and a session whose ids,
feature names, units and descriptions are hostile (``![p](http://127.0.0.1:9/t.png)``, ``<img src=x onerror=…>``,
``[link](http://evil.example/)``, control and direction characters) are kept in the library, opened, and every
page is visited. No request may leave for an address from the data, and no image, link or tag from the data may
be rendered — in the page or in the report's frame. The hostile ids are shown, as text.

Runs wherever Debian's Chromium is at /usr/bin/chromium; skipped, with the reason, elsewhere.
"""

from __future__ import annotations

import json

import pandas as pd
import pytest

from nnfb import SessionStore, load_strokes
from tests.browser.dashboard import ROOT, browser_api, new_page, running, settle

PARTICIPANT = "![p](http://127.0.0.1:9/t.png)"
SESSION = "<img src=x onerror=document.title='pwned'>"
STROKE = "[link](http://evil.example/s)\x1b[31m\u202e"
FEATURES = {
    "drill_force": "force [f](http://evil.example/f)",
    "acceleration": "acc <b>x</b> ![a](http://127.0.0.1:9/a.png)",
}
UNIT = "<img src=http://127.0.0.1:9/u.png>"
DESCRIPTION = "[d](http://evil.example/d) <a href=http://evil.example/d>d</a> www.evil.example a@evil.example"
TABLE_NAME = "table ![n](http://127.0.0.1:9/n.png)"
FROM_DATA = ("127.0.0.1:9", "evil.example")  # addresses only the data names
PAGES = ("Overview", "Session", "Stroke", "Report", "Tuning", "Live", "Sessions", "Progress", "Benchmark")
RUN_TIMEOUT = 240_000  # ms: the first page trains the models on the hostile table

pytestmark = pytest.mark.browser
sync_api = browser_api()


def hostile_files(folder):
    """The sample training table and a sample session with hostile ids, feature names, units and descriptions."""
    schema = json.loads((ROOT / "sample_data" / "schema.json").read_text())
    for old, new in FEATURES.items():
        spec = schema["features"].pop(old)
        schema["features"][new] = {**spec, "unit": UNIT, "description": DESCRIPTION}
    train = pd.read_csv(ROOT / "sample_data" / "mastoidectomy.csv").rename(columns=FEATURES)
    train["participant"] = train["participant"].astype(str) + PARTICIPANT
    session = pd.read_csv(ROOT / "sample_data" / "sessions" / "novice13_session2.csv").rename(columns=FEATURES)
    session["participant"], session["session"] = PARTICIPANT, SESSION
    session["stroke"] = [f"{STROKE}{i}" for i in range(len(session))]
    paths = {}
    for name, frame in (("train", train), ("session", session)):
        paths[name] = folder / f"{name}.csv"
        frame.to_csv(paths[name], index=False)
        (folder / f"{name}.schema.json").write_text(json.dumps(schema))
    return paths


@pytest.fixture(scope="module")
def server(app_env, tmp_path_factory):
    folder = tmp_path_factory.mktemp("injection")
    paths = hostile_files(folder)
    store = SessionStore(folder / "sessions.db")
    table = store.store_training_table(load_strokes(paths["train"]), name=TABLE_NAME)
    store.import_file(paths["session"])
    with running(app_env(folder), folder / "server.log") as url:
        yield url, table


# Elements that only the data could have made: an image or a link to an address from the data, the image of
# SESSION (src "x"), a bold "x" from a feature name, an image with a handler.
FROM_DATA_SELECTOR = ", ".join(
    [*(f'img[src*="{a}"], a[href*="{a}"], [style*="{a}"]' for a in FROM_DATA), 'img[src="x"]', "img[onerror]"]
)


def injected(page) -> list[str]:
    """What the data made in the page or any of its frames (the report is one), as outer HTML."""
    found = []
    for frame in page.frames:
        found += frame.locator(FROM_DATA_SELECTOR).evaluate_all("els => els.map(e => e.outerHTML.slice(0, 200))")
        found += (
            frame.locator("b, strong")
            .filter(has_text="x")
            .evaluate_all("els => els.filter(e => e.textContent === 'x').map(e => e.outerHTML)")
        )
    return found


def test_hostile_ids_are_text_on_every_page_and_fetch_nothing(server, browser):
    url, table = server
    expect = sync_api.expect
    expect.set_options(timeout=60_000)
    page = new_page(browser, viewport={"width": 1400, "height": 1000})
    try:
        requests: list[str] = []
        where = ["the first page and the training choice"]
        page.on("request", lambda request: requests.append(f"{request.url} (on {where[0]})"))
        page.goto(url)
        expect(page.get_by_role("heading", name="Feedback for simulator strokes")).to_be_visible(timeout=RUN_TIMEOUT)
        settle(page, RUN_TIMEOUT)
        sidebar = page.locator('[data-testid="stSidebar"]')
        training = sidebar.locator('[data-testid="stSelectbox"]').filter(has_text="Labelled strokes")
        training.get_by_role("combobox").click()
        page.get_by_role("option").filter(has_text="Library: table").click()
        settle(page, RUN_TIMEOUT)
        expect(sidebar.get_by_text("trained on", exact=False)).to_be_visible(timeout=RUN_TIMEOUT)
        nav = page.locator('[data-testid="stSidebarNav"]')
        where[0] = "the Sessions page"
        nav.get_by_text("Sessions", exact=True).click()
        settle(page, RUN_TIMEOUT)
        where[0] = "opening the session"
        page.get_by_role("button", name="Open for review").click()
        settle(page, RUN_TIMEOUT)
        expect(page.get_by_role("heading", name="Session", exact=True)).to_be_visible(timeout=RUN_TIMEOUT)
        sidebar.get_by_text("Research view").click()  # the Benchmark page too
        settle(page, RUN_TIMEOUT)

        seen: dict[str, list[str]] = {}
        for title in PAGES:
            where[0] = title
            nav.get_by_text(title, exact=True).click()
            settle(page, RUN_TIMEOUT)
            page.mouse.wheel(0, 4000)  # tables and charts further down draw when they come into view
            page.wait_for_timeout(800)
            seen[title] = injected(page)
            if title == "Sessions":  # the trainee's progress, from its button
                page.get_by_role("button", name="Progress of", exact=False).click()
                settle(page, RUN_TIMEOUT)
                # the button's run switches page, and on a busy machine the switch can follow a quiet moment
                expect(page.get_by_role("heading", name="Progress")).to_have_count(1)
                settle(page, RUN_TIMEOUT)
                seen["Progress of the trainee"] = injected(page)
        texts = page.locator("body").inner_text()
    finally:
        page.context.close()

    assert not {k: v for k, v in seen.items() if v}, f"elements made from the data: {seen}"
    leaked = [r for r in requests if any(a in r for a in FROM_DATA)]
    assert not leaked, f"requests to addresses from the data: {leaked}"
    assert PARTICIPANT in texts.replace("\u2060", "")  # shown, as text (the Progress page names the trainee)
