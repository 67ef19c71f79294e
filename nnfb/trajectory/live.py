"""Live feedback from raw samples: CSV sample lines in, one feedback record per stroke as soon as the stroke ends.

A simulator that logs the drill tip sends a header line (the raw log's columns, :mod:`nnfb.trajectory.log`:
``time, x, y, z`` and optionally ``force`` or ``force_x/_y/_z``, ``drill``, ``participant``, ``session``; other
columns are ignored here) and then one line per sample. :class:`RawFeedbackStream` cuts the samples into strokes
with :class:`~nnfb.trajectory.segment.StreamSegmenter` (the same strokes as the batch segmentation of the same
log) and answers every stroke, as soon as a sample decides that it has ended, with the records of
:class:`nnfb.stream.FeedbackStream` (one per method) plus where the stroke is in the log.

Promises:

* Each record is :class:`~nnfb.stream.FeedbackStream`'s record of the stroke's metrics (participant, session,
  stroke number, start time and the six metrics), plus ``start_time`` and ``end_time`` (s, the stroke's first and
  last sample), ``samples``, and ``line``: the input line of the sample that decided the stroke's end (its
  ``read_at`` is when that line was read, so ``latency_ms`` runs from that sample to the answer).
* A bad sample line (wrong number of fields, a non-number, a time that does not increase) gets one error answer
  ``{"error": ..., "line": N}`` and is skipped; the stream goes on. A bad header is an :class:`InputError`.
* The end of input ends the open stroke (its answer comes last, with ``line`` the last line read).

Nothing here prints or reads standard input; ``nnfb.cli.stream`` does.
"""

from __future__ import annotations

import csv
import math
import re
from collections.abc import Iterable, Iterator
from dataclasses import replace
from typing import Any, Unpack

from nnfb.bundle import ModelBundle
from nnfb.errors import InputError
from nnfb.stream import FeedbackStream, StreamAnswer, StreamOptions, answer_lines
from nnfb.stream_parser import DEFAULT_NAME
from nnfb.text import names_text, quote
from nnfb.trajectory.log import (
    DRILL,
    DRILL_SPELLINGS,
    FORCE,
    POSITION,
    SESSION_COLUMNS,
    TIME,
    check_log_columns,
)
from nnfb.trajectory.metrics import FEATURES
from nnfb.trajectory.segment import SegmentedStroke, StreamSegmenter
from nnfb.trajectory.windows import SegmentationParams, check_sample_rate

# A decimal number as CSV writes it (ASCII digits, optional sign, point and exponent).
_DECIMAL = re.compile(r"[-+]?(?:\d+(?:\.\d*)?|\.\d+)(?:[eE][-+]?\d+)?", re.ASCII)


