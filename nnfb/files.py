"""Writing files safely: to a temporary name in the same folder, then renamed into place.

A reader never sees half a file, a crash leaves the old file intact, and a failed write (disk full, no permission)
leaves no debris behind. Every file nnfb writes goes through here: whole (:func:`write_bytes_atomic`,
:func:`write_text_atomic`) or piece by piece (:func:`atomic_text_writer`), so that a large output is never held in
memory at once.
"""

from __future__ import annotations

import os
import tempfile
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import BinaryIO


def new_file_mode() -> int:
    """The mode the umask gives an ordinary new file (0o644 under the usual 022): mkstemp makes its temporary file
    private (0o600), which a file written for someone else to read must not keep."""
    umask = os.umask(0)
    os.umask(umask)
    return 0o666 & ~umask


@contextmanager
def _atomic_handle(path: str | os.PathLike[str]) -> Iterator[BinaryIO]:
    """A binary handle on a temporary file next to ``path``, renamed onto ``path`` when the block ends without an
    error (after an ``fsync``), removed when it raises."""
    path = Path(path)
    folder = path.parent if str(path.parent) else Path(".")
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=folder)
    try:
        with os.fdopen(fd, "wb") as handle:
            yield handle
            handle.flush()
            os.fsync(handle.fileno())
        os.chmod(tmp, new_file_mode())
        os.replace(tmp, path)
    except BaseException:
        try:
            os.unlink(tmp)
        except FileNotFoundError:
            pass
        raise


def write_bytes_atomic(path: str | os.PathLike[str], data: bytes) -> Path:
    """Write ``data`` to ``path`` atomically (same-folder temporary file + ``os.replace``); returns the path."""
    with _atomic_handle(path) as handle:
        handle.write(data)
    return Path(path)


def write_text_atomic(path: str | os.PathLike[str], text: str, encoding: str = "utf-8") -> Path:
    """Write ``text`` to ``path`` atomically (see :func:`write_bytes_atomic`)."""
    return write_bytes_atomic(path, text.encode(encoding))


@contextmanager
def atomic_text_writer(path: str | os.PathLike[str], encoding: str = "utf-8") -> Iterator[Callable[[str], None]]:
    """A ``write(text)`` function that appends to a temporary file, renamed onto ``path`` when the block ends
    without an error; the same bytes as :func:`write_text_atomic` of the pieces joined, with one piece in memory.

    >>> with atomic_text_writer("out.csv") as write:  # doctest: +SKIP
    ...     for chunk in chunks:
    ...         write(chunk)
    """
    with _atomic_handle(path) as handle:

        def write(text: str) -> None:
            handle.write(text.encode(encoding))

        yield write
