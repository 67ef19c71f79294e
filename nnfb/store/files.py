"""Writing output files safely: to a temporary name next to the target, then renamed into place; and refusing,
before any work, an output that would destroy an input, a session library or a model bundle.

``write_bytes_atomic``/``write_text_atomic`` have the names and promises of ``nnfb.files`` (arriving from the
lead's branch); once it lands, this module's writers become imports of it.
"""

from __future__ import annotations

import os
import tempfile
from collections.abc import Iterable
from pathlib import Path

from nnfb.errors import InputError
from nnfb.files import new_file_mode
from nnfb.text import quote

_SQLITE_MAGIC = b"SQLite format 3\x00"
_MODEL_FILES = ("nn.pt", "nn.npz", "forest.npz", "density.npz")


def write_bytes_atomic(path: str | os.PathLike[str], data: bytes) -> Path:
    """Write ``data`` to ``path``: to a temporary file in the same folder, flushed to disk, then renamed over
    ``path`` (readers see the old file or the new one, never half of one). :class:`InputError` if it cannot."""
    target = Path(path)
    try:
        target.parent.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(prefix=f".{target.name}.", suffix=".tmp", dir=target.parent)
    except OSError as err:
        raise InputError(f"Cannot write {quote(str(target))}: {err.strerror or err}; choose another --out.") from err
    try:
        with os.fdopen(fd, "wb") as handle:
            handle.write(data)
            handle.flush()
            os.fsync(handle.fileno())
        os.chmod(tmp, new_file_mode())  # as an ordinary new file (mkstemp makes it private)
        os.replace(tmp, target)
    except OSError as err:
        Path(tmp).unlink(missing_ok=True)
        raise InputError(f"Cannot write {quote(str(target))}: {err.strerror or err}; choose another --out.") from err
    return target


def write_text_atomic(path: str | os.PathLike[str], text: str) -> Path:
    """:func:`write_bytes_atomic` of ``text`` in UTF-8."""
    return write_bytes_atomic(path, text.encode("utf-8"))


def _same(a: Path, b: Path) -> bool:
    try:
        if a.exists() and b.exists():
            return os.path.samefile(a, b)
    except OSError:
        pass
    return a.resolve() == b.resolve()


def _is_library(path: Path) -> bool:
    try:
        with path.open("rb") as handle:
            head = handle.read(100)
    except OSError:
        return False
    return head.startswith(_SQLITE_MAGIC)


def is_bundle_folder(folder: Path) -> bool:
    """Whether ``folder`` looks like a model bundle (format 2's manifest, or format 1's metadata and weights)."""
    if (folder / "manifest.json").is_file():
        return True
    return (folder / "metadata.json").is_file() and any((folder / name).is_file() for name in _MODEL_FILES)


def check_output(
    out: str | os.PathLike[str],
    *,
    inputs: Iterable[str | os.PathLike[str]] = (),
    library: str | os.PathLike[str] | None = None,
) -> Path:
    """``out`` if it is safe to write; else :class:`InputError` (call it before doing any work).

    Refused: the session library itself (or its ``-wal``/``-shm`` files), any SQLite database, any of
    ``inputs``, a path inside a model bundle (a folder holding ``manifest.json``, or ``metadata.json`` next to
    a model file such as ``nn.pt``/``nn.npz``), a folder,
    and anything that exists but is not a regular file (``/dev/null``, a device, a pipe).
    """
    target = Path(out)
    where = quote(str(target))
    if library is not None:
        db = Path(library)
        for twin in (db, db.with_name(db.name + "-wal"), db.with_name(db.name + "-shm")):
            if _same(target, twin):
                raise InputError(
                    f"--out {where} is the session library; writing there would destroy it. Choose another file name."
                )
    for source in inputs:
        if _same(target, Path(source)):
            raise InputError(
                f"--out {where} is one of the inputs; writing there would destroy it. Choose another file name."
            )
    if target.is_dir():
        raise InputError(f"--out {where} is a folder; give a file name inside it.")
    if target.exists() and not target.is_file():
        raise InputError(f"--out {where} exists and is not a regular file; give a file name.")
    if target.is_file() and _is_library(target):
        raise InputError(
            f"--out {where} is an SQLite database (a session library?); writing there would destroy "
            "it. Choose another file name."
        )
    for folder in target.resolve().parents:
        if is_bundle_folder(folder):
            raise InputError(
                f"--out {where} is inside the model bundle {quote(str(folder))}; writing there would "
                "break it. Choose a file outside the bundle."
            )
    return target
