"""The stroke stream's parser: each CSV line of :class:`nnfb.stream.FeedbackStream` as a validated one-row
:class:`~nnfb.data.StrokeTable`, with the loader's rules and wording.

The header is checked once, by the loader's own header rules and :func:`nnfb.data.validate_frame` on a probe row;
a data line of plain finite numbers (and a well-spelled label) takes a fast path, and anything else is judged by
``validate_frame`` itself, so a line is valid exactly when the loader would accept it as a one-row table.
"""

from __future__ import annotations

import csv
import re
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import pandas as pd

from nnfb.bundle import ModelBundle
from nnfb.data import (
    EXPERT,
    ID_COLUMNS,
    LABEL_COLUMN,
    LABEL_SPELLINGS,
    StrokeTable,
    bounds_warnings,
    canonical_column,
    decimal_comma_text,
    read_header,
    validate_frame,
)
from nnfb.errors import InputError
from nnfb.limits import MAX_VALUE
from nnfb.text import quote

DEFAULT_NAME = "standard input"  # what a stream's messages call its input
# Plain decimal numbers, for which float() and the loader's pandas parser give the same float64 (checked on 200K
# random spellings). Integer parts over 15 digits and every other spelling take the loader's own path.
# ASCII digits only: \d would also match other scripts' digits ("١٢"), which float() reads and the loader refuses.
_PLAIN_NUMBER = re.compile(r"[-+]?(?:\d{1,15}(?:\.\d*)?|\.\d+)(?:[eE][-+]?\d{1,3})?", re.ASCII)