class RawSampleParser:
    """The header and sample lines of a raw stream (comma-separated), with the raw log's column names and rules."""

    def __init__(self, header: str, *, name: str = DEFAULT_NAME) -> None:
        self.name = name
        where = quote(name)
        text = header.lstrip("\ufeff").rstrip("\r\n")
        if not text.strip():
            raise InputError(
                f"{where}: the header line is empty; send the raw log's column names first (time, x, y, z, ...)."
            )
        cells = [c.strip() for c in next(csv.reader([text]))]
        lowered = [c.lower() for c in cells]
        repeated = next((c for i, c in enumerate(lowered) if c in lowered[:i]), None)
        if repeated is not None:
            raise InputError(f"{where}: column {quote(repeated)} appears twice in the header; name each column once.")
        missing = [c for c in (TIME, *POSITION) if c not in lowered]
        if missing:
            raise InputError(
                f"{where}: column {quote(missing[0])} is missing from the header; raw samples need time "
                f"(s) and x, y, z (mm), and may have force (N), drill (on/off), participant and session "
                f"(header: {names_text(cells, limit=8)})."
            )
        components = check_log_columns(lowered, where, "the header")
        at = {c: i for i, c in enumerate(lowered)}
        self.width = len(cells)
        self._time = at[TIME]
        self._position = [at[c] for c in POSITION]
        self._force = [at[FORCE]] if FORCE in at else [at[c] for c in components]
        self._drill = at.get(DRILL)
        self._ids = {c: at[c] for c in SESSION_COLUMNS if c in at}
        self.has_force = bool(self._force)
        self.has_drill = self._drill is not None
        self.id_columns = tuple(self._ids)

    def parse(self, line: str, line_no: int) -> dict[str, Any]:
        """One sample as the keyword arguments of :meth:`StreamSegmenter.push` (plus ``time``, ``position``)."""
        where = f"{quote(self.name)}: line {line_no}"
        try:
            cells = next(csv.reader([line.rstrip("\r\n")], strict=True), [])
        except csv.Error:
            raise InputError(f"{where} is not one CSV row (an unclosed quote?); send one sample per line.") from None
        if len(cells) != self.width:
            raise InputError(
                f"{where} has {len(cells)} fields but the header has {self.width}; fix that line "
                "(a stray comma or a missing value?)."
            )

        def number(i: int, what: str) -> float:
            text = cells[i].strip()
            # float() alone would also read "1_000" and other scripts' digits ("١٢"), which the log loader refuses.
            value = float(text) if _DECIMAL.fullmatch(text) else math.nan
            if not math.isfinite(value):
                raise InputError(
                    f"{where}: {what} is {quote(text)}, not a finite number; send numbers (decimal point '.')."
                )
            return value

        sample: dict[str, Any] = {
            "time": number(self._time, "time"),
            "position": tuple(number(i, c) for i, c in zip(self._position, POSITION, strict=True)),
        }
        if self._force:
            parts = [number(i, "force") for i in self._force]
            if len(parts) == 1 and parts[0] < 0:
                raise InputError(
                    f"{where}: force {parts[0]:g} is negative; force is a magnitude in N (give signed "
                    "components as force_x, force_y, force_z)."
                )
            sample["force"] = math.sqrt(sum(p * p for p in parts)) if len(parts) == 3 else parts[0]
        if self._drill is not None:
            text = cells[self._drill].strip()
            state = DRILL_SPELLINGS.get(text.lower())
            if state is None:
                raise InputError(
                    f"{where}: drill is {quote(text)}; write the drill state as 1/0, on/off, true/false or yes/no."
                )
            sample["drill"] = state
        for column, i in self._ids.items():
            sample[column] = cells[i].strip() or None
        return sample


