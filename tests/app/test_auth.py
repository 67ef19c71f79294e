"""The dashboard's login (ui/auth.py) in AppTest: no login on this machine by default; local accounts; an identity
provider (``st.user`` seeded by AppTest); a server reachable from the network always asks; each educator sees only
their own sessions, an administrator all; signing out forgets the browser session's state."""

from __future__ import annotations

import os

import pytest
from streamlit import config
from streamlit.testing.v1 import AppTest

from nnfb import Actor, SessionStore
from tests.app.apptest import APP, ROOT, TIMEOUT, open_app

SAMPLES = sorted((ROOT / "sample_data" / "sessions").glob("*.csv"))
PASSWORD = "correct horse battery"
OIDC = {
    "redirect_uri": "http://localhost:8501/oauth2callback",
    "cookie_secret": "not-a-real-secret-for-tests",
    "centre": {
        "client_id": "nnfb",
        "client_secret": "x",
        "server_metadata_url": "https://id.example.org/.well-known/openid-configuration",
    },
}


@pytest.fixture
def library(tmp_path, fast_hashing) -> SessionStore:
    """alice (educator) owns two sample sessions, bob (educator) one, root is an administrator; the app uses it."""
    store = SessionStore(tmp_path / "sessions.db")
    for name, role in (("alice", "educator"), ("bob", "educator"), ("root", "admin")):
        store.create_account(name, PASSWORD, role=role)
    store.import_file(SAMPLES[0], actor=Actor("alice"))
    store.import_file(SAMPLES[1], actor=Actor("alice"))
    store.import_file(SAMPLES[2], actor=Actor("bob"))
    os.environ["NNFB_DB"] = str(store.path)
    return store


def start(page: str = "pages/sessions.py", **secrets) -> AppTest:
    return open_app(page, secrets=secrets)


def sign_in(at: AppTest, username: str, password: str = PASSWORD) -> AppTest:
    at.text_input(key="auth.username").input(username)
    at.text_input(key="auth.password").input(password)
    next(b for b in at.button if b.label == "Sign in").click().run()
    assert not at.exception, at.exception
    return at


def shown_ids(at: AppTest) -> set[int]:
    table = next(df.value for df in at.dataframe if "source file" in df.value.columns)
    return {int(i) for i in table["id"]}


def sidebar_texts(at: AppTest) -> list[str]:
    return [t.value for t in at.sidebar.text]


def test_on_this_machine_nothing_configured_there_is_no_login(library):
    at = start()
    assert at.title[0].value == "Sessions"
    assert shown_ids(at) == {s.id for s in library.list_sessions()}  # the single-user install sees everything
    assert not any(t.startswith("Signed in") for t in sidebar_texts(at))


def test_local_accounts_each_educator_sees_only_their_sessions(library):
    at = start(nnfb_login="accounts")
    assert at.title[0].value == "Sign in"
    assert not at.dataframe and "Sessions" not in [t.value for t in at.title]  # nothing of the library before
    sign_in(at, "alice", "wrong password")
    assert at.error[0].value == "Wrong username or password."
    assert at.title[0].value == "Sign in"
    sign_in(at, "alice")
    assert at.title[0].value == "Sessions"
    assert "Signed in: alice" in sidebar_texts(at)
    alice = {s.id for s in library.list_sessions(actor=Actor("alice"))}
    assert shown_ids(at) == alice and len(alice) == 2
    logins = [e for e in library.audit_log(action="login") if e.educator == "alice"]
    assert [e.detail["ok"] for e in reversed(logins)] == [False, True]


def test_an_administrator_sees_every_session(library):
    at = sign_in(start(nnfb_login="accounts"), "root")
    assert "Signed in: root (administrator)" in sidebar_texts(at)
    assert shown_ids(at) == {s.id for s in library.list_sessions()}


def test_a_delete_is_recorded_with_who_and_can_be_restored(library):
    at = sign_in(start(nnfb_login="accounts"), "bob")
    (only,) = shown_ids(at)
    at.button(key="sessions.delete").click().run()
    at.button(key="sessions.delete_yes").click().run()
    assert not at.exception, at.exception
    assert library.deleted_sessions()[0].id == only and library.deleted_sessions()[0].deleted_by == "bob"
    entry = library.audit_log(action="delete")[0]
    assert entry.educator == "bob" and entry.object == f"session:{only}"
    at.button(key="sessions.restore").click().run()
    assert not at.exception, at.exception
    assert [s.id for s in library.list_sessions(actor=Actor("bob"))] == [only]
    assert library.audit_log(action="restore")[0].educator == "bob"


def test_signing_out_forgets_the_browser_session(library):
    at = sign_in(start(nnfb_login="accounts"), "alice")
    at.session_state["sessions.search"] = "n13"
    at.sidebar.button(key="auth.logout").click().run()
    assert not at.exception, at.exception
    assert at.title[0].value == "Sign in"
    assert "sessions.search" not in at.session_state and "auth.actor" not in at.session_state


