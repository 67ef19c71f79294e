"""nnfb.integrity: the per-installation key (where, how it is made, when it is refused) and the signature."""

from __future__ import annotations

import json
import stat
import threading
from pathlib import Path

import pytest

from nnfb.errors import BundleError
from nnfb.integrity import (
    build_manifest,
    canonical_payload,
    installation_key,
    key_id,
    manifest_bytes,
    secret_path,
    signature,
    signature_status,
)


def test_the_key_lives_where_the_environment_says(tmp_path):
    assert secret_path({"NNFB_SECRET_FILE": str(tmp_path / "k")}) == tmp_path / "k"
    assert secret_path({"XDG_CONFIG_HOME": str(tmp_path)}) == tmp_path / "nnfb" / "secret.key"
    assert secret_path({}) == Path.home() / ".config" / "nnfb" / "secret.key"


def test_a_key_is_made_once_private_and_of_32_random_bytes(tmp_path):
    env = {"NNFB_SECRET_FILE": str(tmp_path / "conf" / "secret.key")}
    assert installation_key(environ=env) is None  # reading never creates one
    key = installation_key(create=True, environ=env)
    path = tmp_path / "conf" / "secret.key"
    assert len(key) == 32 and path.read_bytes() == key
    assert stat.S_IMODE(path.stat().st_mode) == 0o600
    assert installation_key(create=True, environ=env) == key
    assert installation_key(create=True, environ={"NNFB_SECRET_FILE": str(tmp_path / "other")}) != key
    assert [p.name for p in (tmp_path / "conf").iterdir()] == ["secret.key"]  # no temporary file left


def test_processes_making_the_key_at_once_agree_on_one(tmp_path):
    env = {"NNFB_SECRET_FILE": str(tmp_path / "secret.key")}
    keys: list[bytes] = []
    threads = [
        threading.Thread(target=lambda: keys.append(installation_key(create=True, environ=env))) for _ in range(8)
    ]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    assert len(set(keys)) == 1 and len(keys) == 8


@pytest.mark.parametrize(
    ("make", "message"),
    [
        (
            lambda p: (p.write_bytes(b"x" * 32), p.chmod(0o644)),
            r"can be read or written by other users \(mode 644\); "
            r"make it private with 'chmod 600",
        ),
        (lambda p: (p.write_bytes(b"short"), p.chmod(0o600)), r"holds 5 bytes, not 32; remove it"),
        (lambda p: p.mkdir(), r"is not a regular file"),
        (lambda p: p.symlink_to("/etc/passwd"), r"is not a regular file"),
    ],
    ids=["readable_by_others", "wrong_size", "a_folder", "a_link"],
)
def test_a_key_file_that_cannot_be_trusted_is_refused(tmp_path, make, message):
    path = tmp_path / "secret.key"
    make(path)
    with pytest.raises(BundleError, match=message):
        installation_key(environ={"NNFB_SECRET_FILE": str(path)})


def test_a_key_that_cannot_be_made_says_how_to_fix_it(tmp_path):
    blocked = tmp_path / "file"
    blocked.write_text("not a folder")
    with pytest.raises(BundleError, match="Cannot create this installation's signing key .* set NNFB_SECRET_FILE"):
        installation_key(create=True, environ={"NNFB_SECRET_FILE": str(blocked / "secret.key")})


def test_the_signature_covers_the_file_hashes_and_the_format():
    key = b"k" * 32
    manifest = json.loads(build_manifest({"metadata.json": b"{}", "nn.npz": b"w"}, key))
    assert signature_status(manifest, key) == "valid"
    assert signature_status(manifest, b"j" * 32) == "other_key"
    assert signature_status(manifest, None) == "other_key"
    manifest["files"]["nn.npz"] = "0" * 64
    assert signature_status(manifest, key) == "invalid"
    assert canonical_payload({"b": "1", "a": "2"}) == (
        b'{"files":{"a":"2","b":"1"},"format":"nnfb-model-bundle-manifest","format_version":2}'
    )
    assert signature({"a": "1"}, key) != signature({"a": "1"}, b"j" * 32)
    assert manifest_bytes(manifest).endswith(b"}\n") and len(key_id(key)) == 16
