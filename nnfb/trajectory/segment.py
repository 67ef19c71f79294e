"""Cutting a drill trajectory into strokes, in batch or one sample at a time, with the same result.

A *stroke* is a continuous motion of the drill with no abrupt change of direction (the seed paper, section 3).
The log is first split into *runs*: consecutive samples of one session with the drill on and no gap in the
sampling longer than ``max_gap``; no stroke crosses a run boundary. Within a run, strokes end at pauses and at
abrupt changes of direction:

1. **Rest.** A *rest window* is ``rest_window`` seconds of samples whose least-squares velocity is below
   ``rest_speed`` and whose positions stay within ``rest_spread`` (RMS) of their mean (the spread keeps a quick
   reversal, whose net velocity is zero, from passing for rest). Samples covered by a rest window are at rest;
   a maximal run of them is a *pause*.
2. **Turns.** Outside pauses, the velocities over ``velocity_window`` before and after each sample (least squares,
   so sensor noise is averaged) are compared: where the angle between them peaks above ``turn_angle`` (and both
   speeds are at least ``rest_speed``) the stroke turns.
3. **Where exactly.** A pause's ends and a turn are located to the sample by least squares: for the end of a
   stroke, the model "moving along a line, then at rest" is fitted with the break at each candidate sample near
   the coarse position and the best break wins (start of a stroke: "at rest, then moving"; turn: "one line, then
   another"). The moving side of the fit spans ``fit_window``; candidates lie within ``search`` of the coarse
   position.
4. **Strokes** run from a pause's end or a turn to the next pause's start or turn. A stroke with fewer than
   ``min_samples`` samples, shorter than ``min_duration`` or moving the tip less than ``min_distance`` (chord) is
   dropped: at 15 Hz a stroke of under three samples cannot be found.

5. **Metrics** (:mod:`nnfb.trajectory.metrics`) are computed on each stroke's samples, positions averaged over
   about ``sensor_noise / (100 mm/s² x interval²)`` samples on each side (none up to ~40 Hz, 5 at 100 Hz) and the
   mean |acceleration| corrected for the part ``sensor_noise`` adds on average.

All windows are given in seconds and turned into sample counts with the log's sample interval, so one set of
parameters serves 15-100 Hz. Every step looks at most a bounded number of samples ahead, so
:class:`StreamSegmenter` emits each stroke a bounded time after its last sample (:func:`decision_delay`), and its
strokes equal :func:`segment_log`'s for the same log: both run the same incremental engine (the batch feeds each
run at once), and every quantity is computed from a fixed window of samples with a fixed order of operations, so
the result does not depend on how the samples were chunked.

The defaults were chosen by measurement on generated logs with 0.05 mm sensor noise: a coordinate search over the
seven detection parameters maximising the mean boundary F1 at 30 and 100 Hz on the cohorts of seeds 11 and 23
(``benchmarks/bench_trajectory.py tune``); the tests and the reported figures use other sessions of the seed-2017
cohort. A noisier device needs a higher ``rest_speed`` and ``rest_spread``; data whose strokes meet at gentler
corners than the generator's (at least 90 degrees) a lower ``turn_angle``.

This module holds the sessions and runs (:func:`segment_log`, :class:`StreamSegmenter`); the parameters and their
sample counts are in :mod:`nnfb.trajectory.windows`, the least-squares kernels in :mod:`nnfb.trajectory.kernels`
and the engine that segments one run in :mod:`nnfb.trajectory.engine`.
"""

from __future__ import annotations

import math
from collections.abc import Iterator, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from nnfb.errors import InputError
from nnfb.text import quote
from nnfb.trajectory.engine import CUT_DRILL, CUT_GAP, CUT_SESSION, Cut, RunEngine
from nnfb.trajectory.log import RawLog, SessionSpan
from nnfb.trajectory.windows import SampleWindows, SegmentationParams, check_sample_rate


@dataclass(frozen=True)
class SegmentedStroke:
    """One stroke: where it is in the log (row indices, inclusive), why it starts and ends there, its metrics."""

    participant: str | None
    session: str | None
    number: int  # 1-based order within its session
    start: int
    end: int
    start_time: float
    end_time: float
    cut_before: str
    cut_after: str
    metrics: Mapping[str, float]
    context: Mapping[str, Any] = field(default_factory=dict)

    @property
    def samples(self) -> int:
        return self.end - self.start + 1


