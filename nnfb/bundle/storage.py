"""A bundle on disk: reading its folder (plain files only, each read once, exactly those its manifest lists, each
matching its hash) and writing one atomically.

Reading refuses anything but regular files inside the folder — a symbolic link (``nn.npz -> /etc/passwd``), a
sub-folder, a device — before reading a byte, and opens every file with ``O_NOFOLLOW`` so a link swapped in
meanwhile is refused too. Writing builds the whole bundle in a temporary folder next to the destination and
renames it into place: a reader sees the old bundle or the new one, never half of one, and a destination that
holds anything but a bundle is refused before anything is written.
"""

from __future__ import annotations

import errno
import os
import secrets
import shlex
import shutil
import stat
from collections.abc import Mapping
from pathlib import Path
from typing import Any

from nnfb.bundle.checks import parse_manifest
from nnfb.bundle.kinds import MODEL_KINDS
from nnfb.bundle.strict import FORMAT_TAG, MANIFEST_FILE, METADATA_FILE, RETRAIN, parse_json
from nnfb.errors import BundleError
from nnfb.integrity import sha256_hex
from nnfb.text import names_text, quote

MAX_FILE_BYTES = 512 * 2**20
# Every name a bundle of any format has held: a folder of only these may be replaced by a new bundle.
BUNDLE_NAMES = frozenset({MANIFEST_FILE, METADATA_FILE, "nn.npz", "forest.npz", "nn.pt"})
# What file managers leave in a folder they show or copy: macOS Finder's .DS_Store (and its "._" AppleDouble twins
# on FAT, exFAT and SMB volumes), Windows Explorer's Thumbs.db and desktop.ini. A bundle never reads them, so as
# plain files they are passed over: a bundle looked at in Finder stays loadable and replaceable.
FILE_MANAGER_NAMES = frozenset({".DS_Store", "Thumbs.db", "desktop.ini"})


def is_file_manager_litter(name: str) -> bool:
    return name in FILE_MANAGER_NAMES or name.startswith("._")


def where_label(directory: Path) -> str:
    """How messages name a bundle folder: its path, or the end of a long one (the folder name matters most)."""
    text = str(directory)
    return repr(text) if len(text) <= 60 else repr("…" + text[-59:])


def check_folder(directory: Path, where: str) -> None:
    """A bundle folder that exists and is a folder (one line naming the fix otherwise)."""
    if directory.is_file():
        raise BundleError(f"{where} is a file; give the model directory that 'python -m nnfb train' wrote.")
    if not directory.is_dir():
        raise BundleError(f"Model directory {where} does not exist; train one with 'python -m nnfb train'.")


def list_plain_files(directory: Path, where: str) -> list[str]:
    """The names in a bundle folder, all regular files (symbolic links, folders, devices refused), without a file
    manager's litter (:func:`is_file_manager_litter`)."""
    try:
        entries = sorted(os.scandir(directory), key=lambda e: e.name)
    except OSError as err:
        raise BundleError(f"Cannot read the model directory {where} ({err.strerror}); check its permissions.") from err
    names = []
    for entry in entries:
        if not entry.is_file(follow_symlinks=False) and not is_bundle_like(entries):
            # Not a bundle at all (`--model ~/Documents`): say so, never "remove 'Photos'".
            raise BundleError(
                f"{where} is not an nnfb model bundle (no {MANIFEST_FILE}); train one with 'python -m nnfb train'."
            )
        if entry.is_symlink():
            raise BundleError(
                f"{where}: {quote(entry.name)} is a symbolic link; a model bundle holds plain files only, so nnfb "
                f"does not follow it. Copy the bundle with its files (cp -rL), or {RETRAIN}."
            )
        if not entry.is_file(follow_symlinks=False):
            raise BundleError(
                f"{where}: {quote(entry.name)} is not a plain file (a folder or a device); a model bundle holds "
                f"plain files only. Remove it, or {RETRAIN}."
            )
        if not is_file_manager_litter(entry.name):
            names.append(entry.name)
    return names


def is_bundle_like(entries: list[os.DirEntry[str]]) -> bool:
    """Whether a folder's entries hold a bundle's manifest or metadata (of any format), whatever their type."""
    return any(e.name in (MANIFEST_FILE, METADATA_FILE) for e in entries)


