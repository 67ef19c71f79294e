"""The loader's entry points: :func:`load_strokes` (a file, bytes or an upload), :func:`validate_frame` (a
DataFrame, by the same rules and wording), and the whole-text helpers :mod:`nnfb.trajectory.log` reads raw
simulator logs with."""

from __future__ import annotations

import io
from collections.abc import Callable, Sequence
from pathlib import Path

import numpy as np
import pandas as pd

from nnfb import limits
from nnfb.data.builder import _TableBuilder
from nnfb.data.cells import _column_numbers, _NumberProblems
from nnfb.data.parse import _csv_chunks, canonical_column
from nnfb.data.source import Source, _Input, _inspect, _lines
from nnfb.data.table import LABEL_COLUMN, StrokeTable
from nnfb.errors import InputError
from nnfb.schema import Schema, find_schema_file
from nnfb.text import quote


def load_strokes(
    source: Source,
    *,
    name: str | None = None,
    schema: Schema | str | Path | None = None,
    features: Sequence[str] | None = None,
    require_labels: bool = False,
    max_bytes: int | None = None,
    progress: Callable[[int, int], None] | None = None,
) -> StrokeTable:
    """Read and validate a stroke table.

    ``source`` is a path, the file's bytes, or an open (binary or text) file such as an upload. ``features``
    (e.g. a model's feature names) or ``schema`` fix which columns are features; otherwise every non-id, non-label
    column is. With a path and no schema, a schema file next to the CSV is used if present. Commas, semicolons
    (with decimal commas), tabs and ``|`` are recognised as delimiters; UTF-8 (with or without BOM) and UTF-16
    with BOM as encodings; LF, CRLF and CR line ends. A file over ``max_bytes`` (default
    :data:`~nnfb.limits.DEFAULT_MAX_BYTES`, read at call time) is refused before it is read, and one with more than
    :data:`~nnfb.limits.MAX_COLUMNS` columns as soon as its header is.

    Raises :class:`InputError` — and nothing else — for anything unusable, with the column and the line of the
    file. Values outside the schema's bounds are kept and reported in ``StrokeTable.warnings``, and so are strokes
    with equal feature values but opposite labels.

    ``progress(done, total)`` hears the reading: characters read so far (bytes, in ASCII text) of the file's
    ``total`` bytes, then ``(total, total)`` once the table is built; it changes nothing that is read.
    """
    source_ = _Input.of(source, name, limits.DEFAULT_MAX_BYTES if max_bytes is None else max_bytes)
    name = source_.name
    if schema is None and isinstance(source, (str, Path)):
        schema = find_schema_file(source)
    if isinstance(schema, (str, Path)):
        schema = Schema.load(schema)
    encoding, content_hash, encoding_warnings = _inspect(source_)
    heard = None
    if progress is not None:  # (characters read so far, the file's size): characters are bytes in ASCII text
        read = 0

        def heard(characters: int) -> None:
            nonlocal read
            read += characters
            progress(min(read, source_.size), source_.size)

    with source_.text(encoding) as stream:
        header, delimiter, chunks = _csv_chunks(_lines(stream, heard), name)
        builder = _TableBuilder(
            header,
            name=name,
            schema=schema,
            features=features,
            decimal_commas=delimiter == ";",
            capacity=source_.size // len(header) + 1,
        )
        builder.warnings.extend(encoding_warnings)
        try:
            for rows, lines in chunks:
                builder.add_rows(rows, lines)
                del rows, lines  # one chunk's text at a time
        except UnicodeDecodeError:  # checked in the first pass: the file changed since
            raise InputError(f"{quote(name)} changed while it was read; load it again.") from None
    source_.check_unchanged()
    table = builder.finish(require_labels=require_labels, content_hash=content_hash)
    if progress is not None:
        progress(source_.size, source_.size)
    return table


def validate_frame(
    frame: pd.DataFrame,
    *,
    name: str = "table",
    schema: Schema | None = None,
    features: Sequence[str] | None = None,
    require_labels: bool = False,
    content_hash: str = "",
    line_numbers: Sequence[int] | None = None,
) -> StrokeTable:
    """Validate an all-text (or already typed) DataFrame into a :class:`StrokeTable`, by the rules and with the
    wording of :func:`load_strokes`.

    ``line_numbers`` gives the file line of each row for messages; by default row ``i`` is line ``i + 2`` (the
    header is line 1), as it would be if the frame were written to CSV.
    """
    builder = _TableBuilder(list(frame.columns), name=name, schema=schema, features=features, capacity=len(frame))
    if len(frame) == 0:
        raise InputError(f"{builder.where} has a header but no strokes; add at least one data row.")
    lines = np.arange(2, len(frame) + 2) if line_numbers is None else np.asarray(line_numbers, dtype=np.int64)
    if lines.shape != (len(frame),):
        raise InputError(f"line_numbers has {lines.size} entries for {len(frame)} rows; give one per row.")
    builder.add_frame(frame, lines)
    return builder.finish(require_labels=require_labels, content_hash=content_hash)


# -- the whole-text helpers nnfb.trajectory.log reads raw simulator logs with (same rules and wording) --------------


def read_bytes(source: Source, name: str | None, max_bytes: int) -> tuple[bytes, str]:
    """All the bytes of ``source`` (within ``max_bytes``) and its name, with the loader's messages."""
    source_ = _Input.of(source, name, max_bytes)
    if source_.raw is not None:
        return source_.raw, source_.name
    return b"".join(source_.blocks()), source_.name


def decode_text(raw: bytes, name: str) -> str:
    """The text of ``raw``, after the loader's checks (empty, binary formats, encodings, web pages, JSON)."""
    encoding, _, _ = _inspect(_Input(name, len(raw), raw=raw))
    return raw.decode(encoding)


def parse_csv(text: str, name: str) -> tuple[pd.DataFrame, list[int]]:
    """CSV text as an all-text frame and the file line of each row, with the loader's header and row checks. In a
    semicolon-separated file a column holding a decimal-comma number ("0,22") is read with decimal points."""
    header, delimiter, chunks = _csv_chunks(_lines(io.StringIO(text, newline=None)), name)
    rows: list[list[str]] = []
    lines: list[int] = []
    for chunk, chunk_lines in chunks:
        rows.extend(chunk)
        lines.extend(chunk_lines)
    frame = pd.DataFrame(rows, columns=header, dtype=object)
    if delimiter == ";":
        for column in frame.columns:
            if canonical_column(column) not in {"participant", "session", "stroke", LABEL_COLUMN}:
                text_column = frame[column].astype(str).str.strip()
                if text_column.str.fullmatch(r"-?\d+,\d+").any():
                    frame[column] = text_column.str.replace(",", ".", regex=False)
    return frame, lines


def numeric_column(column: pd.Series, name: str, where: str, lines: np.ndarray) -> pd.Series:
    """``column`` as float64 numbers, or the loader's message for its first problem (text, empty, too large)."""
    problems = _NumberProblems()
    values = _column_numbers(column, None, np.asarray(lines), problems)
    problems.check(name, where)
    return pd.Series(values, index=column.index, name=name)
