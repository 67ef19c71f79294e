"""Local accounts: who may use a shared dashboard without an identity provider, and how their passwords are kept.

* **Usernames** are 1-128 characters of letters, digits and ``. _ @ + -``, compared in lower case (an e-mail
  address from an identity provider fits).
* **Roles**: ``educator`` (sees the sessions they own) and ``admin`` (sees every session, manages accounts,
  erases trainees).
* **Passwords** (8-1024 characters) are never stored: :func:`hash_password` keeps a salted scrypt hash from the
  standard library (:func:`hashlib.scrypt`) at the cost OWASP recommends as its minimum for scrypt
  (N = 2**17, r = 8, p = 1: 128 MiB and about 0.3-0.8 s per hash on a small server), with a 16-byte random salt
  and a 32-byte key, written as ``scrypt$n=131072,r=8,p=1$<salt>$<key>`` (base64). The parameters travel with
  the hash, so a later, higher cost applies to new passwords while old ones still verify.
  :func:`verify_password` compares in constant time (:func:`hmac.compare_digest`).
* **Repeated attempts** are limited: after :data:`MAX_FAILED_LOGINS` wrong passwords for one username (or from
  one browser session) within :data:`LOGIN_WINDOW`, further attempts are refused with :class:`LoginLocked`,
  without checking the password, until the oldest of those failures is older than the window. A successful
  sign-in or a new password starts the count again. The store counts them from its audit rows
  (:meth:`nnfb.store.SessionStore.verify_login`), so the command line and the dashboard share one count.
* **Sign-in tokens** keep a dashboard sign-in across page reloads: ``<id>.<expires>.<signature>``, where ``id`` is
  16 random bytes (hex), ``expires`` a Unix time (:data:`TOKEN_LIFETIME` after sign-in) and ``signature`` an
  HMAC-SHA256, keyed with the installation's secret (the key that signs model bundles, :mod:`nnfb.integrity`), of
  both. The library keeps the sha256 of the id, the username, and when it was revoked; a token is honoured only
  when its signature, expiry and library row all agree (:meth:`nnfb.store.SessionStore.actor_for_token`).
"""

from __future__ import annotations

import base64
import hashlib
import hmac
import re
import secrets
from dataclasses import dataclass
from datetime import timedelta

from nnfb.errors import InputError
from nnfb.text import names_text, quote

ROLES = ("educator", "admin")
MAX_FAILED_LOGINS = 5
LOGIN_WINDOW = timedelta(minutes=15)
TOKEN_LIFETIME = timedelta(hours=12)
_TOKEN = re.compile(r"([0-9a-f]{32})\.([0-9]{1,12})\.([0-9a-f]{64})")
MIN_PASSWORD, MAX_PASSWORD = 8, 1024
_USERNAME = re.compile(r"[a-z0-9._@+-]{1,128}")


@dataclass(frozen=True)
class ScryptCost:
    """scrypt's cost parameters: CPU/memory cost ``n`` (a power of two), block size ``r``, parallelism ``p``."""

    n: int = 2**17
    r: int = 8
    p: int = 1

    @property
    def memory(self) -> int:
        """Bytes scrypt needs for these parameters (128 · n · r)."""
        return 128 * self.n * self.r


# The cost of new hashes. Tests lower it (a hash then takes milliseconds); the stored hash records its own cost.
SCRYPT_COST = ScryptCost()
# A stored hash asking for more than this is refused rather than computed (a hand-edited library must not make a
# login allocate gigabytes).
_MAX_COST = ScryptCost(n=2**20, r=16, p=4)
_SALT_BYTES, _KEY_BYTES = 16, 32


class LoginLocked(InputError):
    """Too many wrong passwords for this username (or from this browser session) lately: the attempt was refused
    without checking the password. ``retry_after``: seconds until the next attempt is allowed."""

    def __init__(self, message: str, retry_after: float) -> None:
        super().__init__(message)
        self.retry_after = retry_after


def check_username(name: object) -> str:
    """The username in its stored form (stripped, lower case); :class:`InputError` if it is not a valid one."""
    text = str(name).strip().lower() if name is not None else ""
    if not _USERNAME.fullmatch(text):
        raise InputError(
            f"Username {quote(name)} is not valid; use 1-128 unaccented letters a-z, digits or . _ @ + - "
            "(e.g. 'j.smith' or an e-mail address)."
        )
    return text


