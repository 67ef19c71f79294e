"""Who is using the dashboard: the login, and the educator every library call acts as.

* **One educator on this machine** (the default): the dashboard listens on 127.0.0.1 only
  (``.streamlit/config.toml``, ``server.address``) and nothing is configured; there is no login and
  :func:`current_actor` is ``None`` — the single-user install, which sees the whole library.
* **A training centre**: everyone signs in, and each educator sees only their own trainees' sessions
  (administrators see all; see :mod:`nnfb.store.access`). A login is required whenever one is configured —
  OpenID Connect through Streamlit's ``st.login`` (an ``[auth]`` section in ``.streamlit/secrets.toml``, see
  ``secrets.toml.example``) or local accounts (``nnfb_login = "accounts"`` in the secrets, or ``NNFB_LOGIN=accounts``;
  accounts are made with ``python -m nnfb accounts add``) — and whenever the dashboard can be reached from another
  machine: a server address that is not loopback (an unset one listens on every interface), a visitor from another
  address, or a request forwarded by a reverse proxy. With no identity provider configured, that login is the
  local-accounts form.

:func:`require_login` runs first on every run (``ui/frame.py``): it returns the signed-in :class:`~nnfb.Actor` (or
``None`` when no login is needed) and otherwise shows the sign-in screen and stops the run. :func:`current_actor`
fails closed: when a login is needed and nobody is signed in, the run stops before the library is touched.
Signing out, or another person signing in, clears the browser session's state (the opened session, uploads,
what-if values), so nothing of one educator's work stays on screen for the next.

A local-accounts sign-in survives a page reload: the library issues a signed, expiring token
(:meth:`~nnfb.SessionStore.issue_login_token`), kept in the browser as the cookie :data:`TOKEN_COOKIE`
(``SameSite=Strict``, ``Secure`` over HTTPS, 12 hours). Streamlit reads cookies (``st.context.cookies``) but cannot
set them from Python, so a one-line script in an ``st.html`` element sets it — which is why it cannot be
``HttpOnly``: a script running in the page could read it. Signing out revokes the token in the library (a copied
cookie is then worthless) and clears the cookie.
"""

from __future__ import annotations

import ipaddress
import os
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import streamlit as st

from nnfb import Actor, InputError

LOGIN_ENV = "NNFB_LOGIN"
LOGIN_SECRET = "nnfb_login"
ACCOUNTS = "accounts"  # the value of NNFB_LOGIN / nnfb_login that offers the local-accounts form
ACTOR_KEY = "auth.actor"  # the signed-in Actor, in the browser session's state
METHOD_KEY = "auth.method"  # how they signed in: "password" or "oidc"
TOKEN_COOKIE = "nnfb_login"  # the browser cookie that keeps a local-accounts sign-in across reloads
TOKEN_KEY = "auth.token"  # this browser session's sign-in token
COOKIE_KEY = "auth.cookie"  # the cookie script to send on this run: the token to set, or "" to clear it
CLIENT_KEY = "auth.client"  # a random name for this browser session (the library's limit on wrong passwords)
FORWARDED = ("x-forwarded-for", "forwarded", "x-real-ip", "x-forwarded-host")
ADD_ACCOUNT = "python -m nnfb accounts add NAME --role admin"


@dataclass(frozen=True)
class LoginPlan:
    """How this run signs people in: the identity providers offered (``None`` is the unnamed ``[auth]`` one),
    whether the local-accounts form is offered, and whether a login is required at all (and why)."""

    providers: tuple[str | None, ...] = ()
    accounts: bool = False
    required: bool = False
    reason: str = ""


def is_loopback(host: object) -> bool:
    """True for an address only this machine reaches (``127.0.0.1``, ``::1``, ``localhost``). An empty or unset
    address is not: Streamlit then listens on every interface."""
    text = str(host or "").strip().strip("[]").lower()
    if not text:
        return False
    if text == "localhost" or text.endswith(".localhost"):
        return True
    try:
        return ipaddress.ip_address(text).is_loopback
    except ValueError:
        return False


def oidc_providers(section: Mapping[str, Any]) -> tuple[str | None, ...]:
    """The identity providers an ``[auth]`` secrets section configures, as ``st.login`` takes them: ``None`` for
    the unnamed one (``client_id`` in ``[auth]`` itself), then each ``[auth.NAME]`` with a ``client_id``. Nothing
    without ``redirect_uri`` and ``cookie_secret``, which Streamlit needs for any provider."""
    if not section or "redirect_uri" not in section or "cookie_secret" not in section:
        return ()
    found: list[str | None] = [None] if "client_id" in section else []
    found += sorted(str(k) for k, v in section.items() if isinstance(v, Mapping) and "client_id" in v)
    return tuple(found)