def test_without_accounts_the_form_says_how_to_add_one(tmp_path):
    os.environ["NNFB_DB"] = str(tmp_path / "empty.db")
    at = start(nnfb_login="accounts")
    assert at.title[0].value == "Sign in"
    assert "python -m nnfb accounts add NAME --role admin" in at.info[0].value
    assert not [t for t in at.text_input if t.key == "auth.password"]


def test_a_server_reachable_from_the_network_always_asks(library):
    saved = config.get_option("server.address")
    config.set_option("server.address", "0.0.0.0")
    try:
        at = start()
        assert at.title[0].value == "Sign in"
        assert "listens on 0.0.0.0" in at.caption[0].value
        assert sign_in(at, "bob").title[0].value == "Sessions"
    finally:
        config.set_option("server.address", saved)


def test_an_identity_provider_offers_its_button_and_no_password_form(library):
    at = start(auth=OIDC)
    assert at.title[0].value == "Sign in"
    assert [b.label for b in at.button] == ["Sign in with Centre"]
    assert not [t for t in at.text_input if t.key == "auth.password"]


def test_someone_the_identity_provider_signed_in_acts_as_their_e_mail(library):
    library.import_file(SAMPLES[3], actor=Actor("carol@centre.org"))
    at = AppTest.from_file(APP, default_timeout=TIMEOUT)
    at.secrets["auth"] = OIDC
    at.user = {"is_logged_in": True, "email": "Carol@centre.org", "email_verified": True, "name": "Carol"}
    at.switch_page("pages/sessions.py")
    at.run()
    assert not at.exception, at.exception
    assert "Signed in: carol@centre.org" in sidebar_texts(at)
    assert shown_ids(at) == {s.id for s in library.list_sessions(actor=Actor("carol@centre.org"))}
    account = library.account("carol@centre.org")
    assert account is not None and account.role == "educator" and not account.local


def test_an_unverified_e_mail_is_refused(library):
    at = AppTest.from_file(APP, default_timeout=TIMEOUT)
    at.secrets["auth"] = OIDC
    at.user = {"is_logged_in": True, "email": "root", "email_verified": False}
    at.run()
    assert not at.exception, at.exception
    assert "verified e-mail address" in at.error[0].value
    assert library.account("root").local  # nobody became the local administrator


def test_repeated_wrong_passwords_pause_signing_in_with_a_clear_message(library, monkeypatch):
    import nnfb.accounts

    monkeypatch.setattr(nnfb.accounts, "SCRYPT_COST", nnfb.accounts.ScryptCost(n=2**4, r=1, p=1))
    at = start(nnfb_login="accounts")
    for _ in range(nnfb.accounts.MAX_FAILED_LOGINS):
        sign_in(at, "alice", "wrong password")
        assert at.error[0].value == "Wrong username or password."
    sign_in(at, "alice")  # the right password, too late
    assert at.title[0].value == "Sign in"
    assert at.error[0].value.startswith("Too many wrong passwords (5 within 15 minutes); signing in is paused")
    assert library.audit_log(action="login")[0].detail["locked"] is True


def _cookie_scripts(at: AppTest) -> list[str]:
    return [str(h.proto.body) for h in at.get("html") if "nnfb_login" in str(h.proto.body)]


def test_a_local_sign_in_survives_a_reload_until_signing_out_revokes_it(library, monkeypatch):
    import ui.auth

    at = sign_in(start(nnfb_login="accounts"), "alice")
    token = at.session_state["auth.token"]
    assert _cookie_scripts(at) == [ui.auth.cookie_script(token, max_age=12 * 3600)]
    assert "SameSite=Strict" in _cookie_scripts(at)[0] and "Secure" in _cookie_scripts(at)[0]
    assert library.actor_for_token(token) == Actor("alice")
    # A reload is a new browser session that sends the cookie with its first request.
    monkeypatch.setattr(ui.auth, "cookie_token", lambda: token)
    again = start(nnfb_login="accounts")
    assert again.title[0].value == "Sessions" and "Signed in: alice" in sidebar_texts(again)
    assert shown_ids(again) == {s.id for s in library.list_sessions(actor=Actor("alice"))}
    again.sidebar.button(key="auth.logout").click().run()
    assert again.title[0].value == "Sign in"
    assert _cookie_scripts(again) == [ui.auth.cookie_script(None, max_age=0)]  # the cookie is cleared
    assert library.actor_for_token(token) is None  # and revoked: a copy of it signs nobody in
    assert start(nnfb_login="accounts").title[0].value == "Sign in"


def test_a_forged_or_foreign_cookie_signs_nobody_in(library, monkeypatch):
    import ui.auth

    at = sign_in(start(nnfb_login="accounts"), "bob")
    token = at.session_state["auth.token"]
    token_id, expires, _ = token.split(".")
    for forged in (
        f"{token_id}.{int(expires) + 10**6}.{'0' * 64}",
        "not a token",
        token[:-1] + ("1" if token.endswith("0") else "0"),
    ):
        monkeypatch.setattr(ui.auth, "cookie_token", lambda forged=forged: forged)
        assert start(nnfb_login="accounts").title[0].value == "Sign in", forged
