"""Vouching for a bundle another installation signed: :func:`trust_bundle` checks it as loading does, except for
the signature, and re-signs its manifest with this installation's key (``python -m nnfb trust-model DIR``).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from nnfb.bundle.core import ModelBundle, build_bundle
from nnfb.bundle.storage import check_folder, check_listed_files, read_listed_files, read_manifest
from nnfb.bundle.storage import where_label as _where
from nnfb.bundle.strict import MANIFEST_FILE
from nnfb.errors import BundleError
from nnfb.integrity import build_manifest, installation_key, signature_status


@dataclass(frozen=True)
class TrustResult:
    """What :func:`trust_bundle` did: the bundle it checked, the key that had signed it, whether it re-signed."""

    bundle: ModelBundle
    previous_key_id: str
    key_id: str
    signed: bool


def trust_bundle(directory: str | Path) -> TrustResult:
    """Vouch for the bundle in ``directory`` as this installation: check it as :meth:`ModelBundle.load` does except
    for the signature (its files must match its manifest, every value must be consistent), then sign its manifest
    with this installation's key (``manifest.json`` replaced atomically; no other file is touched).

    Refused: a bundle whose files do not match its own manifest, and one this installation signed whose manifest
    was changed since (that is tampering, not another installation). A bundle already signed here is left as is.
    """
    from nnfb.files import write_bytes_atomic
    from nnfb.integrity import key_id

    directory = Path(directory)
    where = _where(directory)
    check_folder(directory, where)
    names, manifest = read_manifest(directory, where)
    previous = str(manifest["signature"]["key_id"])
    status = signature_status(manifest, installation_key())
    if status == "invalid":
        raise BundleError(
            f"{where} was signed by this installation and changed since ({MANIFEST_FILE} does not match its "
            "signature); nnfb will not sign it again. Restore the original copy or retrain the model."
        )
    files = read_listed_files(directory, names, manifest, where)
    check_listed_files(files, manifest, where)
    bundle = build_bundle(files, where, manifest)
    if status == "valid":
        return TrustResult(bundle, previous, previous, signed=False)
    key = installation_key(create=True)
    assert key is not None
    try:
        write_bytes_atomic(directory / MANIFEST_FILE, build_manifest(files, key))
    except OSError as err:
        raise BundleError(f"Cannot sign {where} ({err.strerror or err}); make its folder writable.") from err
    return TrustResult(bundle, previous, key_id(key), signed=True)
