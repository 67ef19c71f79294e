"""The pure parts of ui/auth.py: which addresses are loopback, which identity providers a secrets section
configures, and whom an identity provider's claims name."""

from __future__ import annotations

import pytest

from nnfb import InputError
from ui.auth import identity, is_loopback, oidc_providers

SHARED = {"redirect_uri": "https://nnfb.centre.org/oauth2callback", "cookie_secret": "s"}


@pytest.mark.parametrize("host", ["127.0.0.1", "127.0.1.1", "::1", "[::1]", "localhost", "LOCALHOST", "app.localhost"])
def test_loopback_addresses(host):
    assert is_loopback(host)


@pytest.mark.parametrize(
    "host",
    [
        None,
        "",
        " ",
        "0.0.0.0",
        "::",
        "192.168.1.20",
        "10.0.0.1",
        "nnfb.centre.org",
        "localhost.evil.org",
        "127.0.0.1.nip.io",
    ],
)
def test_addresses_others_reach_are_not_loopback(host):
    # None / "" is Streamlit's default: it listens on every interface
    assert not is_loopback(host)


def test_providers_of_a_secrets_section():
    assert oidc_providers({}) == ()
    assert oidc_providers({**SHARED, "client_id": "x", "client_secret": "y"}) == (None,)
    named = {**SHARED, "okta": {"client_id": "a"}, "microsoft": {"client_id": "b"}, "note": "not a provider"}
    assert oidc_providers(named) == ("microsoft", "okta")
    assert oidc_providers({"okta": {"client_id": "a"}}) == ()  # no redirect_uri / cookie_secret: not usable


def test_identity_is_the_verified_e_mail_in_lower_case():
    assert identity({"email": " J.Smith@Centre.org ", "email_verified": True, "name": "Jo Smith"}) == (
        "j.smith@centre.org",
        "Jo Smith",
    )
    assert identity({"email": "a@b.org"}) == ("a@b.org", None)  # a provider that sends no email_verified claim


@pytest.mark.parametrize(
    "claims",
    [
        {},
        {"sub": "admin"},
        {"preferred_username": "admin"},
        {"email": "admin", "email_verified": False},
        {"email": "bad name!"},
    ],
)
def test_no_usable_e_mail_is_refused(claims):
    with pytest.raises(InputError):
        identity(claims)
