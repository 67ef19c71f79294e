"""CSV text into a checked header and chunks of rows: the delimiter (commas, semicolons, tabs, ``|``), the header's
names (empty, repeated, a one-column header that hides another delimiter, the column limit), and rows with the
file line each starts on, a bounded number of cells at a time."""

from __future__ import annotations

import csv
import itertools
import re
from collections.abc import Iterable, Iterator, Sequence
from typing import Any

from nnfb.data.table import ID_COLUMNS, LABEL_COLUMN
from nnfb.errors import InputError
from nnfb.limits import MAX_COLUMNS
from nnfb.text import quote

_DELIMITERS = ",;\t|"
# Excel's delimiter hint, a first line such as "sep=;" (files written for Excel carry it; Excel hides it).
_EXCEL_SEP = re.compile(r'"?sep=(.)"?', re.IGNORECASE)
# Characters common inside column names; any other punctuation in a one-column header suggests a delimiter we
# do not read (e.g. "a:b:c").
_NAME_CHARACTERS = set("_-.()[]%/'\"")
# Rows are parsed and converted this many cells at a time: the text of one chunk is all the loader holds at once.
_CHUNK_CELLS = 1 << 17


def read_header(line: str, name: str) -> tuple[list[str], str]:
    """The column names of a CSV header line and its delimiter, checked as :func:`load_strokes` checks a file's
    header (delimiter, empty or repeated names, a one-column header that hides another delimiter, the column
    limit). Used by the stream, which reads its header alone: an Excel hint line ("sep=;") there is refused, as
    the header it stands in for."""
    if _EXCEL_SEP.fullmatch(line.strip(" \r\n")):
        raise InputError(
            f"{quote(name)}: the header line is Excel's delimiter hint ({line.strip()}), not the column names; send "
            "the header first (the delimiter is read from it)."
        )
    # The stream checks each line's fields itself: a trailing unnamed column is refused there, as before.
    header, delimiter, _ = _csv_chunks(iter([line]), name, trailing_ok=False)
    return header, delimiter


def _csv_chunks(
    stream: Iterable[str], name: str, *, trailing_ok: bool = True
) -> tuple[list[str], str, Iterator[tuple[list[list[str]], list[int]]]]:
    """The header of CSV text (checked), its delimiter, and its data rows in chunks, each chunk a list of rows and
    the file line where each row starts. Blank rows (and rows of empty fields such as ",,,") are skipped; a row
    with another number of fields than the header, or text that is not CSV, raises as soon as it is read. With
    ``trailing_ok``, a header whose last column alone has no name (a delimiter at the end of every line) is read
    without it."""
    where = quote(name)
    lines = iter(stream)
    leading: list[str] = []
    for line in lines:  # the delimiter is guessed from the first line that is not blank
        leading.append(line)
        if line.strip():
            break
    delimiter = _excel_delimiter(leading, where)
    if delimiter is None:
        delimiter = _guess_delimiter(leading[-1] if leading else "")
    reader = csv.reader(itertools.chain(leading, lines), delimiter=delimiter)
    header: list[str] | None = None
    header_line = 0
    previous = 0
    try:
        for row in reader:
            if "".join(row).strip():
                header, header_line = row, previous + 1
                break
            previous = reader.line_num
    except csv.Error as err:
        raise InputError(
            f"{where} is not valid CSV on line {reader.line_num} ({err}); check quotes and delimiters."
        ) from None
    if header is None:
        raise InputError(f"{where} has no header row and no data; upload a CSV with a header and strokes.")
    if len(header) > MAX_COLUMNS:
        raise InputError(
            f"{where} has {len(header):,} columns, more than the {MAX_COLUMNS:,} nnfb reads; keep the feature, id "
            "and label columns (split a wider table into several files)."
        )
    header = [cell.strip() for cell in header]
    # A delimiter at the end of every line ("a,b,c,", as some loggers write): the last column has no name, and
    # rows hold nothing under it (checked as they are read).
    trailing = trailing_ok and len(header) > 1 and not header[-1] and all(header[:-1])
    if trailing:
        header = header[:-1]
    if len(header) == 1:
        suspect = _suspect_delimiter(header[0])
        if suspect is not None:
            raise InputError(
                f"{where}: the header is a single column {quote(header[0])}; the file seems to be separated by "
                f"{quote(suspect)}, which is not read. Separate columns with commas (semicolons, tabs and '|' "
                "also work)."
            )
    if any(not h for h in header):
        position = header.index("") + 1
        raise InputError(
            f"{where}: column {position} of the header (line {header_line}) has no name; name every column."
        )
    check_unique_columns(header, [canonical_column(h) for h in header], where)
    return header, delimiter, _data_chunks(reader, len(header), reader.line_num, where, header_line if trailing else 0)