class StreamSegmenter:
    """Feed samples one at a time (or in chunks); get each stroke as soon as its end is decided.

    ``sample_rate`` fixes how the windows translate into samples: give the simulator's nominal rate, or
    ``log.sample_rate`` to reproduce :func:`segment_log` exactly. ``has_force`` / ``has_drill`` say which optional
    fields the samples carry. ``push`` returns the strokes the new sample completed (usually none); ``close``
    returns the rest. Samples must come session by session with strictly increasing times within a session;
    anything else raises :class:`InputError` naming the sample.

    >>> seg = StreamSegmenter(sample_rate=100.0)
    >>> strokes = [s for i in range(300) for s in seg.push(i / 100, (min(i, 150) * 0.1, 0.0, 0.0))]
    >>> strokes += seg.close()
    >>> [(s.start, s.end, s.cut_before, s.cut_after) for s in strokes]
    [(0, 150, 'session', 'pause')]
    """

    def __init__(
        self,
        params: SegmentationParams | None = None,
        *,
        sample_rate: float,
        has_force: bool = False,
        has_drill: bool = False,
        name: str = "stream",
    ) -> None:
        sample_rate = check_sample_rate(sample_rate)
        self.params = params or SegmentationParams()
        self.cfg = SampleWindows.of(self.params, 1.0 / sample_rate)
        self.has_force, self.has_drill, self.name = has_force, has_drill, name
        self.row = 0
        self._key: tuple[str | None, str | None] | None = None
        self._seen: set[tuple[str | None, str | None]] = set()
        self._last_time: float | None = None
        self._engine: RunEngine | None = None
        self._drill_was_on = True
        self._number = 0
        self._context: list[Mapping[str, Any] | None] = []  # per row of the current run
        self._context_base = 0  # row of _context[0]

    @property
    def decision_delay(self) -> float:
        """The longest time (s) from a stroke's last sample until this stream emits it."""
        return self.cfg.lag * self.cfg.interval

    def push(
        self,
        time: float,
        position: Sequence[float],
        *,
        force: float | None = None,
        drill: bool | None = None,
        participant: str | None = None,
        session: str | None = None,
        context: Mapping[str, Any] | None = None,
    ) -> list[SegmentedStroke]:
        """Add one sample; returns the strokes whose end it decided."""
        out: list[SegmentedStroke] = []
        key = (participant, session)
        where = f"{quote(self.name)}: sample {self.row + 1}"
        if self._key is None or key != self._key:
            if key in self._seen:
                raise InputError(
                    f"{where} returns to session {quote('/'.join(k for k in key if k) or '-')} after "
                    "other sessions; send each session's samples together."
                )
            out += self._end_run(CUT_SESSION)
            self._seen.add(key)
            self._key, self._last_time, self._number = key, None, 0
            self._drill_was_on = True
            cut = CUT_SESSION
        else:
            cut = CUT_GAP
        t = float(time)
        if not math.isfinite(t) or len(position) != 3 or not all(math.isfinite(float(v)) for v in position):
            raise InputError(f"{where} has a time or position that is not a finite number; send time and x, y, z.")
        if self._last_time is not None and t <= self._last_time:
            what = "repeats" if t == self._last_time else "goes back from"
            raise InputError(f"{where}: time {t:g} {what} {self._last_time:g}; time stamps must increase strictly.")
        if self.has_force and (force is None or not math.isfinite(float(force)) or float(force) < 0):
            raise InputError(f"{where} has no usable force (got {force!r}); send a force magnitude >= 0 in N.")
        gap = self._last_time is not None and t - self._last_time > self.params.max_gap
        on = True if not self.has_drill else bool(drill)
        if self._engine is not None and (gap or not on):
            out += self._end_run(CUT_GAP if gap else CUT_DRILL)
        if on:
            if self._engine is None:
                reason = cut if self._last_time is None else (CUT_GAP if gap else CUT_DRILL)
                self._engine = RunEngine(self.cfg, reason)
                self._context, self._context_base = [], self.row
            self._context.append(dict(context) if context else None)
            f = float(force) if self.has_force and force is not None else math.nan
            cuts = self._engine.extend(
                np.array([t]), np.array([[float(v) for v in position]]), np.array([f]), np.array([self.row])
            )
            out += self._emit(cuts)
        self._last_time = t
        self.row += 1
        return out

    def close(self) -> list[SegmentedStroke]:
        """End of input: the strokes still open end here."""
        return self._end_run(CUT_SESSION)

    def _end_run(self, reason: str) -> list[SegmentedStroke]:
        engine = self._engine
        if engine is None:
            return []
        cuts = engine.finish()
        engine.close_run(reason)
        cuts += engine.release()
        self._engine = None
        return self._emit(cuts, engine)

    def _emit(self, cuts: list[Cut], engine: RunEngine | None = None) -> list[SegmentedStroke]:
        engine = engine or self._engine
        out = []
        for cut in cuts:
            assert engine is not None
            self._number += 1
            participant, session = self._key or (None, None)
            out.append(
                SegmentedStroke(
                    participant,
                    session,
                    self._number,
                    int(engine.rows[cut.start]),
                    int(engine.rows[cut.end]),
                    float(engine.t[cut.start]),
                    float(engine.t[cut.end]),
                    cut.before,
                    cut.after,
                    engine.metrics(cut),
                    self._context[int(engine.rows[cut.start]) - self._context_base] or {},
                )
            )
        return out


