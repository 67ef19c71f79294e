"""Integrity records: a manifest of sha256 hashes signed with HMAC-SHA256 under a per-installation key.

A model bundle's ``manifest.json`` lists the sha256 of every other file and carries an HMAC over that list, keyed
with a secret only this installation knows::

    {"format": "nnfb-model-bundle-manifest", "format_version": 2,
     "files": {"metadata.json": "<sha256>", "nn.npz": "<sha256>"},
     "signature": {"algorithm": "hmac-sha256", "key_id": "<16 hex>", "value": "<64 hex>"}}

The HMAC covers the canonical JSON (sorted keys, no spaces, ASCII) of ``format``, ``format_version`` and
``files``. The key is 32 random bytes in ``$NNFB_SECRET_FILE``, else ``$XDG_CONFIG_HOME/nnfb/secret.key``
(``~/.config/nnfb/secret.key``), created with mode 0600 the first time something is signed and never printed;
``key_id`` (the first 16 hex digits of its sha256) names it without revealing it.

What this protects: editing, adding, removing or swapping any file of a signed bundle without the key is
detected, because the hashes no longer match the manifest or the manifest no longer matches its signature.
What it does not: anyone who can read the key file can sign anything, and a bundle signed elsewhere carries a key
this installation does not have (the user must vouch for it: ``python -m nnfb trust-model DIR``).
"""

from __future__ import annotations

import hashlib
import hmac
import json
import os
import secrets
import stat
from collections.abc import Mapping
from pathlib import Path
from typing import Any

from nnfb.errors import BundleError

SECRET_ENV = "NNFB_SECRET_FILE"
KEY_BYTES = 32
ALGORITHM = "hmac-sha256"
MANIFEST_TAG = "nnfb-model-bundle-manifest"
MANIFEST_VERSION = 2


def secret_path(environ: Mapping[str, str] | None = None) -> Path:
    """Where this installation's key lives: ``$NNFB_SECRET_FILE``, else ``$XDG_CONFIG_HOME/nnfb/secret.key``."""
    env = os.environ if environ is None else environ
    explicit = env.get(SECRET_ENV, "").strip()
    if explicit:
        return Path(explicit).expanduser()
    config = env.get("XDG_CONFIG_HOME", "").strip()
    base = Path(config).expanduser() if config else Path.home() / ".config"
    return base / "nnfb" / "secret.key"


def installation_key(*, create: bool = False, environ: Mapping[str, str] | None = None) -> bytes | None:
    """This installation's key; ``None`` if there is none yet and ``create`` is false.

    With ``create``, a missing key is made: 32 bytes from :mod:`secrets`, written to a private temporary file
    and linked into place, so two processes saving at once end up with one key. A key file that is not a
    regular file of 32 bytes, or that others may read or write, is refused (:class:`BundleError`): a key others
    can read is a key others can sign with.
    """
    path = secret_path(environ)
    try:
        return _read_key(path)
    except (FileNotFoundError, NotADirectoryError):
        if not create:
            return None
    except OSError as err:
        raise BundleError(
            f"Cannot read this installation's signing key {_shown(path)} ({err.strerror or err}); check its "
            "permissions."
        ) from err
    try:
        _create_key(path)
        return _read_key(path)
    except OSError as err:
        raise BundleError(
            f"Cannot create this installation's signing key at {_shown(path)} ({err.strerror or err}); set "
            f"{SECRET_ENV} to a file in a folder you can write."
        ) from err


def key_id(key: bytes) -> str:
    """The public name of a key: the first 16 hex digits of its sha256."""
    return hashlib.sha256(key).hexdigest()[:16]


def sha256_hex(data: bytes) -> str:
    return hashlib.sha256(data).hexdigest()


def canonical_payload(files: Mapping[str, str]) -> bytes:
    """The bytes the signature covers: canonical JSON of the format fields and the file hashes."""
    document = {"files": dict(files), "format": MANIFEST_TAG, "format_version": MANIFEST_VERSION}
    return json.dumps(document, sort_keys=True, separators=(",", ":"), ensure_ascii=True).encode("ascii")


