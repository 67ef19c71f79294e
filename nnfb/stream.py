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
  what it would say (:class:`~nnfb.stream_parser.StrokeParser` has a fast path for plain numbers and falls back to
  ``validate_frame`` for anything else, so the rules and the wording stay those of the loader).
* Records equal those of :func:`nnfb.generate_feedback` on the whole session, except ``seconds`` (measured per
  call) and seeded methods' draws (each stroke gets its own generator, from the seed and the stroke's position).
* A bad header is fatal: :class:`~nnfb.errors.InputError` before any stroke is read.

Nothing here prints or reads standard input; ``nnfb.cli.stream`` does.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Iterable, Iterator, Mapping, Sequence
from dataclasses import dataclass, replace
from typing import Any, Protocol, TypedDict

import numpy as np
import pandas as pd

from nnfb.bundle import ModelBundle
from nnfb.constraints import FeedbackSettings
from nnfb.data import StrokeTable, validate_frame
from nnfb.errors import InputError
from nnfb.feedback import generate_feedback
from nnfb.methods import METHODS, expand_method_names
from nnfb.results import FeedbackRun
from nnfb.stream_parser import DEFAULT_NAME, StrokeParser
from nnfb.text import quote

# A stroke is a few dozen characters; a line this long is a mistake (or a file without line ends), not a stroke.
MAX_LINE_LENGTH = 64 * 1024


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


class LineStream(Protocol):
    """What :func:`answer_lines` drives: :class:`FeedbackStream`, and the raw-sample stream of
    :mod:`nnfb.trajectory.live`."""

    name: str
    clock: Callable[[], float]

    def start(self, header: str, line_no: int = 1) -> tuple[str, ...]: ...

    def answer(self, line: str, line_no: int, read_at: float | None = None) -> Iterator[StreamAnswer]: ...


def answer_lines(
    lines: Iterable[str | bytes], stream: LineStream, *, unit: str, header_hint: str = ""
) -> Iterator[StreamAnswer]:
    """``stream``'s answers to ``lines`` (the header first, then one ``unit`` per line), in order, each as soon as
    it is computed: the one reading loop of both streams.

    Blank lines are skipped and counted, so line numbers match the input; a line that is too long or not UTF-8
    gets an error answer (:func:`line_text`). The header's warnings come first, as a notice. Raises
    :class:`InputError` for a missing or bad header (``header_hint`` says what it holds).
    """
    number = 0
    iterator = iter(lines)
    for raw in iterator:
        number += 1
        header = line_text(raw, number, stream.name, unit, header=True)
        if header.strip():
            warnings = stream.start(header, number)
            if warnings:
                yield StreamAnswer(number, warnings=warnings, read_at=stream.clock())
            break
    else:
        raise InputError(
            f"{quote(stream.name)} is empty; send a header line{header_hint}, then one CSV line per {unit}."
        )
    for raw in iterator:
        read_at = stream.clock()
        number += 1
        try:
            line = line_text(raw, number, stream.name, unit)
        except InputError as err:
            yield StreamAnswer(number, error=str(err), read_at=read_at)
            continue
        if line.strip():
            yield from stream.answer(line, number, read_at)


class StreamOptions(TypedDict, total=False):
    """:class:`FeedbackStream`'s keyword arguments, by name and type (its signature gives the defaults): what
    :class:`~nnfb.trajectory.live.RawFeedbackStream` takes besides its own and hands on to the stream it wraps."""

    methods: str | Sequence[str]
    settings: FeedbackSettings | None
    method_params: Mapping[str, Mapping[str, Any]] | None
    random_state: int
    only_novice: bool
    name: str
    clock: Callable[[], float]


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
            self._feedback(table, method, only_novice=False)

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
        # The run's seed as it is: a random method draws per stroke from the stroke's own values
        # (nnfb.methods.base.stroke_uniforms), so each stroke gets the target batch feedback gives it, wherever in
        # the stream it comes.
        warnings = table.warnings
        for method in self.methods:
            result = self._feedback(table, method, only_novice=self.only_novice).results[0]
            stroke = result.stroke if "stroke" in table.frame.columns else str(row + 1)
            record = replace(result, row=row, stroke=stroke).to_dict()
            yield StreamAnswer(line_no, record=record, warnings=warnings, read_at=read_at)
            warnings = ()  # a line's warnings are reported once, with its first record

    def _feedback(self, table: StrokeTable, method: str, *, only_novice: bool) -> FeedbackRun:
        """The stream's feedback on ``table`` by ``method``: its settings, parameters and seed."""
        return generate_feedback(
            self.bundle,
            table,
            methods=[method],
            settings=self.settings,
            method_params=self.method_params,
            random_state=self.random_state,
            only_novice=only_novice,
        )

    def run(self, lines: Iterable[str | bytes]) -> Iterator[StreamAnswer]:
        """Answer ``lines`` (the header first) in order, each answer as soon as it is computed.

        ``lines`` may be text or UTF-8 bytes (e.g. a binary standard input, read line by line); a data line that
        is not UTF-8 gets an error answer. Each answer's ``read_at`` is the clock when its line was taken from
        ``lines``, so ``clock() - read_at`` when it is written is the stroke's latency. Blank lines are skipped
        and counted, so line numbers match the input. The header's warnings come first, as a notice
        (``is_notice``). Raises InputError for a missing, undecodable or bad header.
        """
        yield from answer_lines(lines, self, unit="stroke")

    def latency_ms(self, answer: StreamAnswer) -> float:
        """Milliseconds from reading ``answer``'s line until now."""
        return (self.clock() - answer.read_at) * 1000.0