def read_plain_file(path: Path, where: str) -> bytes:
    """The bytes of one file of a bundle, never through a link, at most :data:`MAX_FILE_BYTES`."""
    try:
        fd = os.open(path, os.O_RDONLY | getattr(os, "O_NOFOLLOW", 0) | getattr(os, "O_NONBLOCK", 0))
    except OSError as err:
        if err.errno == errno.ELOOP:
            raise BundleError(f"{where}: {quote(path.name)} is a symbolic link; nnfb does not follow it.") from None
        raise BundleError(f"{where}: cannot read {path.name} ({err.strerror}); {RETRAIN}.") from None
    with os.fdopen(fd, "rb") as handle:
        info = os.fstat(handle.fileno())
        if not stat.S_ISREG(info.st_mode):
            raise BundleError(
                f"{where}: {quote(path.name)} is not a plain file; a model bundle holds plain files only."
            )
        if info.st_size > MAX_FILE_BYTES:
            raise BundleError(
                f"{where}: {path.name} is {info.st_size:,} bytes, larger than any bundle file can be; {RETRAIN}."
            )
        data = handle.read(MAX_FILE_BYTES + 1)
    if len(data) > MAX_FILE_BYTES:
        raise BundleError(f"{where}: {path.name} grew while it was read; {RETRAIN}.")
    return data


def refuse_unsigned(directory: Path, names: list[str], where: str) -> None:
    """A folder without a manifest: say what it is — format 1 (convert it), another version, or not ours."""
    if METADATA_FILE not in names:
        raise BundleError(
            f"{where} is not an nnfb model bundle (no {MANIFEST_FILE}); train one with 'python -m nnfb train'."
        )
    refuse_unsigned_metadata(read_plain_file(directory / METADATA_FILE, where), where, shlex.quote(str(directory)))


def refuse_unsigned_metadata(metadata_bytes: bytes, where: str, directory: str = "DIR") -> None:
    """Files without a manifest but with this ``metadata.json``: one line saying what they are and what to do
    (``directory``: how the convert command names the bundle's folder)."""
    from nnfb.version import BUNDLE_FORMAT_VERSION

    metadata = parse_json(metadata_bytes, METADATA_FILE, where)
    if not isinstance(metadata, dict) or metadata.get("format") != FORMAT_TAG:
        raise BundleError(f"{where} is not an nnfb model bundle (wrong format tag); {RETRAIN}.")
    version = metadata.get("format_version")
    if version == 1 and not isinstance(version, bool):
        raise BundleError(
            f"{where} was saved by nnfb {quote(metadata.get('nnfb_version'))} in bundle format 1, which this nnfb "
            f"no longer loads; convert it with 'python -m nnfb convert-model {directory} --data TRAIN.csv --out "
            "NEW_DIR' (TRAIN.csv: the table it was trained on)."
        )
    if version == BUNDLE_FORMAT_VERSION:
        raise BundleError(f"{where}: {MANIFEST_FILE} is missing; restore the bundle's copy of it, or {RETRAIN}.")
    raise BundleError(
        f"{where} was saved in bundle format {quote(version)} by nnfb {quote(metadata.get('nnfb_version'))}; this "
        f"nnfb reads format {BUNDLE_FORMAT_VERSION}. Use the nnfb that saved it, or {RETRAIN}."
    )


# -- the files a manifest lists -------------------------------------------------------------------------------


def read_manifest(directory: Path, where: str) -> tuple[list[str], dict[str, Any]]:
    """The names in a bundle folder (plain files only) and its manifest, checked for shape, not signature."""
    names = list_plain_files(directory, where)
    if MANIFEST_FILE not in names:
        refuse_unsigned(directory, names, where)
    allowed = [k.filename for k in MODEL_KINDS.values()] + [METADATA_FILE]
    return names, parse_manifest(read_plain_file(directory / MANIFEST_FILE, where), where, allowed)


def read_listed_files(directory: Path, names: list[str], manifest: Mapping[str, Any], where: str) -> dict[str, bytes]:
    """The files the manifest lists (none missing, no other file in the folder), each read once."""
    listed = set(manifest["files"])
    extra = sorted(set(names) - listed - {MANIFEST_FILE})
    if extra:
        raise BundleError(
            f"{where} holds {quote(extra[0])}, which is not one of its files ({MANIFEST_FILE} lists "
            f"{names_text(sorted(listed))}); remove it, or retrain the model."
        )
    missing = sorted(listed - set(names))
    if missing:
        raise BundleError(
            f"{where}: {missing[0]} is missing ({MANIFEST_FILE} lists it); restore it or retrain the model."
        )
    return {name: read_plain_file(directory / name, where) for name in sorted(listed)}