def signature(files: Mapping[str, str], key: bytes) -> str:
    return hmac.new(key, canonical_payload(files), hashlib.sha256).hexdigest()


def build_manifest(files: Mapping[str, bytes], key: bytes) -> bytes:
    """``manifest.json`` for ``files`` (name → content), signed with ``key``; deterministic."""
    hashes = {name: sha256_hex(data) for name, data in sorted(files.items())}
    manifest = {
        "format": MANIFEST_TAG,
        "format_version": MANIFEST_VERSION,
        "files": hashes,
        "signature": {"algorithm": ALGORITHM, "key_id": key_id(key), "value": signature(hashes, key)},
    }
    return manifest_bytes(manifest)


def manifest_bytes(manifest: Mapping[str, Any]) -> bytes:
    """The one way a manifest is written (indented, sorted keys, ASCII): a manifest read back must be exactly this,
    so that no byte of ``manifest.json`` can change unnoticed, not even whitespace."""
    return (json.dumps(manifest, indent=2, sort_keys=True, ensure_ascii=True) + "\n").encode("ascii")


def signature_status(manifest: Mapping[str, Any], key: bytes | None) -> str:
    """``"valid"``, ``"other_key"`` (signed by another installation, or none exists here yet) or ``"invalid"``
    (this installation's key, but the manifest was changed after signing). ``manifest`` is already checked
    for shape (see :func:`nnfb.bundle.checks.parse_manifest`)."""
    sig = manifest["signature"]
    if key is None or not hmac.compare_digest(str(sig["key_id"]), key_id(key)):
        return "other_key"
    expected = signature(manifest["files"], key)
    return "valid" if hmac.compare_digest(str(sig["value"]), expected) else "invalid"


def _read_key(path: Path) -> bytes:
    info = path.lstat()  # FileNotFoundError propagates: "no key yet"
    if not stat.S_ISREG(info.st_mode):
        raise BundleError(
            f"This installation's signing key {_shown(path)} is not a regular file (a link or a folder); remove it "
            "to have a new key made (bundles signed with the old one then need 'python -m nnfb trust-model DIR')."
        )
    if info.st_mode & 0o077:
        raise BundleError(
            f"This installation's signing key {_shown(path)} can be read or written by other users (mode "
            f"{stat.S_IMODE(info.st_mode):03o}); make it private with 'chmod 600 {path}'."
        )
    data = path.read_bytes()
    if len(data) != KEY_BYTES:
        raise BundleError(
            f"This installation's signing key {_shown(path)} holds {len(data)} bytes, not {KEY_BYTES}; remove it to "
            "have a new key made (bundles signed with the old one then need 'python -m nnfb trust-model DIR')."
        )
    return data


def _create_key(path: Path) -> None:
    path.parent.mkdir(mode=0o700, parents=True, exist_ok=True)
    tmp = path.with_name(f".{path.name}.{secrets.token_hex(6)}.tmp")
    fd = os.open(tmp, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o600)
    try:
        with os.fdopen(fd, "wb") as handle:
            handle.write(secrets.token_bytes(KEY_BYTES))
            handle.flush()
            os.fsync(handle.fileno())
        try:
            os.link(tmp, path)  # never replaces a key another process made in the meantime
        except FileExistsError:
            pass
        except OSError:  # a file system without hard links
            if not path.exists():
                os.rename(tmp, path)
    finally:
        tmp.unlink(missing_ok=True)


def _shown(path: Path) -> str:
    text = str(path)
    return repr(text if len(text) <= 80 else "…" + text[-79:])


__all__ = [
    "ALGORITHM",
    "KEY_BYTES",
    "MANIFEST_TAG",
    "MANIFEST_VERSION",
    "SECRET_ENV",
    "build_manifest",
    "canonical_payload",
    "installation_key",
    "key_id",
    "manifest_bytes",
    "secret_path",
    "sha256_hex",
    "signature",
    "signature_status",
]