def _data_chunks(
    reader: Any, n_columns: int, previous: int, where: str, trailing_after: int = 0
) -> Iterator[tuple[list[list[str]], list[int]]]:
    """The rows in chunks (see :func:`_csv_chunks`); ``trailing_after``, the header's line when its last column
    had no name and was dropped: a row's one extra field must then be empty, and is dropped too."""
    rows: list[list[str]] = []
    lines: list[int] = []
    per_chunk = max(1, _CHUNK_CELLS // max(1, n_columns))
    first = True
    try:
        for row in reader:
            # Skip blank lines and lines of empty fields (",,,"); the first cell alone decides most rows.
            if (row and row[0].strip()) or "".join(row).strip():
                if len(row) != n_columns:
                    if trailing_after and len(row) == n_columns + 1:
                        row = _without_trailing(row, previous + 1, trailing_after, where)
                    else:
                        _raise_ragged(row, previous + 1, n_columns + (1 if trailing_after else 0), where)
                rows.append(row)
                lines.append(previous + 1)
                # The first row comes alone: a problem the header's columns already decide (a missing feature) is
                # raised before the rest of the file is read, whatever the chunk size.
                if len(rows) >= per_chunk or first:
                    yield rows, lines
                    rows, lines, first = [], [], False
            previous = reader.line_num
    except csv.Error as err:
        raise InputError(
            f"{where} is not valid CSV on line {reader.line_num} ({err}); check quotes and delimiters."
        ) from None
    if rows:
        yield rows, lines


def _without_trailing(row: list[str], line_no: int, header_line: int, where: str) -> list[str]:
    if row[-1].strip():
        raise InputError(
            f"{where}: column {len(row)} of the header (line {header_line}) has no name; name every column (line "
            f"{line_no} has {quote(row[-1].strip())} in it)."
        )
    return row[:-1]


def _raise_ragged(row: list[str], line_no: int, n_columns: int, where: str) -> None:
    if any("\n" in cell for cell in row):
        raise InputError(
            f"{where}: a quoted field opened on line {line_no} runs over several lines and leaves "
            f'{len(row)} fields where the header has {n_columns}; close the quote (") on that line.'
        )
    raise InputError(
        f"{where}: line {line_no} has {len(row)} fields but the header has {n_columns}; "
        "fix that line (a stray delimiter or a missing value?)."
    )


def check_unique_columns(shown: list[str], canonical: list[str], where: str) -> None:
    seen: dict[str, int] = {}
    for i, column in enumerate(canonical):
        if column in seen:
            raise InputError(
                f"{where}: column name {quote(shown[i])} appears twice (columns {seen[column] + 1} and "
                f"{i + 1}); give every column a unique name."
            )
        seen[column] = i


def _excel_delimiter(leading: list[str], where: str) -> str | None:
    """The delimiter an Excel hint line ("sep=;") as the first non-blank line of ``leading`` declares, if there is
    one; the line is then read as blank, so that the header is the next line and line numbers stay the file's."""
    match = _EXCEL_SEP.fullmatch(leading[-1].strip(" \r\n")) if leading else None
    if match is None:
        return None
    delimiter = match.group(1)
    if delimiter not in _DELIMITERS:
        raise InputError(
            f"{where}: line {len(leading)} ({leading[-1].strip()}) declares {quote(delimiter)} as the delimiter, "
            "which is not read. Separate columns with commas (semicolons, tabs and '|' also work)."
        )
    leading[-1] = "\n"
    return delimiter


def _guess_delimiter(header_line: str) -> str:
    counts = {d: header_line.count(d) for d in _DELIMITERS}
    best = max(counts, key=lambda d: counts[d])
    return best if counts[best] > 0 else ","


def _suspect_delimiter(header: str) -> str | None:
    """The punctuation that most likely separates a one-column header we could not split, if any."""
    counts: dict[str, int] = {}
    for char in header:
        if not char.isalnum() and char not in _NAME_CHARACTERS and not char.isspace():
            counts[char] = counts.get(char, 0) + 1
    if counts:
        return max(counts, key=lambda c: counts[c])
    words = header.split()
    return " " if len(words) > 2 else None


def decimal_comma_text(cells: Sequence[str]) -> list[str]:
    """Numeric cells of a semicolon-separated file with their decimal commas read as points ("0,22" -> "0.22"),
    as the loader reads them (the stream uses it on each line)."""
    return [cell.replace(",", ".") for cell in cells]


def canonical_column(name: object) -> str:
    text = str(name).strip()
    lowered = text.lower()
    return lowered if lowered in ID_COLUMNS or lowered == LABEL_COLUMN else text
