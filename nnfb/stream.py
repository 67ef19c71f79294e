"""Real-time feedback, one stroke at a time: CSV lines in, feedback records out, as soon as each is computed.

A simulator writes one CSV line per stroke (a header line first); :class:`FeedbackStream` answers each line with
the same records ``python -m nnfb feedback --format json`` writes for that stroke, one per method, plus
``latency_ms``. The model is loaded once and warmed up before the first stroke, so no stroke pays a start-up cost.

Promises:

* Every data line gets an answer, in input order: one record per method, or one error record
  ``{"error": "...", "line": N}`` for a line that is not a valid stroke (the stream goes on). Blank lines are
  skipped, as :func:`nnfb.load_strokes` skips them. Text lines may end in LF, CRLF or CR (``nnfb.cli.stream``
  splits standard input at all three, as the loader reads a file).
* A line is valid exactly when :func:`nnfb.data.validate_frame` accepts it as a one-row table, and its error says
  what it would say (:class:`StrokeParser` has a fast path for plain numbers and falls back to ``validate_frame``
  for anything else, so the rules and the wording stay those of the loader).
* Records equal those of :func:`nnfb.generate_feedback` on the whole session, except ``seconds`` (measured per
  call) and seeded methods' draws (each stroke gets its own generator, from the seed and the stroke's position).
* A bad header is fatal: :class:`~nnfb.errors.InputError` before any stroke is read.

Nothing here prints or reads standard input; ``nnfb.cli.stream`` does.
"""

from __future__ import annotations

import csv
import re
import time
from collections.abc import Callable, Iterable, Iterator, Mapping, Sequence
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np
import pandas as pd

from nnfb.bundle import ModelBundle
from nnfb.constraints import FeedbackSettings
from nnfb.data import (
    EXPERT,
    ID_COLUMNS,
    LABEL_COLUMN,
    LABEL_SPELLINGS,
    StrokeTable,
    _bounds_warnings,
    _canonical_column,
    decimal_comma_text,
    read_header,
    validate_frame,
)
from nnfb.errors import InputError
from nnfb.feedback import generate_feedback
from nnfb.limits import MAX_VALUE
from nnfb.methods import METHODS, expand_method_names
from nnfb.text import quote

DEFAULT_NAME = "standard input"
# A stroke is a few dozen characters; a line this long is a mistake (or a file without line ends), not a stroke.
MAX_LINE_LENGTH = 64 * 1024
# Plain decimal numbers, for which float() and the loader's pandas parser give the same float64 (checked on 200K
# random spellings). Integer parts over 15 digits and every other spelling take the loader's own path.
# ASCII digits only: \d would also match other scripts' digits ("١٢"), which float() reads and the loader refuses.
_PLAIN_NUMBER = re.compile(r"[-+]?(?:\d{1,15}(?:\.\d*)?|\.\d+)(?:[eE][-+]?\d{1,3})?", re.ASCII)


def line_text(raw: str | bytes, line_no: int, name: str, unit: str, *, header: bool = False) -> str:
    """One input line of a stream as text: refused when longer than one ``unit`` (stroke or sample) can be, or
    not UTF-8 (a BOM is dropped from the header line). Shared by the stroke and the raw-sample streams."""
    if len(raw) > MAX_LINE_LENGTH:
        raise InputError(
            f"{quote(name)}: line {line_no} is over {MAX_LINE_LENGTH:,} characters, too long for one {unit}; send "
            f"one {unit} per line."
        )
    if isinstance(raw, (bytes, bytearray)):
        try:
            return bytes(raw).decode("utf-8-sig" if header else "utf-8")
        except UnicodeDecodeError as err:
            raise InputError(
                f"{quote(name)}: line {line_no} is not UTF-8 text (byte 0x{raw[err.start]:02X}); send UTF-8."
            ) from None
    return raw


@dataclass(frozen=True)
class StreamAnswer:
    """The answer to one input line: a feedback ``record`` (one per method) or an ``error``, with warnings.

    An answer with neither (a *notice*) only carries warnings, e.g. the header's "ignored columns".
    """

    line: int
    record: dict[str, Any] | None = None
    error: str | None = None
    warnings: tuple[str, ...] = ()
    read_at: float = 0.0  # the stream's clock when the line was read; latency = clock() - read_at

    @property
    def is_notice(self) -> bool:
        return self.record is None and self.error is None

    def to_dict(self, latency_ms: float | None = None) -> dict[str, Any]:
        """The JSON line: the record with ``line`` and ``latency_ms`` (when given), or ``{"error": ..., "line": N}``."""
        if self.error is not None:
            return {"error": self.error, "line": self.line}
        if self.record is None:
            raise ValueError("a notice has no JSON line; report its warnings instead")
        out = {**self.record, "line": self.line}
        if latency_ms is not None:
            out["latency_ms"] = round(float(latency_ms), 3)
        return out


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
        canonical = [_canonical_column(c) for c in self.header]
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
        text = line.rstrip("\r\n")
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
            warnings = tuple(_bounds_warnings(frame, self._schema, np.asarray([line_no])))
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

    def stroke_ids(self, rows: Sequence[int] | None = None) -> list[str]:
        return [str(self.cells["stroke"])] if "stroke" in self.cells else ["1"]  # one row: rows can only be [0]

    def column_or_none(self, name: str, rows: Sequence[int] | None = None) -> list[str | None]:
        if name in self.cells:
            return [str(self.cells[name])]
        return super().column_or_none(name, rows)


