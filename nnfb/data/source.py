"""Where a table's bytes come from and whether they are text at all: paths (missing, a folder, unreadable, too
big), uploads and bytes, the encoding (UTF-8 or UTF-16, with or without BOM), files that are not CSV (images,
archives, pickles, web pages, JSON), and the text read back as lines, a block at a time."""

from __future__ import annotations

import codecs
import hashlib
import io
import itertools
import json
import os
import re
import stat
from collections.abc import Callable, Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import IO, Any

from nnfb import limits
from nnfb.errors import InputError
from nnfb.text import quote

_MAGIC = {
    b"\x89PNG": "a PNG image",
    b"\xff\xd8\xff": "a JPEG image",
    b"GIF8": "a GIF image",
    b"%PDF": "a PDF document",
    b"PK\x03\x04": "a ZIP archive (or an Excel .xlsx workbook)",
    b"\xd0\xcf\x11\xe0": "an old Excel/Office document",
    b"\x1f\x8b": "a gzip archive",
    b"SQLite format 3": "an SQLite database",
    # Pickle protocols 2-5 (protocol 0/1 pickles are text and fail as CSV); nothing here ever unpickles.
    b"\x80\x02": "a Python pickle",
    b"\x80\x03": "a Python pickle",
    b"\x80\x04": "a Python pickle",
    b"\x80\x05": "a Python pickle",
    b"7z\xbc\xaf\x27\x1c": "a 7-Zip archive",
    b"Rar!": "a RAR archive",
    b"\x93NUMPY": "a NumPy array file",
}
_MARKUP_PREFIXES = ("<!doctype", "<html", "<?xml", "<svg", "<table")
_BLOCK = 1 << 20  # bytes (or characters) read at a time
# A file that starts like JSON is parsed as JSON to say so when it is at most this big; beyond, its start decides.
_JSON_SNIFF_BYTES = 8 * 2**20
_JSON_START = re.compile(r'(\[\s*[\[{"\d-]|\{\s*")')

Source = str | Path | bytes | IO[bytes] | IO[str]


@dataclass
class _Input:
    """Where a table's bytes come from: memory (an upload, bytes), or a file that is read twice — checked and
    hashed block by block, then parsed as a stream — so that its bytes are never all in memory at once."""

    name: str
    max_bytes: int
    raw: bytes | None = None
    path: Path | None = None
    stamp: tuple[int, int] | None = None  # (size, mtime_ns) of the file when it was first read

    @property
    def size(self) -> int:
        """The number of bytes (a non-blank row of n fields takes at least n of them)."""
        return len(self.raw) if self.raw is not None else self.stamp[0]  # type: ignore[index]

    @classmethod
    def of(cls, source: Source, name: str | None, max_bytes: int) -> _Input:
        if isinstance(source, (str, Path)):
            path = Path(source)
            name = name or path.name
            info = _stat_table_path(path, name, max_bytes)
            if not stat.S_ISREG(info.st_mode):  # a pipe or a device (/dev/stdin) can be read only once
                try:
                    with path.open("rb") as handle:
                        return cls(name, max_bytes, raw=_read_stream(handle, name, max_bytes))
                except OSError as err:
                    raise InputError(f"File {_quote_path(path)} cannot be read ({err.strerror or err}).") from err
            return cls(name, max_bytes, path=path, stamp=(info.st_size, info.st_mtime_ns))
        return cls(name or _source_name(source), max_bytes, raw=_read_stream(source, name, max_bytes))

    def blocks(self) -> Iterator[bytes]:
        """The bytes, a block at a time (at most ``max_bytes`` of them)."""
        if self.raw is not None:
            for start in range(0, len(self.raw), _BLOCK):
                yield self.raw[start : start + _BLOCK]
            return
        assert self.path is not None
        total = 0
        try:
            with self.path.open("rb") as handle:
                while block := handle.read(_BLOCK):
                    total += len(block)
                    _check_size(total, self.max_bytes, self.name, known=False)
                    yield block
        except OSError as err:
            raise InputError(f"File {_quote_path(self.path)} cannot be read ({err.strerror or err}).") from err

    def text(self, encoding: str) -> IO[str]:
        """The text, decoded as it is read; LF, CRLF and CR line ends all read as LF."""
        binary: IO[bytes] = io.BytesIO(self.raw) if self.raw is not None else self.path.open("rb")  # type: ignore[union-attr]
        return io.TextIOWrapper(binary, encoding=encoding, newline=None)

    def all_text(self, encoding: str) -> str:
        return b"".join(self.blocks()).decode(encoding, errors="replace")

    def check_unchanged(self) -> None:
        if self.path is not None:
            stat = self.path.stat()
            if (stat.st_size, stat.st_mtime_ns) != self.stamp:
                raise InputError(f"{quote(self.name)} changed while it was read; load it again.")


