"""Two educators in two real browser contexts on one dashboard with local accounts (``NNFB_LOGIN=accounts``):
nothing shows before signing in; A imports sessions, B (signed in separately) cannot see, open or delete them and
is not told that they exist; the administrator sees both; a delete is recorded with who did it.

Runs wherever Debian's Chromium is at /usr/bin/chromium; skipped, with the reason, elsewhere.
"""

from __future__ import annotations

import re

import pytest

import nnfb.accounts
from nnfb import Actor, InputError, SessionStore
from tests.browser.dashboard import ROOT, browser_api, new_page, open_expander, running, settle, until
from tests.conftest import CHEAP_SCRYPT

PASSWORD = "correct horse battery"
SAMPLES = sorted((ROOT / "sample_data" / "sessions").glob("*.csv"))
FIRST_PAGE_TIMEOUT = 180_000  # ms: the first page after signing in (the sample models are loaded: see app_env)

pytestmark = pytest.mark.browser
sync_api = browser_api()


@pytest.fixture(scope="module")
def server(app_env, tmp_path_factory):
    folder = tmp_path_factory.mktemp("access")
    store = SessionStore(folder / "sessions.db")
    with pytest.MonkeyPatch.context() as patch:  # cheap hashes: the server verifies at the cost each one records
        patch.setattr(nnfb.accounts, "SCRYPT_COST", nnfb.accounts.ScryptCost(**CHEAP_SCRYPT))
        for name, role in (("alice", "educator"), ("bob", "educator"), ("root", "admin")):
            store.create_account(name, PASSWORD, role=role)
    with running(app_env(folder, NNFB_LOGIN="accounts"), folder / "server.log") as url:
        yield url, store


def signed_in(browser, url: str, username: str):
    """A new browser context (its own cookies and Streamlit session) signed in as ``username``."""
    expect = sync_api.expect
    page = new_page(browser, viewport={"width": 1400, "height": 1000})
    page.goto(url)
    expect(page.get_by_role("heading", name="Sign in")).to_be_visible(timeout=60_000)
    page.get_by_role("textbox", name="Username").fill(username)
    page.get_by_role("textbox", name="Password").fill(PASSWORD)
    page.get_by_role("button", name="Sign in").click()
    expect(page.locator('[data-testid="stSidebar"]').get_by_text(f"Signed in: {username}")).to_be_visible(
        timeout=FIRST_PAGE_TIMEOUT
    )
    settle(page)
    return page


def sessions_page(page) -> None:
    page.locator('[data-testid="stSidebarNav"]').get_by_text("Sessions", exact=True).click()
    settle(page)
    sync_api.expect(page.get_by_role("heading", name="Sessions", exact=True)).to_be_visible(timeout=60_000)


def stored_count(page):
    """The "Stored sessions" metric's value (a locator: ``expect(...).to_have_text`` waits for the run that
    changes it, which on a busy machine can come a moment after ``settle``)."""
    return (
        page.locator('[data-testid="stMetric"]')
        .filter(has_text="Stored sessions")
        .locator('[data-testid="stMetricValue"]')
    )


def test_nothing_shows_before_signing_in(server, browser):
    url, _ = server
    page = new_page(browser)
    for path in ("", "/sessions", "/progress", "/stroke"):
        page.goto(f"{url}{path}")
        sync_api.expect(page.get_by_role("heading", name="Sign in")).to_be_visible(timeout=60_000)
        settle(page)
        assert page.locator('[data-testid="stDataFrame"], [data-testid="stMetric"]').count() == 0, path
        assert page.get_by_text("Stored sessions").count() == 0, path
    page.get_by_role("textbox", name="Username").fill("alice")
    page.get_by_role("textbox", name="Password").fill("not the password")
    page.get_by_role("button", name="Sign in").click()
    sync_api.expect(page.get_by_text("Wrong username or password.")).to_be_visible(timeout=30_000)
    page.context.close()