def identity(user: Mapping[str, Any]) -> tuple[str, str | None]:
    """(username, display name) of someone an identity provider signed in: their e-mail address, which the
    provider vouches for. Raises :class:`InputError` when it gives none, or says it is not verified — a
    provider's free-form ``preferred_username`` or ``sub`` could otherwise name a local account (e.g. ``admin``)."""
    email = str(user.get("email") or "").strip()
    if not email or user.get("email_verified") is False:
        raise InputError(
            "The identity provider did not give a verified e-mail address for this account; ask your "
            "administrator to release the 'email' claim to the dashboard (scope 'openid email')."
        )
    from nnfb.accounts import check_username

    name = user.get("name")
    return check_username(email), (str(name) if name else None)


def _secret(key: str, default: Any = None) -> Any:
    try:
        return st.secrets.get(key, default)
    except (FileNotFoundError, st.errors.StreamlitSecretNotFoundError):  # no secrets file: nothing configured
        return default


def _headers() -> dict[str, str]:
    try:
        return {str(k).lower(): str(v) for k, v in st.context.headers.items()}
    except Exception:  # noqa: BLE001 (no request: bare mode or a page test)
        return {}


def exposure() -> str:
    """Why the dashboard can be reached from another machine in this run, or ``""`` when it cannot."""
    address = st.get_option("server.address")
    if not is_loopback(address):
        return f"the server listens on {address}" if address else "the server listens on every network interface"
    client = st.context.ip_address
    if isinstance(client, str) and client and not is_loopback(client):
        return "this visitor comes from another machine"
    if any(h in _headers() for h in FORWARDED):
        return "the request came through a reverse proxy"
    return ""


def login_plan() -> LoginPlan:
    """This run's :class:`LoginPlan`, from the secrets, ``$NNFB_LOGIN``, the server's address and the request."""
    section = _secret("auth", {}) or {}
    providers = oidc_providers(section if isinstance(section, Mapping) else {})
    chosen = str(os.environ.get(LOGIN_ENV) or _secret(LOGIN_SECRET, "") or "").strip().lower()
    if chosen and chosen != ACCOUNTS:
        raise InputError(
            f"{LOGIN_ENV} / {LOGIN_SECRET} is {chosen!r}; the only value is {ACCOUNTS!r} (local "
            "accounts). Identity providers are configured in the [auth] section of the secrets."
        )
    exposed = exposure()
    accounts = chosen == ACCOUNTS or (bool(exposed) and not providers)
    if providers:
        reason = "an identity provider is configured"
    elif chosen:
        reason = "local accounts are configured"
    else:
        reason = exposed
    return LoginPlan(providers, accounts, bool(providers or accounts), reason)


def current_actor() -> Actor | None:
    """The educator this run acts as: the signed-in one, or ``None`` for the single-user install (no login
    needed). When a login is needed and nobody is signed in, the run stops here: the library is never read or
    changed on behalf of nobody."""
    if not login_plan().required:
        return None
    actor = st.session_state.get(ACTOR_KEY)
    if isinstance(actor, Actor):
        return actor
    st.stop()
    raise AssertionError("unreachable")  # st.stop raises


def require_login() -> Actor | None:
    """Sign the visitor in when this run needs it (see the module's text): the :class:`Actor`, with their name
    and a sign-out button in the sidebar, or ``None`` when no login is needed. Otherwise draws the sign-in screen
    and stops the run."""
    try:
        plan = login_plan()
    except InputError as err:
        st.error(str(err), icon=":material/error:")
        st.stop()
    if not plan.required:
        return None
    actor = _identity_provider_actor(plan)
    if actor is None:
        found = st.session_state.get(ACTOR_KEY)
        actor = found if isinstance(found, Actor) else None
    if actor is None and plan.accounts:
        actor = _token_actor()
    if actor is None:
        _sign_in_screen(plan)
        _send_cookie()
        st.stop()
    _account_box(actor)
    _send_cookie()
    return actor


def cookie_token() -> str | None:
    """The sign-in token the browser sent with this session's first request (``st.context.cookies``)."""
    try:
        value = st.context.cookies.get(TOKEN_COOKIE)
    except Exception:  # noqa: BLE001 (no request: bare mode or a page test)
        return None
    return str(value) if value else None


def _token_actor() -> Actor | None:
    """The educator a kept sign-in token (the cookie) signs in again after a reload, or ``None``."""
    token = cookie_token()
    if token is None or st.session_state.get(COOKIE_KEY) == "":  # signed out in this browser session
        return None
    from ui.library import get_store

    try:
        actor = get_store().actor_for_token(token)
    except InputError:
        return None
    if actor is None:
        st.session_state[COOKIE_KEY] = ""  # expired or revoked: clear the cookie
        return None
    st.session_state[ACTOR_KEY], st.session_state[METHOD_KEY] = actor, "password"
    st.session_state[TOKEN_KEY] = token
    return actor