def check_table_path(path: str | Path, max_bytes: int | None = None) -> None:
    """Raise the loader's :class:`InputError` for a path :func:`load_strokes` could not read — missing, a folder,
    unreadable, over the size limit — without reading it (the command line checks its inputs before any work)."""
    path = Path(path)
    _stat_table_path(path, path.name, limits.DEFAULT_MAX_BYTES if max_bytes is None else max_bytes)


def _stat_table_path(path: Path, name: str, max_bytes: int) -> os.stat_result:
    shown = _quote_path(path)
    try:
        if path.is_dir():
            raise InputError(f"{shown} is a folder, not a CSV file; give the path of the file.")
        info = path.stat()
        _check_size(info.st_size, max_bytes, name)
        if not os.access(path, os.R_OK):
            raise PermissionError(13, "Permission denied")
        return info
    except FileNotFoundError:
        raise InputError(f"File {shown} does not exist; check the path.") from None
    except OSError as err:
        raise InputError(f"File {shown} cannot be read ({err.strerror or err}).") from err
    except ValueError as err:  # e.g. a NUL character in the path
        raise InputError(f"{shown} is not a usable file path ({err}).") from err


def _source_name(source: Any) -> str:
    if isinstance(source, (bytes, bytearray, memoryview)):
        return "upload"
    return str(getattr(source, "name", None) or "upload")


def _read_stream(source: Any, name: str | None, max_bytes: int) -> bytes:
    if isinstance(source, (bytes, bytearray, memoryview)):
        data = bytes(source)
        _check_size(len(data), max_bytes, name or "upload")
        return data
    name = name or _source_name(source)
    size = getattr(source, "size", None)  # an upload (e.g. Streamlit's UploadedFile) knows its size
    if isinstance(size, int):
        _check_size(size, max_bytes, name)
    # Read one byte past the limit: enough to know the file is too big without reading all of it.
    data = source.read(max_bytes + 1)
    if isinstance(data, str):
        data = data.encode("utf-8")
    if not isinstance(data, bytes):
        raise InputError(f"{quote(name)} could not be read as a file (got {type(data).__name__}).")
    _check_size(len(data), max_bytes, name, known=False)
    return data


def _check_size(size: int, max_bytes: int, name: str, known: bool = True) -> None:
    if size > max_bytes:
        size_text = f"{_size_text(size)}, over" if known else "over"
        raise InputError(
            f"{quote(name)} is {size_text} the {_size_text(max_bytes)} limit; split it into smaller files (for "
            "example one per session)."
        )


def _quote_path(path: Path) -> str:
    # Keep the end of a long path (the file name), not the start that quote() would keep.
    text = str(path)
    return repr(text) if len(text) <= 60 else repr("…" + text[-59:])


def _size_text(size: int) -> str:
    return f"{size / 2**20:.1f} MiB" if size >= 2**20 else f"{size} bytes"


# Bytes Windows-1252 leaves undefined: a file holding one was not written in it.
_CP1252_UNDEFINED = (b"\x81", b"\x8d", b"\x8f", b"\x90", b"\x9d")