def test_two_educators_see_only_their_own_sessions_and_the_administrator_sees_both(server, browser):
    url, store = server
    expect = sync_api.expect
    expect.set_options(timeout=60_000)

    a = signed_in(browser, url, "alice")
    sessions_page(a)
    expect(a.get_by_text("The library is empty")).to_be_visible()
    a.get_by_role("button", name="Import the sample sessions").click()
    settle(a)
    expect(a.get_by_text(f"Imported {len(SAMPLES)} new sessions")).to_be_visible()
    expect(stored_count(a)).to_have_text(str(len(SAMPLES)))
    alice = [s.id for s in store.list_sessions(actor=Actor("alice"))]
    assert len(alice) == len(SAMPLES)

    b = signed_in(browser, url, "bob")  # a second browser, signed in separately, while A's is still open
    sessions_page(b)
    expect(b.get_by_text("The library is empty")).to_be_visible()  # B cannot see A's sessions...
    assert b.get_by_role("button", name="Open for review").count() == 0  # ...so cannot open them
    assert b.get_by_role("button", name="Delete…").count() == 0  # ...nor delete them
    b.get_by_role("button", name="Import the sample sessions").click()  # the same files: B is not told A has them
    settle(b)
    expect(b.get_by_text(f"Imported {len(SAMPLES)} new sessions.")).to_be_visible()
    bob = [s.id for s in store.list_sessions(actor=Actor("bob"))]
    assert len(bob) == len(SAMPLES) and not set(bob) & set(alice)
    for session_id in alice:  # nor through the library on B's behalf
        with pytest.raises(InputError):
            store.delete_session(session_id, actor=Actor("bob"))

    a.locator('[data-testid="stSidebarNav"]').get_by_text("Overview", exact=True).click()  # a new run of A's
    settle(a)
    sessions_page(a)
    expect(stored_count(a)).to_have_text(str(len(SAMPLES)))  # A still sees only A's

    root = signed_in(browser, url, "root")
    expect(root.locator('[data-testid="stSidebar"]').get_by_text("Signed in: root (administrator)")).to_be_visible()
    sessions_page(root)
    expect(stored_count(root)).to_have_text(str(2 * len(SAMPLES)))

    # A deletes one of A's sessions: gone for A, recorded with who, restorable.
    a.get_by_role("button", name="Delete…").click()
    settle(a)
    a.get_by_role("button", name="Yes, delete it").click()
    settle(a)
    expect(stored_count(a)).to_have_text(str(len(SAMPLES) - 1))
    (deleted,) = store.deleted_sessions()
    assert deleted.deleted_by == "alice" and deleted.id in alice
    entry = store.audit_log(action="delete")[0]
    assert entry.educator == "alice" and entry.object == f"session:{deleted.id}"
    # The bin: its button is clicked once the expander has finished opening (see open_expander).
    open_expander(a, re.compile(r"Recently deleted \(1\)")).get_by_role("button", name="Restore it").click()
    settle(a)
    expect(stored_count(a)).to_have_text(str(len(SAMPLES)))
    assert store.audit_log(action="restore")[0].educator == "alice"

    # Signing out leaves nothing of A's on screen: the next visitor of that browser sees the sign-in screen.
    a.locator('[data-testid="stSidebar"]').get_by_role("button", name="Sign out").click()
    settle(a)
    expect(a.get_by_role("heading", name="Sign in")).to_be_visible()
    expect(a.get_by_text("Stored sessions")).to_have_count(0)
    for page in (a, b, root):
        page.context.close()


def test_a_sign_in_survives_a_reload_and_signing_out_ends_it(server, browser):
    url, store = server
    expect = sync_api.expect
    page = signed_in(browser, url, "bob")
    cookie = until(page, lambda: next((c for c in page.context.cookies() if c["name"] == "nnfb_login"), None), 30_000)
    assert cookie, "signing in sets the nnfb_login cookie"  # a moment after the run that signs in
    assert cookie["sameSite"] == "Strict" and not cookie["httpOnly"]  # set by a script: see README
    assert store.actor_for_token(cookie["value"]) == Actor("bob")
    page.reload()
    expect(page.locator('[data-testid="stSidebar"]').get_by_text("Signed in: bob")).to_be_visible(timeout=60_000)
    expect(page.get_by_role("heading", name="Sign in")).to_have_count(0)
    page.locator('[data-testid="stSidebar"]').get_by_role("button", name="Sign out").click()
    settle(page)
    expect(page.get_by_role("heading", name="Sign in")).to_be_visible(timeout=60_000)
    assert store.actor_for_token(cookie["value"]) is None  # revoked in the library
    page.reload()
    expect(page.get_by_role("heading", name="Sign in")).to_be_visible(timeout=60_000)
    # The cookie is cleared by a script a moment after the run that signs out (or that finds its token revoked).
    cleared = until(
        page, lambda: not [c for c in page.context.cookies() if c["name"] == "nnfb_login" and c["value"]], 30_000
    )
    assert cleared, page.context.cookies()
    page.context.close()
