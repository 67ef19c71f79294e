"""Loading and validating stroke tables: the one boundary where user files enter the library.

A stroke table is CSV text, one row per stroke. Columns:

* optional id columns ``participant``, ``session``, ``stroke``, ``time`` (any case);
* ``label`` (``expert``/``novice`` in any case, or ``1``/``0``) — required for training, optional for a session;
* every other column is a numeric feature.

Everything that can be wrong with such a file raises :class:`~nnfb.errors.InputError` with one line saying what,
where (column, line of the file) and how to fix it. Nothing here executes or unpickles anything it reads.

Limits (so that an upload cannot tie up the machine): at most :data:`~nnfb.limits.MAX_COLUMNS` columns (refused
from the header, before any row is read); every number within ±:data:`~nnfb.limits.MAX_VALUE` (the 32-bit float
range the networks compute in); a file of at most ``max_bytes``. Loading takes time linear in the file's size and
memory within a small multiple of it: the text is decoded and parsed as a stream, a chunk of rows at a time, and
each chunk's numbers are stored as float64 arrays at once (no text frame of the whole file is ever built).
"""

from __future__ import annotations

import codecs
import csv
import hashlib
import io
import itertools
import json
import os
import re
import stat
from collections.abc import Iterable, Iterator, Sequence
from dataclasses import dataclass, field
from functools import cached_property
from pathlib import Path
from typing import IO, Any

import numpy as np
import pandas as pd

from nnfb.errors import InputError
from nnfb.limits import MAX_COLUMNS, MAX_VALUE
from nnfb.schema import Schema, find_schema_file
from nnfb.text import quote

ID_COLUMNS = ("participant", "session", "stroke", "time")
LABEL_COLUMN = "label"
EXPERT, NOVICE = 1, 0
_LABEL_NAMES = {EXPERT: "expert", NOVICE: "novice"}  # as the frame stores them; codes are 0 and 1
LABEL_SPELLINGS = {"expert": EXPERT, "novice": NOVICE, "1": EXPERT, "0": NOVICE, "1.0": EXPERT, "0.0": NOVICE}
DEFAULT_MAX_BYTES = 200 * 1024 * 1024
MIN_STROKES_PER_CLASS = 10
_DELIMITERS = ",;\t|"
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
# Characters common inside column names; any other punctuation in a one-column header suggests a delimiter we
# do not read (e.g. "a:b:c").
_NAME_CHARACTERS = set("_-.()[]%/'\"")
_MISSING_TEXT = ("", "nan", "na", "n/a", "null", "none")
# Rows are parsed and converted this many cells at a time: the text of one chunk is all the loader holds at once.
_CHUNK_CELLS = 1 << 17
_BLOCK = 1 << 20  # bytes (or characters) read at a time
_GOLDEN = np.uint64(0x9E3779B97F4A7C15)
# A file that starts like JSON is parsed as JSON to say so when it is at most this big; beyond, its start decides.
_JSON_SNIFF_BYTES = 8 * 2**20
_JSON_START = re.compile(r'(\[\s*[\[{"\d-]|\{\s*")')

Source = str | Path | bytes | IO[bytes] | IO[str]


@dataclass(frozen=True, eq=False)
class StrokeTable:
    """A validated stroke table. ``frame`` keeps the id columns and the features in original units."""

    frame: pd.DataFrame
    feature_names: tuple[str, ...]
    labels: np.ndarray | None = None
    name: str = "table"
    content_hash: str = ""
    warnings: tuple[str, ...] = field(default_factory=tuple)
    schema: Schema | None = None

    @cached_property
    def X(self) -> np.ndarray:
        """Feature values, shape (n_strokes, n_features), float64, original units (read-only, computed once)."""
        values = self.frame.loc[:, list(self.feature_names)].to_numpy(dtype=np.float64, copy=True)
        values.flags.writeable = False  # shared by every caller: a stray in-place edit must fail loudly
        return values

    @cached_property
    def fingerprint(self) -> str:
        """The one content hash of a table: its columns, values and labels, whatever file they came from.

        ``content_hash`` identifies the source bytes; this identifies the strokes, so the same strokes saved with
        other line endings or quoting get the same fingerprint, and subsets of one file get different ones.
        """
        digest = hashlib.sha256(json.dumps([list(map(str, self.frame.columns)), list(self.feature_names)]).encode())
        digest.update(pd.util.hash_pandas_object(self.frame, index=False).to_numpy().tobytes())
        if self.labels is not None:
            digest.update(np.ascontiguousarray(self.labels, dtype=np.int64).tobytes())
        return digest.hexdigest()

    @property
    def has_labels(self) -> bool:
        return self.labels is not None

    @property
    def id_columns(self) -> tuple[str, ...]:
        return tuple(c for c in ID_COLUMNS if c in self.frame.columns)

    def __len__(self) -> int:
        return len(self.frame)

    def stroke_ids(self) -> list[str]:
        """A readable id per stroke: the ``stroke`` column if present, else the 1-based row number."""
        if "stroke" in self.frame.columns:
            return [str(v) for v in self.frame["stroke"].tolist()]
        return [str(i + 1) for i in range(len(self.frame))]

    def column_or_none(self, name: str) -> list[str | None]:
        if name in self.frame.columns:
            return [None if pd.isna(v) else str(v) for v in self.frame[name].tolist()]
        return [None] * len(self.frame)

    def subset(self, rows: np.ndarray | Sequence[int], name: str | None = None) -> StrokeTable:
        """The same table restricted to ``rows`` (positions), e.g. one participant's strokes."""
        rows = np.asarray(rows, dtype=np.int64)
        # A subset is different data: give it its own hash, so caches and model ids never confuse the two.
        digest = hashlib.sha256(self.content_hash.encode() + rows.tobytes()).hexdigest()
        return StrokeTable(
            frame=self.frame.iloc[rows].reset_index(drop=True),
            feature_names=self.feature_names,
            labels=None if self.labels is None else self.labels[rows],
            name=name or self.name,
            content_hash=digest,
            warnings=self.warnings,
            schema=self.schema,
        )