def cookie_script(token: str | None, *, max_age: int) -> str:
    """The script that sets (or, with ``token=None``, clears) the sign-in cookie; the token is hex and digits."""
    if token is None:
        return f"<script>document.cookie = '{TOKEN_COOKIE}=; Max-Age=0; Path=/; SameSite=Strict';</script>"
    if not all(c in "0123456789abcdef." for c in token):
        raise InputError("A sign-in token holds only hex digits and dots.")
    return (
        f"<script>document.cookie = '{TOKEN_COOKIE}={token}; Max-Age={max_age}; Path=/; SameSite=Strict'"
        " + (location.protocol === 'https:' ? '; Secure' : '');</script>"
    )


def _send_cookie() -> None:
    """Set or clear the sign-in cookie when this run has one to send (once: the script runs when it is drawn)."""
    pending = st.session_state.pop(COOKIE_KEY, None)
    if pending is None:
        return
    from nnfb.accounts import TOKEN_LIFETIME

    script = cookie_script(pending or None, max_age=int(TOKEN_LIFETIME.total_seconds()))
    st.html(script, unsafe_allow_javascript=True, width="content")


def _identity_provider_actor(plan: LoginPlan) -> Actor | None:
    """The actor of the person an identity provider signed in (recorded in the library once per browser
    session), or ``None``."""
    if not plan.providers or not st.user.get("is_logged_in", False):
        return None
    try:
        username, display = identity(st.user.to_dict())
    except InputError as err:
        st.error(str(err), icon=":material/error:")
        st.button("Sign out", key="auth.logout_bad", on_click=st.logout)
        st.stop()
    found = st.session_state.get(ACTOR_KEY)
    if isinstance(found, Actor) and found.username == username:
        return found
    from ui.library import get_store

    actor = get_store().actor_for(username, display_name=display)
    _start_fresh()
    st.session_state[ACTOR_KEY], st.session_state[METHOD_KEY] = actor, "oidc"
    return actor


def _start_fresh() -> None:
    """Forget everything this browser session holds (another person signs in, or this one signs out)."""
    for key in list(st.session_state.keys()):
        del st.session_state[key]


def _sign_in_screen(plan: LoginPlan) -> None:
    st.title("Sign in")
    st.caption(f"The nnfb dashboard keeps trainees' performance data; everyone signs in ({plan.reason}).")
    labels: dict[str | None, str] = {None: "Sign in with your organisation's account"}
    for provider in plan.providers:
        label = labels.get(provider) or f"Sign in with {str(provider).replace('-', ' ').title()}"
        if st.button(label, key=f"auth.oidc.{provider or 'default'}", type="primary", icon=":material/login:"):
            st.login(provider)
    if plan.accounts:
        _accounts_form(plan)


def _accounts_form(plan: LoginPlan) -> None:
    from ui.library import get_store

    store = get_store()
    try:
        has_accounts = any(a.local for a in store.list_accounts())
    except InputError as err:
        st.error(str(err), icon=":material/error:")
        return
    if plan.providers:
        st.caption("Or with an account of this dashboard:")
    if not has_accounts:
        st.info(
            "There are no accounts yet. An administrator adds one on the server with "
            f"`{ADD_ACCOUNT}` (the password is asked for), then signs in here.",
            icon=":material/info:",
        )
        return
    with st.form("auth.form"):
        username = st.text_input("Username", key="auth.username", autocomplete="username")
        password = st.text_input("Password", key="auth.password", type="password", autocomplete="current-password")
        submitted = st.form_submit_button("Sign in", type="primary", icon=":material/login:")
    if submitted:
        from nnfb.accounts import LoginLocked

        try:
            actor = store.verify_login(username, password, client=_client_id())
        except LoginLocked as err:
            st.error(str(err), icon=":material/lock_clock:")
            return
        if actor is None:
            st.error("Wrong username or password.", icon=":material/error:")
            return
        _start_fresh()
        st.session_state[ACTOR_KEY], st.session_state[METHOD_KEY] = actor, "password"
        token = store.issue_login_token(actor)
        st.session_state[TOKEN_KEY] = st.session_state[COOKIE_KEY] = token
        st.rerun()


def _client_id() -> str:
    """A random name for this browser session, so the library can limit its wrong passwords across usernames."""
    import secrets

    return str(st.session_state.setdefault(CLIENT_KEY, secrets.token_hex(8)))


def _account_box(actor: Actor) -> None:
    """Who is signed in, and the sign-out button, at the top of the sidebar (the name as text: it is data)."""
    bar = st.sidebar
    bar.text(f"Signed in: {actor.username}" + (" (administrator)" if actor.is_admin else ""))
    if bar.button("Sign out", key="auth.logout", icon=":material/logout:"):
        oidc = st.session_state.get(METHOD_KEY) == "oidc"
        token = st.session_state.get(TOKEN_KEY) or cookie_token()
        if token:
            from ui.library import get_store

            get_store().revoke_login_token(token)
        _start_fresh()
        if oidc:
            st.logout()
        st.session_state[COOKIE_KEY] = ""  # clear the cookie on the sign-in screen
        st.rerun()