def segment_log(
    log: RawLog,
    params: SegmentationParams | None = None,
    *,
    sample_rate: float | None = None,
) -> list[SegmentedStroke]:
    """All strokes of ``log``, session by session (the rate defaults to the log's own, ``log.sample_rate``)."""
    params = params or SegmentationParams()
    if longest_session(log) < params.min_samples:
        return []  # no stroke fits, whatever the rate (which a log of single samples does not show)
    rate = check_sample_rate(log.sample_rate if sample_rate is None else sample_rate)
    cfg = SampleWindows.of(params, 1.0 / rate)
    strokes: list[SegmentedStroke] = []
    for span in log.sessions:
        number = 0
        for lo, hi, before, after in _runs(log, span, params.max_gap):
            engine = RunEngine(cfg, before)
            force = log.force[lo:hi] if log.force is not None else np.full(hi - lo, np.nan)
            cuts = engine.extend(log.time[lo:hi], log.position[lo:hi], force, np.arange(lo, hi))
            cuts += engine.finish()
            engine.close_run(after)
            cuts += engine.release()
            for cut in cuts:
                number += 1
                row = lo + cut.start
                strokes.append(
                    SegmentedStroke(
                        span.participant,
                        span.session,
                        number,
                        row,
                        lo + cut.end,
                        float(log.time[row]),
                        float(log.time[lo + cut.end]),
                        cut.before,
                        cut.after,
                        engine.metrics(cut),
                        _context_row(log, row),
                    )
                )
    return strokes


def longest_session(log: RawLog) -> int:
    """The number of samples of the log's longest session."""
    return max(span.stop - span.start for span in log.sessions)


def _context_row(log: RawLog, row: int) -> dict[str, Any]:
    return {name: log.context[name].iloc[row] for name in log.context.columns}


def _runs(log: RawLog, span: SessionSpan, max_gap: float) -> Iterator[tuple[int, int, str, str]]:
    """(start, stop, cut before, cut after) of each run of a session: drill on, no gap over max_gap."""
    lo, hi = span.start, span.stop
    on = np.ones(hi - lo, dtype=bool) if log.drill is None else np.asarray(log.drill[lo:hi], dtype=bool)
    gap = np.zeros(hi - lo, dtype=bool)
    gap[1:] = np.diff(log.time[lo:hi]) > max_gap
    start = None
    reason = CUT_SESSION
    for i in range(hi - lo):
        if start is not None and (gap[i] or not on[i]):
            yield lo + start, lo + i, reason, CUT_GAP if gap[i] else CUT_DRILL
            start = None
        if on[i] and start is None:
            reason = CUT_SESSION if i == 0 else (CUT_GAP if gap[i] else CUT_DRILL)
            start = i
    if start is not None:
        yield lo + start, hi, reason, CUT_SESSION


def stream_log(
    log: RawLog, params: SegmentationParams | None = None, *, sample_rate: float | None = None, chunk: int = 1
) -> list[SegmentedStroke]:
    """:func:`segment_log` by way of :class:`StreamSegmenter`, one sample at a time (for checks and benchmarks)."""
    rate = log.sample_rate if sample_rate is None else sample_rate
    seg = StreamSegmenter(
        params, sample_rate=rate, has_force=log.force is not None, has_drill=log.drill is not None, name=log.name
    )
    has_context = len(log.context.columns) > 0
    out: list[SegmentedStroke] = []
    sessions = {i: s for s in log.sessions for i in range(s.start, s.stop)}
    for i in range(len(log)):
        span = sessions[i]
        out += seg.push(
            float(log.time[i]),
            log.position[i],
            force=None if log.force is None else float(log.force[i]),
            drill=None if log.drill is None else bool(log.drill[i]),
            participant=span.participant,
            session=span.session,
            context=_context_row(log, i) if has_context else None,
        )
    return out + seg.close()