def load_strokes(
    source: Source,
    *,
    name: str | None = None,
    schema: Schema | str | Path | None = None,
    features: Sequence[str] | None = None,
    require_labels: bool = False,
    max_bytes: int | None = None,
) -> StrokeTable:
    """Read and validate a stroke table.

    ``source`` is a path, the file's bytes, or an open (binary or text) file such as an upload. ``features``
    (e.g. a model's feature names) or ``schema`` fix which columns are features; otherwise every non-id, non-label
    column is. With a path and no schema, a schema file next to the CSV is used if present. Commas, semicolons
    (with decimal commas), tabs and ``|`` are recognised as delimiters; UTF-8 (with or without BOM) and UTF-16
    with BOM as encodings; LF, CRLF and CR line ends. A file over ``max_bytes`` (default
    :data:`DEFAULT_MAX_BYTES`, read at call time) is refused before it is read, and one with more than
    :data:`~nnfb.limits.MAX_COLUMNS` columns as soon as its header is.

    Raises :class:`InputError` — and nothing else — for anything unusable, with the column and the line of the
    file. Values outside the schema's bounds are kept and reported in ``StrokeTable.warnings``, and so are strokes
    with equal feature values but opposite labels.
    """
    source_ = _Input.of(source, name, DEFAULT_MAX_BYTES if max_bytes is None else max_bytes)
    name = source_.name
    if schema is None and isinstance(source, (str, Path)):
        schema = find_schema_file(source)
    if isinstance(schema, (str, Path)):
        schema = Schema.load(schema)
    encoding, content_hash = _inspect(source_)
    with source_.text(encoding) as stream:
        header, delimiter, chunks = _csv_chunks(_lines(stream), name)
        builder = _TableBuilder(header, name=name, schema=schema, features=features,
                                decimal_commas=delimiter == ";", capacity=source_.size // len(header) + 1)
        try:
            for rows, lines in chunks:
                builder.add_rows(rows, lines)
                del rows, lines  # one chunk's text at a time
        except UnicodeDecodeError:  # checked in the first pass: the file changed since
            raise InputError(f"{quote(name)} changed while it was read; load it again.") from None
    source_.check_unchanged()
    return builder.finish(require_labels=require_labels, content_hash=content_hash)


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


def read_header(line: str, name: str) -> tuple[list[str], str]:
    """The column names of a CSV header line and its delimiter, checked as :func:`load_strokes` checks a file's
    header (delimiter, empty or repeated names, a one-column header that hides another delimiter, the column
    limit). Used by the stream, which reads its header alone."""
    header, delimiter, _ = _csv_chunks(iter([line]), name)
    return header, delimiter


def check_training_table(table: StrokeTable, min_per_class: int = MIN_STROKES_PER_CLASS) -> None:
    """A table a model can learn from: labelled, both classes, enough strokes of each, ranges a float can hold.

    One constant feature is allowed here (:func:`nnfb.bundle.train_bundle` freezes it with a warning); a table
    whose every feature is constant is not.
    """
    where = quote(table.name)
    if table.labels is None:
        raise InputError(f"{where}: column 'label' is missing; training needs expert/novice labels.")
    n_expert = int((table.labels == EXPERT).sum())
    n_novice = int((table.labels == NOVICE).sum())
    if n_expert == 0 or n_novice == 0:
        only = "expert" if n_novice == 0 else "novice"
        raise InputError(
            f"{where}: every stroke is labelled {only}; training needs both expert and novice strokes."
        )
    if min(n_expert, n_novice) < min_per_class:
        raise InputError(
            f"{where}: only {n_expert} expert and {n_novice} novice strokes; training needs at least "
            f"{min_per_class} of each class. Add more labelled strokes."
        )
    X = table.X
    with np.errstate(over="ignore", invalid="ignore"):
        span = X.max(axis=0) - X.min(axis=0)
    for j in np.flatnonzero(~np.isfinite(span)):
        raise InputError(
            f"{where}: column {quote(table.feature_names[j])} ranges from {X[:, j].min():g} to {X[:, j].max():g}, "
            "too wide to scale; check its unit or remove the extreme values."
        )
    if (span <= 0).all():
        raise InputError(f"{where}: every feature is constant; no model can be learned from it.")


@dataclass
class _NumberProblems:
    """What is wrong with one numeric column so far, chunk after chunk: the first of each kind and how many."""

    boolean: bool = False
    text_count: int = 0
    text_line: int = 0
    text_value: str = ""
    missing_count: int = 0
    missing_line: int = 0
    large_count: int = 0
    large_line: int = 0

    def note(self, missing: np.ndarray, large: np.ndarray, lines: np.ndarray) -> None:
        if missing.any():
            if not self.missing_count:
                self.missing_line = int(lines[np.flatnonzero(missing)[0]])
            self.missing_count += int(missing.sum())
        if large.any():
            if not self.large_count:
                self.large_line = int(lines[np.flatnonzero(large)[0]])
            self.large_count += int(large.sum())

    def check(self, name: str, where: str) -> None:
        """Raise the column's first problem, in the order: true/false values, text, missing, too large."""
        if self.boolean:
            raise InputError(f"{where}: column {quote(name)} holds true/false values; it must hold numbers.")
        if self.text_count:
            raise InputError(
                f"{where}: column {quote(name)} has text {quote(self.text_value)} on line {self.text_line} where a "
                f"number is expected ({self.text_count} such cell(s)); fix or remove those rows."
            )
        if self.missing_count:
            raise InputError(
                f"{where}: column {quote(name)} has {self.missing_count} empty or NaN value(s), first on line "
                f"{self.missing_line}; fill them in or remove those rows."
            )
        if self.large_count:
            raise InputError(
                f"{where}: column {quote(name)} has {self.large_count} infinite or too large value(s), first on line "
                f"{self.large_line}; replace them with finite numbers within ±{MAX_VALUE:.2g}."
            )


@dataclass
class _LabelProblems:
    """Unreadable labels so far: the first one, how many, and the five smallest distinct spellings seen."""

    count: int = 0
    line: int = 0
    value: str = ""
    seen: set[str] = field(default_factory=set)

    def check(self, where: str) -> None:
        if not self.count:
            return
        if self.value == "":
            raise InputError(
                f"{where}: column 'label' is empty on line {self.line} ({self.count} unlabelled or "
                "unreadable cell(s)); label every stroke expert or novice (or 1/0), or remove those rows."
            )
        raise InputError(
            f"{where}: column 'label' has unexpected value {quote(self.value)} on line {self.line} "
            f"({self.count} such cell(s); values seen: {[quote(v) for v in sorted(self.seen)]}); use expert/novice "
            "or 1/0."
        )


class _TableBuilder:
    """Builds a :class:`StrokeTable` from a header and chunks of rows: the one place where the loader's rules live.

    The header decides each column's role (feature, id, time, label or ignored) and is checked at once; a problem
    with the chosen features (one missing, a reserved name) is raised with the first row, so that a header-only file
    still says it has no strokes. Each chunk's cells are converted and stored as arrays, and what is wrong with them
    is counted (:class:`_NumberProblems`, :class:`_LabelProblems`); :meth:`finish` raises the first problem in the
    order the columns are checked (features in order, the label, the time), or assembles the table.
    """

    def __init__(
        self,
        columns: Sequence[object],
        *,
        name: str,
        schema: Schema | None,
        features: Sequence[str] | None,
        decimal_commas: bool = False,
        capacity: int = 0,
    ) -> None:
        self.name = name
        self.where = where = quote(name)
        self.schema = schema
        self.decimal_commas = decimal_commas
        if len(columns) > MAX_COLUMNS:
            raise InputError(
                f"{where} has {len(columns):,} columns, more than the {MAX_COLUMNS:,} nnfb reads; keep the feature, "
                "id and label columns (split a wider table into several files)."
            )
        canonical = [_canonical_column(c) for c in columns]
        _check_unique(canonical, canonical, where)
        self.columns = canonical
        self.feature_names: list[str] = []
        self.warnings: list[str] = []
        self.plan_error: InputError | None = None
        try:
            self.feature_names = self._choose_features(features, schema)
        except InputError as err:
            self.plan_error = err
        index = {column: i for i, column in enumerate(canonical)}
        self.feature_at = [index[f] for f in self.feature_names]
        self.id_at = {c: index[c] for c in ID_COLUMNS if c in index and c != "time"}
        self.time_at = index.get("time")
        self.label_at = index.get(LABEL_COLUMN)
        self.numeric_at = self.feature_at + ([self.time_at] if self.time_at is not None else [])
        self.problems = {j: _NumberProblems() for j in self.numeric_at}
        self.label_problems = _LabelProblems()
        self.n_rows = 0
        self._numbers = _Rows(np.float64, len(self.numeric_at), capacity)  # features, then time
        self._labels = _Rows(np.int64, 0, capacity if self.label_at is not None else 0)
        self._ids: dict[str, list[pd.Series]] = {c: [] for c in self.id_at}
        self._lines = _Rows(np.int64, 0, capacity)

    def _choose_features(self, features: Sequence[str] | None, schema: Schema | None) -> list[str]:
        where = self.where
        candidates = [c for c in self.columns if c not in ID_COLUMNS and c != LABEL_COLUMN]
        wanted = list(features) if features is not None else (list(schema.names) if schema else None)
        if wanted is None:
            chosen = candidates
        else:
            wanted = [_canonical_column(f) for f in wanted]
            reserved = [f for f in wanted if f in ID_COLUMNS or f == LABEL_COLUMN]
            if reserved:
                raise InputError(
                    f"{where}: {quote(reserved[0])} is an id or label column and cannot be a feature; give the model "
                    "features other than participant, session, stroke, time and label."
                )
            wanted_set = set(wanted)
            if len(wanted_set) != len(wanted):
                seen: set[str] = set()
                twice = next(f for f in wanted if f in seen or seen.add(f))  # type: ignore[func-returns-value]
                raise InputError(f"{where}: feature {quote(twice)} is listed twice; list each feature once.")
            present = set(self.columns)
            missing = [f for f in wanted if f not in present]
            if missing:
                raise InputError(
                    f"{where}: column {quote(missing[0])} is missing"
                    + (f" (and {len(missing) - 1} more)" if len(missing) > 1 else "")
                    + f"; expected feature columns: {wanted}. Rename or add the column."
                )
            extra = [c for c in candidates if c not in wanted_set]
            if extra:  # a wide file's list is cut: the warning stays one readable line
                more = f" and {len(extra) - 10:,} more" if len(extra) > 10 else ""
                self.warnings.append(f"Ignored column(s) {extra[:10]}{more}: they are not features of this model.")
            chosen = wanted
        if not chosen:
            raise InputError(
                f"{where} has no feature columns (only {self.columns}); add numeric columns such as "
                "stroke_length or drill_force."
            )
        return chosen

    # -- chunks ---------------------------------------------------------------------------------------------------

    def add_rows(self, rows: list[list[str]], lines: Sequence[int]) -> None:
        """A chunk of CSV rows (lists of cell text, one per column) and the file line each starts on."""
        if self.plan_error is not None:
            raise self.plan_error
        block = np.empty((len(rows), len(self.columns)), dtype=object)
        block[:] = rows
        line_array = np.asarray(lines, dtype=np.int64)
        cells = block[:, self.numeric_at]
        shown = None
        if self.decimal_commas:  # "0,22" in a semicolon-separated file is 0.22
            shown = cells
            cells = np.array(decimal_comma_text(cells.ravel().tolist()), dtype=object).reshape(shown.shape)
        self._numbers.extend(self._convert_block(cells, shown, line_array))
        # Labels and ids repeat: each distinct cell is read once (factorize), then spread back to the rows.
        if self.label_at is not None:
            codes, distinct = pd.factorize(block[:, self.label_at])
            shown = pd.Series(distinct, dtype=object).str.strip()
            self._labels.extend(self._label_codes(shown, line_array, codes))
        for column, j in self.id_at.items():
            codes, distinct = pd.factorize(block[:, j])
            text = pd.Series(distinct, dtype=object).astype(str).str.strip()
            self._ids[column].append(pd.Series(text.array.take(codes)))
        self._lines.extend(line_array)
        self.n_rows += len(rows)

    def add_frame(self, frame: pd.DataFrame, lines: np.ndarray) -> None:
        """All rows of a DataFrame (any dtypes) as one chunk."""
        if self.plan_error is not None:
            raise self.plan_error
        numbers = np.empty((len(frame), len(self.numeric_at)), dtype=np.float64)
        for k, j in enumerate(self.numeric_at):
            numbers[:, k] = _column_numbers(frame.iloc[:, j], None, lines, self.problems[j])
        self._numbers.extend(numbers)
        if self.label_at is not None:
            column = frame.iloc[:, self.label_at]
            shown = column.map(lambda v: "" if v is None or (isinstance(v, float) and np.isnan(v)) else str(v).strip())
            self._labels.extend(self._label_codes(shown, lines))
        for name, j in self.id_at.items():
            self._ids[name].append(frame.iloc[:, j].astype(str).str.strip().reset_index(drop=True))
        self._lines.extend(lines)
        self.n_rows += len(frame)

    def _convert_block(self, cells: np.ndarray, shown: np.ndarray | None, lines: np.ndarray) -> np.ndarray:
        """The chunk's numeric cells as float64, in one conversion when every cell is a number (the common case,
        also for a wide header), else column by column to find and count what is wrong."""
        if cells.shape[1] == 0:
            return np.empty(cells.shape, dtype=np.float64)
        values = _all_numbers(cells.ravel())
        if values is None:
            out = np.empty(cells.shape, dtype=np.float64)
            for k, j in enumerate(self.numeric_at):
                out[:, k] = _column_numbers(cells[:, k], None if shown is None else shown[:, k], lines,
                                            self.problems[j])
            return out
        array = _as_floats(values).reshape(cells.shape)
        missing = np.isnan(array)
        large = ~(np.abs(array) <= MAX_VALUE) & ~missing
        if missing.any() or large.any():
            for k, j in enumerate(self.numeric_at):
                self.problems[j].note(missing[:, k], large[:, k], lines)
        return array

    def _label_codes(self, shown: pd.Series, lines: np.ndarray, codes: np.ndarray | None = None) -> np.ndarray:
        """Label codes of a chunk; ``shown`` holds the stripped cells, or with ``codes`` the distinct ones."""
        mapped = shown.str.lower().map(LABEL_SPELLINGS)
        bad_shown = mapped.isna().to_numpy()
        values = mapped.fillna(-1).to_numpy().astype(np.int64)
        if codes is not None:
            values, bad = values[codes], bad_shown[codes]
        else:
            bad = bad_shown
        if bad.any():
            problems = self.label_problems
            if not problems.count:
                first = int(np.flatnonzero(bad)[0])
                problems.line = int(lines[first])
                problems.value = str(shown.iloc[first if codes is None else codes[first]])
            problems.count += int(bad.sum())
            problems.seen = set(sorted(problems.seen | set(shown[bad_shown]))[:5])
        return values

    # -- the table --------------------------------------------------------------------------------------------

    def finish(self, *, require_labels: bool, content_hash: str) -> StrokeTable:
        where = self.where
        if self.n_rows == 0:
            raise InputError(f"{where} has a header but no strokes; add at least one data row.")
        if self.plan_error is not None:
            raise self.plan_error
        for j, feature in zip(self.feature_at, self.feature_names, strict=True):
            self.problems[j].check(feature, where)
        labels = None
        if self.label_at is not None:
            self.label_problems.check(where)
            labels = self._labels.array()
        elif require_labels:
            raise InputError(
                f"{where}: column 'label' is missing; a training table needs a label column with expert/novice "
                "(or 1/0) per stroke."
            )
        if self.time_at is not None:
            self.problems[self.time_at].check("time", where)
        numbers = self._numbers.array()
        lines = self._lines.array()
        m = len(self.feature_names)
        frame = pd.DataFrame(numbers[:, :m] if numbers.shape[1] > m else numbers, columns=self.feature_names,
                             copy=False)
        front: list[tuple[str, Any]] = [(c, pd.concat(self._ids[c], ignore_index=True)) for c in self.id_at]
        if self.time_at is not None:
            front.append(("time", numbers[:, m]))
        front.sort(key=lambda item: ID_COLUMNS.index(item[0]))
        if labels is not None:  # taken from two strings by code, never one Python string per row
            names = pd.Series([_LABEL_NAMES[code] for code in range(len(_LABEL_NAMES))], dtype=str)
            front.append((LABEL_COLUMN, names.array.take(labels)))
        for position, (column, values) in enumerate(front):
            frame.insert(position, column, values)
        warnings = list(self.warnings)
        schema = self.schema
        if schema is not None:
            schema = schema.restricted_to(self.feature_names)
            warnings.extend(_bounds_warnings(frame, schema, lines))
        if labels is not None:
            warnings.extend(_contradiction_warnings(numbers[:, :m], labels, lines))
        return StrokeTable(frame, tuple(self.feature_names), labels, self.name, content_hash, tuple(warnings), schema)


class _Rows:
    """A growing array of rows (``width`` values each, or scalars with width 0), filled chunk by chunk.

    With a ``capacity`` (an upper bound on the rows, e.g. the file's size over its columns) the array is allocated
    once: the operating system only backs the pages that are written, so an over-estimate costs no memory and no
    chunk is ever copied twice. Without one, or beyond it, the array doubles as needed.
    """

    def __init__(self, dtype: Any, width: int, capacity: int = 0) -> None:
        self.width = width
        self.data = np.empty(self._shape(max(capacity, 1)), dtype=dtype)
        self.size = 0

    def _shape(self, rows: int) -> tuple[int, ...]:
        return (rows, self.width) if self.width else (rows,)

    def extend(self, values: np.ndarray) -> None:
        end = self.size + len(values)
        if end > len(self.data):
            grown = np.empty(self._shape(max(end, 2 * len(self.data))), dtype=self.data.dtype)
            grown[: self.size] = self.data[: self.size]
            self.data = grown
        self.data[self.size:end] = values
        self.size = end

    def array(self) -> np.ndarray:
        return self.data[: self.size]


def _column_numbers(
    column: pd.Series | np.ndarray, shown: np.ndarray | None, lines: np.ndarray, problems: _NumberProblems
) -> np.ndarray:
    """One column (or one chunk of it) as float64, with what is wrong noted in ``problems``; ``shown`` is the
    text to quote for a bad cell when ``column`` was rewritten (decimal commas)."""
    if isinstance(column, pd.Series) and pd.api.types.is_bool_dtype(column):
        problems.boolean = True
        return np.zeros(len(column))
    if isinstance(column, pd.Series) and pd.api.types.is_numeric_dtype(column):
        values: Any = column.to_numpy(dtype=np.float64, na_value=np.nan)
    elif (values := _all_numbers(np.asarray(column, dtype=object))) is not None:
        pass
    else:
        text = pd.Series(np.asarray(column, dtype=object)).map(
            lambda v: "" if v is None or (isinstance(v, float) and np.isnan(v)) else str(v)
        ).astype(object).str.strip()
        values = pd.to_numeric(text, errors="coerce")
        bad = values.isna().to_numpy() & ~text.str.lower().isin(_MISSING_TEXT).to_numpy()
        if bad.any():
            row = int(np.flatnonzero(bad)[0])
            if not problems.text_count:
                problems.text_line = int(lines[row])
                problems.text_value = text.iloc[row] if shown is None else str(shown[row]).strip()
            problems.text_count += int(bad.sum())
    array = _as_floats(values)
    missing = np.isnan(array)
    problems.note(missing, ~(np.abs(array) <= MAX_VALUE) & ~missing, lines)
    return array


def _as_floats(values: Any) -> np.ndarray:
    try:
        with np.errstate(over="ignore", invalid="ignore"):
            return np.asarray(values, dtype=np.float64)
    except (OverflowError, ValueError, TypeError):  # e.g. a 400-digit integer, which pandas keeps as a Python int
        return np.array([_to_float(v) for v in np.asarray(values, dtype=object)], dtype=np.float64)


def _to_float(value: object) -> float:
    try:
        return float(value)  # type: ignore[arg-type]
    except OverflowError:
        return float("inf") if value > 0 else float("-inf")  # type: ignore[operator]
    except (TypeError, ValueError):
        return float("nan")


def _all_numbers(cells: np.ndarray) -> Any:
    """The cells as numbers if every one parses (the common case, fast), else None to explain what failed."""
    try:
        return pd.to_numeric(cells)
    except (ValueError, TypeError, OverflowError):
        return None


def _contradiction_warnings(X: np.ndarray, labels: np.ndarray, lines: np.ndarray) -> list[str]:
    """One warning when strokes with exactly the same feature values carry both labels (no model can separate
    them), saying how many strokes and where the first pair is."""
    n = len(X)
    if n < 2:
        return []
    # Rows hashed (equal rows, equal keys) and sorted by key: equal rows are neighbours, and a run of equal keys
    # with both labels holds the candidate rows.
    keys = _row_keys(X)
    order = np.argsort(keys, kind="stable")
    keys = keys[order]
    starts = np.flatnonzero(np.r_[True, keys[1:] != keys[:-1]])
    del keys
    sorted_labels = labels[order]
    both = np.minimum.reduceat(sorted_labels, starts) != np.maximum.reduceat(sorted_labels, starts)
    if not both.any():
        return []
    candidates = np.sort(order[np.repeat(both, np.diff(np.r_[starts, n]))])
    # A hash may collide, values cannot: group the candidates by their exact values.
    rows = np.ascontiguousarray(X[candidates] + 0.0)
    _, group = np.unique(rows.view(np.dtype((np.void, rows.dtype.itemsize * rows.shape[1]))).ravel(),
                         return_inverse=True)
    group = group.ravel()
    mixed = pd.Series(labels[candidates]).groupby(group).transform("nunique").to_numpy() > 1
    if not mixed.any():
        return []
    involved = candidates[mixed]
    pair = candidates[group == group[mixed][0]]
    n_groups = len(np.unique(group[mixed]))
    return [
        f"{involved.size} strokes ({n_groups} group(s) of equal feature values) are labelled both expert and novice, "
        f"first on lines {int(lines[pair[0]])} and {int(lines[pair[1]])}; no model can tell them apart, so check "
        "those labels (the model is trained on them as they are)."
    ]


def _row_keys(X: np.ndarray, block: int = 64) -> np.ndarray:
    """A 64-bit key per row, equal for rows of equal values (0.0 and -0.0 alike): each value mixed with its column
    (splitmix64), the row's mixed values combined by XOR. Vectorised over tiles of at most 64 columns and 2**20
    values, so a wide table costs a few array operations per 64 columns (not a call per column) and a long one a
    few megabytes of temporaries (not copies of the whole table)."""
    n, m = X.shape
    keys = np.zeros(n, dtype=np.uint64)
    rows = max(1, (1 << 20) // block)
    with np.errstate(over="ignore"):
        for start in range(0, m, block):
            columns = slice(start, min(m, start + block))
            salt = _GOLDEN * np.arange(columns.start + 1, columns.stop + 1, dtype=np.uint64)
            for first in range(0, n, rows):
                values = np.ascontiguousarray(X[first:first + rows, columns]) + 0.0
                z = values.view(np.uint64) + salt
                z = (z ^ (z >> np.uint64(30))) * np.uint64(0xBF58476D1CE4E5B9)
                z = (z ^ (z >> np.uint64(27))) * np.uint64(0x94D049BB133111EB)
                keys[first:first + rows] ^= np.bitwise_xor.reduce(z ^ (z >> np.uint64(31)), axis=1)
    return keys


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
                yield self.raw[start:start + _BLOCK]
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
    _stat_table_path(path, path.name, DEFAULT_MAX_BYTES if max_bytes is None else max_bytes)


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


def _inspect(source: _Input) -> tuple[str, str]:
    """Check, a block at a time, that the bytes are text at all — not empty, not a known binary format, UTF-8 (or
    UTF-16 with a BOM), not a web page or a JSON document — and return their encoding and SHA-256."""
    where = quote(source.name)
    digest = hashlib.sha256()
    size = 0
    blank = True
    utf16 = False
    head = ""
    utf16_decoder: Any = None
    pending = b""  # UTF-8 bytes of a character cut by the end of a block (never a line end)
    newlines = 0  # line ends before the current block
    nul_line = 0
    utf8_error: str | None = None
    for block in source.blocks():
        digest.update(block)
        if size == 0:
            for magic, kind in _MAGIC.items():
                if block.startswith(magic):
                    raise InputError(f"{where} is {kind}, not CSV text; export the table as a .csv file.")
            utf16 = block.startswith((b"\xff\xfe", b"\xfe\xff"))
            utf16_decoder = codecs.getincrementaldecoder("utf-16")() if utf16 else None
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
        if not nul_line and (nul := block.find(b"\x00")) >= 0:
            nul_line = newlines + block.count(b"\n", 0, nul) + 1
        if utf8_error is None:
            data = pending + block
            try:
                decoded, consumed = codecs.utf_8_decode(data, "strict", False)
            except UnicodeDecodeError as err:
                line = newlines + data.count(b"\n", 0, err.start) + 1
                utf8_error = (f"{where} is not UTF-8 text (byte 0x{data[err.start]:02X} on line {line}); save it as "
                              "'CSV UTF-8' and load it again.")
            else:
                head = head or decoded[:1024].lstrip("\ufeff")
                pending = data[consumed:]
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
            utf8_error = (f"{where} is not UTF-8 text (byte 0x{pending[err.start]:02X} on line {newlines + 1}); "
                          "save it as 'CSV UTF-8' and load it again.")
    if size == 0 or blank:
        raise InputError(f"{where} is empty; upload a CSV file with a header row and one row per stroke.")
    if nul_line:
        if nul_line < 0:
            raise InputError(f"{where} contains binary data (NUL characters), not CSV text; export it as a .csv file.")
        raise InputError(
            f"{where} contains binary data (a NUL byte on line {nul_line}), not CSV text; export it as a .csv file."
        )
    if utf8_error is not None:
        raise InputError(utf8_error)
    encoding = "utf-16" if utf16 else "utf-8-sig"
    kind = _document_kind(head, lambda: source.all_text(encoding), size)
    if kind:
        raise InputError(f"{where} is {kind}, not CSV text; export the table as a .csv file.")
    return encoding, digest.hexdigest()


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


def _lines(stream: IO[str]) -> Iterator[str]:
    """The lines of a text stream (each ending in "\\n", the last one maybe not), split a block at a time."""

    def blocks() -> Iterator[list[str]]:
        rest = ""
        while block := stream.read(_BLOCK):
            parts = (rest + block).split("\n")
            rest = parts.pop()
            yield [part + "\n" for part in parts]
        if rest:
            yield [rest]

    return itertools.chain.from_iterable(blocks())


def _csv_chunks(
    stream: Iterable[str], name: str
) -> tuple[list[str], str, Iterator[tuple[list[list[str]], list[int]]]]:
    """The header of CSV text (checked), its delimiter, and its data rows in chunks, each chunk a list of rows and
    the file line where each row starts. Blank rows (and rows of empty fields such as ",,,") are skipped; a row
    with another number of fields than the header, or text that is not CSV, raises as soon as it is read."""
    where = quote(name)
    lines = iter(stream)
    leading: list[str] = []
    for line in lines:  # the delimiter is guessed from the first line that is not blank
        leading.append(line)
        if line.strip():
            break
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
    _check_unique(header, [_canonical_column(h) for h in header], where)
    return header, delimiter, _data_chunks(reader, len(header), reader.line_num, where)


def _data_chunks(
    reader: Any, n_columns: int, previous: int, where: str
) -> Iterator[tuple[list[list[str]], list[int]]]:
    rows: list[list[str]] = []
    lines: list[int] = []
    per_chunk = max(1, _CHUNK_CELLS // max(1, n_columns))
    first = True
    try:
        for row in reader:
            # Skip blank lines and lines of empty fields (",,,"); the first cell alone decides most rows.
            if (row and row[0].strip()) or "".join(row).strip():
                if len(row) != n_columns:
                    _raise_ragged(row, previous + 1, n_columns, where)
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


def _raise_ragged(row: list[str], line_no: int, n_columns: int, where: str) -> None:
    if any("\n" in cell for cell in row):
        raise InputError(
            f"{where}: a quoted field opened on line {line_no} runs over several lines and leaves "
            f"{len(row)} fields where the header has {n_columns}; close the quote (\") on that line."
        )
    raise InputError(
        f"{where}: line {line_no} has {len(row)} fields but the header has {n_columns}; "
        "fix that line (a stray delimiter or a missing value?)."
    )


# -- the whole-text helpers nnfb.trajectory.log reads raw simulator logs with (same rules and wording) --------------


def _read_bytes(source: Source, name: str | None, max_bytes: int) -> tuple[bytes, str]:
    """All the bytes of ``source`` (within ``max_bytes``) and its name, with the loader's messages."""
    source_ = _Input.of(source, name, max_bytes)
    if source_.raw is not None:
        return source_.raw, source_.name
    return b"".join(source_.blocks()), source_.name


def _decode(raw: bytes, name: str) -> str:
    """The text of ``raw``, after the loader's checks (empty, binary formats, encodings, web pages, JSON)."""
    encoding, _ = _inspect(_Input(name, len(raw), raw=raw))
    return raw.decode(encoding)


def _parse_csv(text: str, name: str) -> tuple[pd.DataFrame, list[int]]:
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
            if _canonical_column(column) not in {"participant", "session", "stroke", LABEL_COLUMN}:
                text_column = frame[column].astype(str).str.strip()
                if text_column.str.fullmatch(r"-?\d+,\d+").any():
                    frame[column] = text_column.str.replace(",", ".", regex=False)
    return frame, lines


def _numeric_column(column: pd.Series, name: str, where: str, lines: np.ndarray) -> pd.Series:
    """``column`` as float64 numbers, or the loader's message for its first problem (text, empty, too large)."""
    problems = _NumberProblems()
    values = _column_numbers(column, None, np.asarray(lines), problems)
    problems.check(name, where)
    return pd.Series(values, index=column.index, name=name)


def _check_unique(shown: list[str], canonical: list[str], where: str) -> None:
    seen: dict[str, int] = {}
    for i, column in enumerate(canonical):
        if column in seen:
            raise InputError(
                f"{where}: column name {quote(shown[i])} appears twice (columns {seen[column] + 1} and "
                f"{i + 1}); give every column a unique name."
            )
        seen[column] = i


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


def _canonical_column(name: object) -> str:
    text = str(name).strip()
    lowered = text.lower()
    return lowered if lowered in ID_COLUMNS or lowered == LABEL_COLUMN else text


def _bounds_warnings(frame: pd.DataFrame, schema: Schema, lines: np.ndarray) -> list[str]:
    """One warning per feature with values outside the schema's range (kept: a trainee may exceed it)."""
    warnings = []
    for spec in schema.features:
        values = frame[spec.name].to_numpy(dtype=np.float64)
        outside = np.zeros(len(values), dtype=bool)
        if spec.lower is not None:
            outside |= values < spec.lower
        if spec.upper is not None:
            outside |= values > spec.upper
        if outside.any():
            lo = "-inf" if spec.lower is None else f"{spec.lower:g}"
            hi = "inf" if spec.upper is None else f"{spec.upper:g}"
            warnings.append(
                f"Column {quote(spec.name)} has {int(outside.sum())} value(s) outside its range [{lo}, {hi}], "
                f"first on line {lines[int(np.flatnonzero(outside)[0])]}; they are kept as recorded, and feedback "
                "searches from the value moved into the range."
            )
    return warnings
