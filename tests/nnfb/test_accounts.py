"""Password hashing of local accounts (nnfb.accounts): salted scrypt at a documented cost, verified in constant
time, with the cost recorded in the hash; usernames and roles checked."""

from __future__ import annotations

import base64
import hmac

import pytest

import nnfb.accounts as accounts
from nnfb import InputError


def test_the_default_cost_is_owasps_scrypt_minimum_and_is_recorded_in_the_hash():
    assert (accounts.SCRYPT_COST.n, accounts.SCRYPT_COST.r, accounts.SCRYPT_COST.p) == (2**17, 8, 1)
    stored = accounts.hash_password("correct horse battery")  # one real-cost hash (about 0.3-0.8 s)
    scheme, params, salt, key = stored.split("$")
    assert (scheme, params) == ("scrypt", "n=131072,r=8,p=1")
    assert len(base64.b64decode(salt)) == 16 and len(base64.b64decode(key)) == 32
    assert accounts.verify_password("correct horse battery", stored)


@pytest.fixture
def cheap(monkeypatch):
    monkeypatch.setattr(accounts, "SCRYPT_COST", accounts.ScryptCost(n=2**4, r=1, p=1))


def test_hashes_are_salted_and_verify_only_the_right_password(cheap, monkeypatch):
    one, two = accounts.hash_password("same password"), accounts.hash_password("same password")
    assert one != two and "same password" not in one
    compared = []
    real = hmac.compare_digest

    def spy(a, b):
        compared.append((a, b))
        return real(a, b)

    monkeypatch.setattr(accounts.hmac, "compare_digest", spy)
    assert accounts.verify_password("same password", one) and accounts.verify_password("same password", two)
    assert not accounts.verify_password("same passwore", one)
    assert len(compared) == 3  # every check goes through the constant-time compare
    assert not accounts.verify_password("same password", None)  # no account: same work, never true
    assert len(compared) == 4


def test_a_hash_from_a_lower_or_higher_cost_still_verifies_but_an_absurd_one_is_refused(cheap):
    old = accounts.hash_password("password one", cost=accounts.ScryptCost(n=2**5, r=2, p=1))
    assert accounts.verify_password("password one", old)
    absurd = old.replace("n=32,", "n=1073741824,")
    assert not accounts.verify_password("password one", absurd)
    for broken in ("", "plain", "scrypt$n=16,r=1,p=1$!!$!!", "pbkdf2$x$y$z"):
        assert not accounts.verify_password("password one", broken)


def test_passwords_usernames_and_roles_are_checked():
    with pytest.raises(InputError, match="8 to 1024 characters"):
        accounts.check_password("short")
    with pytest.raises(InputError, match="NUL"):
        accounts.check_password("long enough\x00")
    assert accounts.check_username("  J.Smith@Centre.org ") == "j.smith@centre.org"
    for bad in ("", "a b", "x" * 129, "bob\x1b[2J", "<script>"):
        with pytest.raises(InputError, match="Username"):
            accounts.check_username(bad)
    # "use 1-128 letters" refused 'josé' without saying why: only unaccented letters are taken.
    with pytest.raises(InputError, match=r"unaccented letters a-z, digits or \. _ @ \+ -"):
        accounts.check_username("josé")
    with pytest.raises(InputError, match="Role"):
        accounts.check_role("root")