class RawFeedbackStream:
    """Warm feedback on raw samples: segment them as they come and answer each stroke when it ends.

    ``sample_rate`` is the simulator's nominal rate (Hz); it fixes the segmentation's windows. The other
    arguments are :class:`nnfb.stream.FeedbackStream`'s. Use :meth:`run` on lines (header first), or
    :meth:`start`, :meth:`answer` per line and :meth:`close` at the end.
    """

    def __init__(
        self,
        bundle: ModelBundle,
        *,
        sample_rate: float,
        params: SegmentationParams | None = None,
        **options: Unpack[StreamOptions],
    ) -> None:
        self.sample_rate = check_sample_rate(sample_rate)
        self.bundle = bundle
        self.params = params or SegmentationParams()
        self.feedback = FeedbackStream(bundle, **options)
        self.name = self.feedback.name
        self.clock = self.feedback.clock
        self.parser: RawSampleParser | None = None
        self.segmenter: StreamSegmenter | None = None
        self._features: tuple[str, ...] = ()
        self._last_line = 0

    def warm_up(self) -> None:
        """Run every method once before the first stroke (see :meth:`FeedbackStream.warm_up`)."""
        self.feedback.warm_up()

    @property
    def decision_delay(self) -> float:
        """The longest time (s) from a stroke's last sample until its end is decided."""
        return StreamSegmenter(self.params, sample_rate=self.sample_rate).decision_delay

    def start(self, header: str, line_no: int = 1) -> tuple[str, ...]:
        """Read the header line; returns warnings. Raises :class:`InputError` for a bad header or a model that
        needs a metric the samples cannot give (drill_force without a force column)."""
        parser = RawSampleParser(header, name=self.name)
        metrics = [f for f in FEATURES if f != "drill_force" or parser.has_force]
        unknown = [f for f in self.bundle.feature_names if f not in metrics]
        if unknown:
            reason = (
                "the samples have no force column"
                if unknown == ["drill_force"]
                else f"strokes cut from raw samples have only {', '.join(metrics)}"
            )
            raise InputError(
                f"{quote(self.name)}: the model rates {', '.join(unknown)}, but {reason}; add a force "
                "(or force_x, force_y, force_z) column, or use a model trained on these metrics."
            )
        self.parser = parser
        self._features = tuple(metrics)
        self.segmenter = StreamSegmenter(
            self.params,
            sample_rate=self.sample_rate,
            has_force=parser.has_force,
            has_drill=parser.has_drill,
            name=self.name,
        )
        columns = [*parser.id_columns, "stroke", "time", *metrics]
        self._last_line = line_no
        return self.feedback.start(",".join(columns), line_no)

    def answer(self, line: str, line_no: int, read_at: float | None = None) -> Iterator[StreamAnswer]:
        """The answers the sample on ``line`` gives: usually none, the records of the strokes it ended, or one
        error."""
        read_at = self.clock() if read_at is None else read_at
        if self.parser is None or self.segmenter is None:
            raise RuntimeError("RawFeedbackStream.answer() before start(): give the header line first.")
        self._last_line = line_no
        try:
            sample = self.parser.parse(line, line_no)
            strokes = self.segmenter.push(sample.pop("time"), sample.pop("position"), **sample)
        except InputError as err:
            yield StreamAnswer(line_no, error=str(err), read_at=read_at)
            return
        for stroke in strokes:
            yield from self._answers(stroke, line_no, read_at)

    def close(self) -> Iterator[StreamAnswer]:
        """End of input: the answers for the stroke still open."""
        if self.segmenter is None:
            return
        read_at = self.clock()
        for stroke in self.segmenter.close():
            yield from self._answers(stroke, self._last_line, read_at)

    def run(self, lines: Iterable[str | bytes]) -> Iterator[StreamAnswer]:
        """Answer ``lines`` (the header first) in order; blank lines are skipped and counted. Raises
        :class:`InputError` for a missing or bad header."""
        yield from answer_lines(lines, self, unit="sample", header_hint=" (time, x, y, z, ...)")
        yield from self.close()

    def latency_ms(self, answer: StreamAnswer) -> float:
        """Milliseconds from reading the line that decided ``answer``'s stroke until now."""
        return (self.clock() - answer.read_at) * 1000.0

    def _answers(self, stroke: SegmentedStroke, line_no: int, read_at: float) -> Iterator[StreamAnswer]:
        assert self.parser is not None  # a stroke is only segmented after the header set the parser
        ids = [stroke.participant if c == "participant" else stroke.session for c in self.parser.id_columns]
        values = [_cell(v) for v in ids] + [str(stroke.number), repr(float(stroke.start_time))]
        values += [repr(float(stroke.metrics[f])) for f in self._features]
        extra = {
            "start_time": float(stroke.start_time),
            "end_time": float(stroke.end_time),
            "samples": int(stroke.samples),
        }
        for answer in self.feedback.answer(",".join(values), line_no, read_at):
            if answer.record is not None:
                answer = replace(answer, record={**answer.record, **extra})
            yield answer


def _cell(value: str | None) -> str:
    """An id as one CSV cell (quoted when it holds a comma or a quote)."""
    if value is None:
        return ""
    if any(c in value for c in ',"\r\n'):
        return '"' + value.replace('"', '""') + '"'
    return value