class StrokeParser:
    """Turns the CSV lines of a stream into one-row :class:`StrokeTable` objects, with the loader's rules.

    The header is parsed and checked once (delimiter, names, the model's feature columns present); each data line
    is then validated alone. Raises :class:`InputError` for a bad header (in ``__init__``) or a bad line
    (in :meth:`parse`), worded as :func:`nnfb.load_strokes` words it for a file.
    """

    def __init__(self, header: str, bundle: ModelBundle, *, name: str = DEFAULT_NAME, header_line: int = 1) -> None:
        self.name = name
        self.features = bundle.feature_names
        self.schema = bundle.schema
        text = header.lstrip("\ufeff").rstrip("\r\n")
        if not text.strip():
            raise InputError(f"{quote(name)}: the header line is empty; send the column names first.")
        # The loader's header rules (delimiter, empty or repeated names, a one-column header that hides another
        # delimiter, the column limit) apply as they are, and fix the delimiter the data lines must use.
        self.header, self.delimiter = read_header(text, name)
        canonical = [canonical_column(c) for c in self.header]
        position = {column: i for i, column in enumerate(canonical)}
        # validate_frame is the one place that decides which columns are features, ids and the label: run it on a
        # probe row of zeros so the header obeys exactly its rules and wording (missing feature, reserved name).
        probe = validate_frame(
            pd.DataFrame([["0"] * len(self.header)], columns=self.header, dtype=object),
            name=name,
            features=self.features,
            line_numbers=[header_line],
        )
        self.warnings: tuple[str, ...] = probe.warnings
        self._feature_at = [position[f] for f in self.features]
        self._id_at = {c: position[c] for c in ID_COLUMNS if c in position}
        self._label_at = position.get(LABEL_COLUMN)
        self._numeric_at = self._feature_at + ([self._id_at["time"]] if "time" in self._id_at else [])
        self._columns = (
            [c for c in ID_COLUMNS if c in self._id_at]
            + ([LABEL_COLUMN] if self._label_at is not None else [])
            + list(self.features)
        )
        self._schema = self.schema.restricted_to(self.features)
        self._lower = np.asarray([-np.inf if f.lower is None else f.lower for f in self._schema.features])
        self._upper = np.asarray([np.inf if f.upper is None else f.upper for f in self._schema.features])

    def parse(self, line: str, line_no: int) -> StrokeTable:
        """The stroke on ``line`` (file line ``line_no``) as a validated one-row table; raises InputError."""
        cells = self._cells(line, line_no)
        table = self._fast(cells, line_no)
        if table is not None:
            return table
        # Anything the fast path does not accept as plainly valid is judged by the loader itself.
        return validate_frame(
            pd.DataFrame([cells], columns=self.header, dtype=object),
            name=self.name,
            schema=self.schema,
            features=self.features,
            line_numbers=[line_no],
        )

    def _cells(self, line: str, line_no: int) -> list[str]:
        where = quote(self.name)
        # A byte-order mark starts a line where files were joined (cat a.csv b.csv): it is no part of the first cell.
        text = line.rstrip("\r\n").lstrip("\ufeff")
        if "\x00" in text:
            raise InputError(f"{where}: line {line_no} contains binary data (a NUL character), not CSV text.")
        try:
            rows = list(csv.reader([text], delimiter=self.delimiter, strict=True))
        except csv.Error as err:
            if "end of data" not in str(err):
                # The loader's reader is lenient about text after a closing quote ('"a"b' reads as 'ab').
                rows = list(csv.reader([text], delimiter=self.delimiter))
            else:
                raise InputError(
                    f'{where}: a quoted field opened on line {line_no} is not closed; close the quote (") — a '
                    "stroke must fit on one line."
                ) from None
        cells = rows[0] if rows else []
        if len(cells) != len(self.header):
            raise InputError(
                f"{where}: line {line_no} has {len(cells)} fields but the header has {len(self.header)}; "
                "fix that line (a stray delimiter or a missing value?)."
            )
        if self.delimiter == ";":  # decimal commas, exactly as the loader reads a semicolon-separated file
            numeric = decimal_comma_text([cells[i] for i in self._numeric_at])
            for i, value in zip(self._numeric_at, numeric, strict=True):
                cells[i] = value
        return cells

    def _fast(self, cells: list[str], line_no: int) -> StrokeTable | None:
        """The table for a line of plain finite numbers and a well-spelled label; None to let the loader judge."""
        values: dict[str, Any] = {column: cells[i].strip() for column, i in self._id_at.items()}
        numbers = []
        for i in self._numeric_at:
            text = cells[i].strip()
            if not _PLAIN_NUMBER.fullmatch(text):
                return None
            numbers.append(float(text))
        if not (np.abs(numbers) <= MAX_VALUE).all():  # inf, or beyond the loader's limit: let it say so
            return None
        values.update(zip(self.features, numbers[: len(self.features)], strict=True))
        if "time" in self._id_at:
            values["time"] = numbers[-1]
        labels = None
        if self._label_at is not None:
            label = LABEL_SPELLINGS.get(cells[self._label_at].strip().lower())
            if label is None:
                return None
            labels = np.asarray([label], dtype=np.int64)
            values[LABEL_COLUMN] = "expert" if label == EXPERT else "novice"
        # One typed column per array (strings as object, as validate_frame leaves them after .str.strip()); pandas
        # infers nothing, which keeps building the frame well under a millisecond.
        frame = pd.DataFrame(
            {
                c: np.asarray([values[c]], dtype=object if isinstance(values[c], str) else np.float64)
                for c in self._columns
            },
            copy=False,
        )
        x = np.asarray(numbers[: len(self.features)], dtype=np.float64)
        warnings: tuple[str, ...] = ()
        if ((x < self._lower) | (x > self._upper)).any():  # the loader's out-of-range warning, only when it applies
            warnings = tuple(bounds_warnings(frame, self._schema, np.asarray([line_no])))
        ids = {c: values[c] for c in self._id_at}
        return _ParsedStroke(frame, self.features, labels, self.name, "", warnings, self._schema, values=x, cells=ids)


@dataclass(frozen=True, eq=False)
class _ParsedStroke(StrokeTable):
    """A one-row table that keeps the values it was parsed from.

    ``X``, ``stroke_ids()`` and ``column_or_none()`` answer from those values, exactly as they would from
    ``frame``: pandas' indexing costs a millisecond or more per call for a single row, and feedback makes several.
    """

    values: np.ndarray = field(default_factory=lambda: np.zeros(0))
    cells: dict[str, Any] = field(default_factory=dict)  # id columns as stored in the frame

    @property
    def X(self) -> np.ndarray:
        return self.values.reshape(1, -1).copy()

    def stroke_ids(self, rows: np.ndarray | Sequence[int] | None = None) -> list[str]:
        return [str(self.cells["stroke"])] if "stroke" in self.cells else ["1"]  # one row: rows can only be [0]

    def column_or_none(self, name: str, rows: np.ndarray | Sequence[int] | None = None) -> list[str | None]:
        if name in self.cells:
            return [str(self.cells[name])]
        return super().column_or_none(name, rows)