def _inspect(source: _Input) -> tuple[str, str, list[str]]:
    """Check, a block at a time, that the bytes are text at all — not empty, not a known binary format, UTF-8 (or
    UTF-16, with or without a BOM), not a web page or a JSON document — and return their encoding, SHA-256 and
    warnings.

    Text that is not UTF-8 is read as Windows-1252 (what Excel's plain "CSV" writes on a Western-European Windows,
    so the usual file with an accented name in it) with a warning, if every byte is defined there and nothing
    before the first bad byte was UTF-8 beyond ASCII: a file that mixes the two, or holds bytes Windows-1252 does
    not define, is still refused, since reading it either way would garble names."""
    where = quote(source.name)
    digest = hashlib.sha256()
    size = 0
    blank = True
    utf16 = False
    utf16_codec: str | None = None
    head = ""
    utf16_decoder: Any = None
    pending = b""  # UTF-8 bytes of a character cut by the end of a block (never a line end)
    newlines = 0  # line ends before the current block
    nul_line = 0
    utf8_error: str | None = None
    utf8_beyond_ascii = False  # valid UTF-8 multi-byte characters before the first bad byte
    cp1252_possible = True
    for block in source.blocks():
        digest.update(block)
        if size == 0:
            for magic, kind in _MAGIC.items():
                if block.startswith(magic):
                    raise InputError(f"{where} is {kind}, not CSV text; export the table as a .csv file.")
            utf16_codec = "utf-16" if block.startswith((b"\xff\xfe", b"\xfe\xff")) else _utf16_without_bom(block)
            utf16 = utf16_codec is not None
            utf16_decoder = codecs.getincrementaldecoder(utf16_codec)() if utf16_codec else None
        size += len(block)
        blank = blank and block.isspace()
        if utf16:
            try:
                text = utf16_decoder.decode(block)
            except UnicodeDecodeError:
                raise InputError(f"{where} claims UTF-16 but cannot be decoded; save it as CSV UTF-8.") from None
            if "\x00" in text and not nul_line:
                nul_line = -1
            head = head or text[:1024]
            continue
        if cp1252_possible and any(byte in block for byte in _CP1252_UNDEFINED):
            cp1252_possible = False
        if not nul_line and (nul := block.find(b"\x00")) >= 0:
            nul_line = newlines + block.count(b"\n", 0, nul) + 1
        if utf8_error is None:
            data = pending + block
            try:
                decoded, consumed = codecs.utf_8_decode(data, "strict", False)
            except UnicodeDecodeError as err:
                utf8_beyond_ascii = utf8_beyond_ascii or not data[: err.start].isascii()
                line = newlines + data.count(b"\n", 0, err.start) + 1
                utf8_error = (
                    f"{where} is not UTF-8 text (byte 0x{data[err.start]:02X} on line {line}); save it as "
                    "'CSV UTF-8' and load it again."
                )
            else:
                head = head or decoded[:1024].lstrip("\ufeff")
                pending = data[consumed:]
                utf8_beyond_ascii = utf8_beyond_ascii or not data[:consumed].isascii()
        newlines += block.count(b"\n")
    if utf16:
        try:
            utf16_decoder.decode(b"", True)
        except UnicodeDecodeError:
            raise InputError(f"{where} claims UTF-16 but cannot be decoded; save it as CSV UTF-8.") from None
    elif pending and utf8_error is None:
        try:
            codecs.utf_8_decode(pending, "strict", True)
        except UnicodeDecodeError as err:
            utf8_error = (
                f"{where} is not UTF-8 text (byte 0x{pending[err.start]:02X} on line {newlines + 1}); "
                "save it as 'CSV UTF-8' and load it again."
            )
    if size == 0 or blank:
        raise InputError(f"{where} is empty; upload a CSV file with a header row and one row per stroke.")
    if nul_line:
        if nul_line < 0:
            raise InputError(f"{where} contains binary data (NUL characters), not CSV text; export it as a .csv file.")
        raise InputError(
            f"{where} contains binary data (a NUL byte on line {nul_line}), not CSV text; export it as a .csv file."
        )
    warnings: list[str] = []
    if utf8_error is not None:
        if not cp1252_possible or utf8_beyond_ascii:
            raise InputError(utf8_error)
        encoding = "cp1252"
        head = next(iter(source.blocks()), b"")[:4096].decode(encoding, errors="replace")[:1024]
        warnings.append(
            f"{where} is not UTF-8 text; it was read as Windows-1252 (Excel's plain 'CSV' on Windows). If names "
            "with accents look wrong, save it as 'CSV UTF-8' and load it again."
        )
    else:
        encoding = utf16_codec if utf16_codec else "utf-8-sig"
    document = _document_kind(head, lambda: source.all_text(encoding), size)
    if document:
        raise InputError(f"{where} is {document}, not CSV text; export the table as a .csv file.")
    return encoding, digest.hexdigest(), warnings


def _utf16_without_bom(block: bytes) -> str | None:
    """``utf-16-le`` or ``utf-16-be`` when ``block`` (a file's first) opens as UTF-16 text without a byte-order mark,
    as some Windows tools write it: its first 32 characters (or all, if fewer) are ASCII, not NUL, each with a NUL
    byte on the same side. A binary file's NULs do not fall every other byte with text between them."""
    head = block[: min(64, len(block) // 2 * 2)]
    if len(head) < 8:
        return None
    even, odd = head[0::2], head[1::2]
    for text, zeros, codec in ((even, odd, "utf-16-le"), (odd, even, "utf-16-be")):
        if not zeros.strip(b"\x00") and all(0 < byte < 0x80 for byte in text):
            return codec
    return None


def _document_kind(head: str, text: Any, size: int) -> str | None:
    """Name text formats people upload by mistake (a web page, a JSON export); None for anything else.

    ``head`` is the start of the text; ``text()`` returns all of it, asked for only when the start looks like JSON
    and the file is small enough to parse as a whole (a bigger one is judged by its start).
    """
    start = head.lstrip()
    if start[:16].lower().startswith(_MARKUP_PREFIXES):
        return "an HTML/XML document"
    if start.startswith(("{", "[")):
        if size > _JSON_SNIFF_BYTES:
            return "a JSON document" if _JSON_START.match(start) else None
        try:
            document = json.loads(text())
        except (ValueError, RecursionError):
            return None
        if isinstance(document, (dict, list)):
            return "a JSON document"
    return None


def _lines(stream: IO[str], on_block: Callable[[int], None] | None = None) -> Iterator[str]:
    """The lines of a text stream (each ending in "\\n", the last one maybe not), split a block at a time;
    ``on_block(characters)`` hears each block as it is read."""

    def blocks() -> Iterator[list[str]]:
        rest = ""
        while block := stream.read(_BLOCK):
            if on_block is not None:
                on_block(len(block))
            parts = (rest + block).split("\n")
            rest = parts.pop()
            yield [part + "\n" for part in parts]
        if rest:
            yield [rest]

    return itertools.chain.from_iterable(blocks())