class FeedbackStream:
    """Warm, one-stroke-at-a-time feedback for a model bundle and fixed settings.

    Build it once (checks methods and models), call :meth:`warm_up` before the first stroke, then either feed
    lines to :meth:`run` (header first) or call :meth:`start` then :meth:`answer` per line. Example::

        stream = FeedbackStream(bundle, methods=("nnfb",))
        stream.warm_up()
        for answer in stream.run(lines):
            if not answer.is_notice:
                send(json.dumps(answer.to_dict(stream.latency_ms(answer))))
    """

    def __init__(
        self,
        bundle: ModelBundle,
        *,
        methods: str | Sequence[str] = ("nnfb",),
        settings: FeedbackSettings | None = None,
        method_params: Mapping[str, Mapping[str, Any]] | None = None,
        random_state: int = 0,
        only_novice: bool = True,
        name: str = DEFAULT_NAME,
        clock: Callable[[], float] = time.perf_counter,
    ) -> None:
        self.bundle = bundle
        self.clock = clock
        self.methods = expand_method_names(methods if isinstance(methods, str) else list(methods))
        for method in self.methods:
            bundle.model(METHODS[method].model_kind)  # InputError now, not at the first stroke
        self.settings = settings or FeedbackSettings()
        self.method_params = {k: dict(v) for k, v in (method_params or {}).items()}
        bundle.constraints(self.settings)  # unknown or crossed bounds are an InputError before any stroke
        self.random_state = int(random_state)
        self.only_novice = only_novice
        self.name = name
        self.parser: StrokeParser | None = None
        self.strokes = 0  # strokes answered so far; the next stroke's position (row) in the stream

    def warm_up(self) -> None:
        """Run every method once on a made-up stroke (mid-range values) so the first real stroke is not slower."""
        names = self.bundle.feature_names
        middle = self.bundle.scaler.inverse_transform(np.full((1, len(names)), 0.5))
        table = validate_frame(pd.DataFrame(middle, columns=list(names)), name="warm-up", features=names)
        for method in self.methods:
            generate_feedback(
                self.bundle,
                table,
                methods=[method],
                settings=self.settings,
                method_params=self.method_params,
                random_state=self.random_state,
                only_novice=False,
            )

    def start(self, header: str, line_no: int = 1) -> tuple[str, ...]:
        """Read the header line; returns the header's warnings (e.g. ignored columns). Raises InputError."""
        self.parser = StrokeParser(header, self.bundle, name=self.name, header_line=line_no)
        return self.parser.warnings

    def answer(self, line: str, line_no: int, read_at: float | None = None) -> Iterator[StreamAnswer]:
        """The answers to one data line: one per method, each yielded as soon as it is computed, or one error.

        ``read_at`` (the stream's clock when the line was read; default now) is copied into every answer.
        """
        read_at = self.clock() if read_at is None else read_at
        if self.parser is None:
            raise RuntimeError("FeedbackStream.answer() before start(): give the header line first.")
        try:
            table = self.parser.parse(line, line_no)
        except InputError as err:
            yield StreamAnswer(line_no, error=str(err), read_at=read_at)
            return
        row = self.strokes
        self.strokes += 1
        # One generator per stroke (from the seed and the stroke's position), so a random method does not draw the
        # same numbers for every stroke, and a replay with the same seed gives the same feedback.
        seed = int(np.random.SeedSequence([self.random_state, row]).generate_state(1)[0])
        warnings = table.warnings
        for method in self.methods:
            run = generate_feedback(
                self.bundle,
                table,
                methods=[method],
                settings=self.settings,
                method_params=self.method_params,
                random_state=seed,
                only_novice=self.only_novice,
            )
            result = run.results[0]
            stroke = result.stroke if "stroke" in table.frame.columns else str(row + 1)
            record = replace(result, row=row, stroke=stroke).to_dict()
            yield StreamAnswer(line_no, record=record, warnings=warnings, read_at=read_at)
            warnings = ()  # a line's warnings are reported once, with its first record

    def run(self, lines: Iterable[str | bytes]) -> Iterator[StreamAnswer]:
        """Answer ``lines`` (the header first) in order, each answer as soon as it is computed.

        ``lines`` may be text or UTF-8 bytes (e.g. a binary standard input, read line by line); a data line that
        is not UTF-8 gets an error answer. Each answer's ``read_at`` is the clock when its line was taken from
        ``lines``, so ``clock() - read_at`` when it is written is the stroke's latency. Blank lines are skipped
        and counted, so line numbers match the input. The header's warnings come first, as a notice
        (``is_notice``). Raises InputError for a missing, undecodable or bad header.
        """
        number = 0
        iterator = iter(lines)
        for raw in iterator:
            number += 1
            header = self._text(raw, number, header=True)
            if header.strip():
                warnings = self.start(header, number)
                if warnings:
                    yield StreamAnswer(number, warnings=warnings, read_at=self.clock())
                break
        else:
            raise InputError(f"{quote(self.name)} is empty; send a header line, then one CSV line per stroke.")
        while True:
            try:
                raw = next(iterator)
            except StopIteration:
                return
            read_at = self.clock()
            number += 1
            try:
                line = self._text(raw, number)
            except InputError as err:
                yield StreamAnswer(number, error=str(err), read_at=read_at)
                continue
            if line.strip():
                yield from self.answer(line, number, read_at)

    def latency_ms(self, answer: StreamAnswer) -> float:
        """Milliseconds from reading ``answer``'s line until now."""
        return (self.clock() - answer.read_at) * 1000.0

    def _text(self, raw: str | bytes, line_no: int, header: bool = False) -> str:
        return line_text(raw, line_no, self.name, "stroke", header=header)