def check_listed_files(files: Mapping[str, bytes], manifest: Mapping[str, Any], where: str) -> None:
    """Exactly the files the manifest lists, each with the hash it lists."""
    listed = manifest["files"]
    for name in sorted(set(files) | set(listed)):
        if name not in files:
            raise BundleError(
                f"{where}: {name} is missing ({MANIFEST_FILE} lists it); restore it or retrain the model."
            )
        if name not in listed:
            raise BundleError(f"{where} holds {quote(name)}, which {MANIFEST_FILE} does not list; retrain the model.")
        if sha256_hex(files[name]) != listed[name]:
            raise BundleError(
                f"{where}: {name} does not match its hash in {MANIFEST_FILE} (corrupt or modified after it was "
                "saved); restore the original copy or retrain the model."
            )


# -- writing ------------------------------------------------------------------------------------------------------


def check_destination(directory: str | os.PathLike[str]) -> Path:
    """Where a new bundle may be written: a new path, an empty folder, or a folder holding a bundle (replaced).

    Anything else — a file, ``/dev/null``, a link, a folder with other files — is refused with a
    :class:`BundleError` before any work is done. Call it before training, so a bad ``--out`` fails fast.
    """
    path = Path(directory)
    shown = where_label(path)
    if path.is_symlink():
        raise BundleError(f"Cannot save a model to {shown}: it is a symbolic link; give the folder itself.")
    if path.exists() and not path.is_dir():
        raise BundleError(f"Cannot save a model to {shown}: it exists and is not a folder; give a new folder.")
    if path.is_dir():
        try:
            names = {p.name for p in path.iterdir()}
        except OSError as err:
            raise BundleError(f"Cannot save a model to {shown} ({err.strerror}); choose another folder.") from err
        others = sorted(n for n in names - BUNDLE_NAMES if not is_file_manager_litter(n))
        if others:
            listed = ", ".join(quote(n) for n in others[:3]) + (", …" if len(others) > 3 else "")
            raise BundleError(
                f"Cannot save a model to {shown}: it is a folder holding other files ({listed}); give a new or empty "
                "folder, or an old model's folder."
            )
    return path


def write_folder(files: Mapping[str, bytes], destination: Path, *, replace_any: bool = False) -> Path:
    """Write ``files`` as the folder ``destination``, atomically: a temporary folder next to it, renamed into place.

    An existing folder at ``destination`` (checked by :func:`check_destination` unless ``replace_any``) is moved
    aside first and removed after the rename. Raises :class:`OSError` for a folder that cannot be written.
    """
    if not replace_any:
        check_destination(destination)
    parent = destination.parent
    parent.mkdir(parents=True, exist_ok=True)
    staging = parent / f".{destination.name}.{secrets.token_hex(6)}.tmp"
    os.mkdir(staging)  # the default mode (the umask decides), unlike mkdtemp's 0700
    try:
        for name, data in files.items():
            fd = os.open(staging / name, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o666)
            with os.fdopen(fd, "wb") as handle:
                handle.write(data)
                handle.flush()
                os.fsync(handle.fileno())
        _fsync_dir(staging)
        if destination.is_dir() and not destination.is_symlink():
            aside = parent / f".{destination.name}.{secrets.token_hex(6)}.old"
            os.rename(destination, aside)
            try:
                os.rename(staging, destination)
            except OSError:
                os.rename(aside, destination)
                raise
            shutil.rmtree(aside, ignore_errors=True)
        else:
            os.rename(staging, destination)
        _fsync_dir(parent)
    finally:
        if staging.exists():
            shutil.rmtree(staging, ignore_errors=True)
    return destination


def _fsync_dir(path: Path) -> None:
    try:
        fd = os.open(path, os.O_RDONLY)
    except OSError:
        return
    try:
        os.fsync(fd)
    except OSError:
        pass
    finally:
        os.close(fd)


__all__ = [
    "BUNDLE_NAMES",
    "check_destination",
    "check_folder",
    "check_listed_files",
    "list_plain_files",
    "read_listed_files",
    "read_manifest",
    "read_plain_file",
    "refuse_unsigned",
    "refuse_unsigned_metadata",
    "where_label",
    "write_folder",
]