def check_role(role: object) -> str:
    if role not in ROLES:
        raise InputError(f"Role {quote(role)} is not a role; give {names_text(ROLES, last='or')}.")
    return str(role)


def check_password(password: object) -> str:
    if not isinstance(password, str) or not MIN_PASSWORD <= len(password) <= MAX_PASSWORD:
        raise InputError(
            f"A password must be text of {MIN_PASSWORD} to {MAX_PASSWORD} characters; choose a "
            "longer one (a few words make a good password)."
        )
    if "\x00" in password:
        raise InputError("A password cannot contain a NUL character; choose another one.")
    return password


def _derive(password: str, salt: bytes, cost: ScryptCost) -> bytes:
    return hashlib.scrypt(
        password.encode("utf-8"), salt=salt, n=cost.n, r=cost.r, p=cost.p, maxmem=cost.memory + 2**20, dklen=_KEY_BYTES
    )


def hash_password(password: str, *, cost: ScryptCost | None = None) -> str:
    """A salted scrypt hash of ``password`` (checked with :func:`check_password`) in the stored text form."""
    cost = cost or SCRYPT_COST
    salt = secrets.token_bytes(_SALT_BYTES)
    key = _derive(check_password(password), salt, cost)
    b64 = base64.b64encode
    return f"scrypt$n={cost.n},r={cost.r},p={cost.p}${b64(salt).decode()}${b64(key).decode()}"


def _parse(stored: str) -> tuple[ScryptCost, bytes, bytes] | None:
    try:
        scheme, params, salt, key = stored.split("$")
        values = dict(part.split("=", 1) for part in params.split(","))
        cost = ScryptCost(n=int(values["n"]), r=int(values["r"]), p=int(values["p"]))
        salt_bytes, key_bytes = base64.b64decode(salt, validate=True), base64.b64decode(key, validate=True)
    except (ValueError, KeyError, AttributeError):
        return None
    sane = (
        scheme == "scrypt"
        and 2 <= cost.n <= _MAX_COST.n
        and cost.n & (cost.n - 1) == 0
        and 1 <= cost.r <= _MAX_COST.r
        and 1 <= cost.p <= _MAX_COST.p
        and len(key_bytes) == _KEY_BYTES
    )
    return (cost, salt_bytes, key_bytes) if sane else None


# Verified against when the username is unknown, so that a wrong name costs as long as a wrong password.
_DUMMY_HASH: str | None = None


def verify_password(password: object, stored: str | None) -> bool:
    """Whether ``password`` matches the stored hash (constant-time compare). ``stored=None`` (no such account or
    no local password) spends the same time and returns ``False``."""
    global _DUMMY_HASH
    if stored is None:
        if _DUMMY_HASH is None or not _DUMMY_HASH.startswith(f"scrypt$n={SCRYPT_COST.n},"):
            _DUMMY_HASH = hash_password("not-a-real-password")
        stored, real = _DUMMY_HASH, False
    else:
        real = True
    parsed = _parse(stored)
    if parsed is None or not isinstance(password, str) or not password or len(password) > MAX_PASSWORD:
        return False
    cost, salt, key = parsed
    return hmac.compare_digest(_derive(password, salt, cost), key) and real


def sign_token(token_id: str, expires: int, key: bytes) -> str:
    """A sign-in token: ``token_id`` (32 hex digits) and its expiry (Unix seconds), signed with ``key``."""
    mac = hmac.new(key, f"nnfb-login-token|{token_id}|{expires}".encode("ascii"), hashlib.sha256).hexdigest()
    return f"{token_id}.{expires}.{mac}"


def read_token(token: object, key: bytes) -> tuple[str, int] | None:
    """(token id, expiry) of a token :func:`sign_token` made with ``key``; ``None`` for anything else."""
    if not isinstance(token, str):
        return None
    found = _TOKEN.fullmatch(token)
    if found is None:
        return None
    token_id, expires = found.group(1), int(found.group(2))
    if not hmac.compare_digest(sign_token(token_id, expires, key), token):
        return None
    return token_id, expires
