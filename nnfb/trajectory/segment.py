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
"""

from __future__ import annotations

import math
from collections.abc import Iterator, Mapping, Sequence
from dataclasses import dataclass, field, fields
from typing import Any

import numpy as np

from nnfb.errors import InputError
from nnfb.text import quote
from nnfb.trajectory.log import RawLog, SessionSpan
from nnfb.trajectory.metrics import stroke_metrics

# Why a stroke starts or ends where it does.
CUT_PAUSE, CUT_TURN, CUT_DRILL, CUT_GAP, CUT_SESSION = "pause", "turn", "drill", "gap", "session"
_END, _TURN, _START = 0, 1, 2  # event kinds; also their order when two fall on the same sample
ACCEL_NOISE = 100.0  # mm/s²: the sensor noise the metrics' smoothing allows in an acceleration


@dataclass(frozen=True)
class SegmentationParams:
    """Segmentation settings, in seconds, mm and degrees (see the module docstring for what each does).

    >>> SegmentationParams().replace(turn_angle=60.0).turn_angle
    60.0
    """

    rest_speed: float = 1.5  # mm/s
    rest_window: float = 0.13  # s
    rest_spread: float = 0.12  # mm (RMS)
    turn_angle: float = 80.0  # degrees
    velocity_window: float = 0.09  # s
    fit_window: float = 0.05  # s
    search: float = 0.05  # s
    max_gap: float = 0.25  # s
    min_samples: int = 3
    min_duration: float = 0.05  # s
    min_distance: float = 0.15  # mm
    sensor_noise: float = 0.05  # mm: sets how much the metrics average positions (see _Resolved.of)

    def __post_init__(self) -> None:
        for f in fields(self):
            value = getattr(self, f.name)
            if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
                raise InputError(f"segmentation parameter {f.name}={value!r} must be a finite number.")
        positive = ("rest_speed", "rest_window", "rest_spread", "velocity_window", "fit_window", "search", "max_gap")
        for name in positive:
            if getattr(self, name) <= 0:
                raise InputError(f"segmentation parameter {name}={getattr(self, name)!r} must be positive.")
        for name in ("min_duration", "min_distance", "sensor_noise"):
            if getattr(self, name) < 0:
                raise InputError(f"segmentation parameter {name}={getattr(self, name)!r} must be zero or positive.")
        if not 0 < self.turn_angle < 180:
            raise InputError(
                f"segmentation parameter turn_angle={self.turn_angle!r} must be between 0 and 180 degrees."
            )
        if int(self.min_samples) != self.min_samples or self.min_samples < 3:
            raise InputError(
                f"segmentation parameter min_samples={self.min_samples!r} must be a whole number of at "
                "least 3 (a stroke's acceleration needs three samples)."
            )

    def replace(self, **changes: Any) -> SegmentationParams:
        unknown = sorted(set(changes) - {f.name for f in fields(self)})
        if unknown:
            raise InputError(
                f"unknown segmentation parameter {quote(unknown[0])}; known: {[f.name for f in fields(self)]}."
            )
        return SegmentationParams(**{**{f.name: getattr(self, f.name) for f in fields(self)}, **changes})


@dataclass(frozen=True)
class _Resolved:
    """Parameters as sample counts for one sample interval."""

    params: SegmentationParams
    interval: float
    k: int  # velocity window
    kr: int  # rest window
    w: int  # moving side of the boundary fit
    span: int  # search half-width
    m: int  # metric smoothing half-width (samples)
    cos_turn: float

    @classmethod
    def of(cls, params: SegmentationParams, interval: float) -> _Resolved:
        if not (isinstance(interval, (int, float)) and math.isfinite(interval) and interval > 0):
            raise InputError(f"sample interval {interval!r} must be a positive number of seconds (1 / rate).")

        def count(seconds: float, least: int) -> int:
            return max(least, int(seconds / interval + 0.5))

        return cls(
            params,
            float(interval),
            count(params.velocity_window, 1),
            count(params.rest_window, 2),
            count(params.fit_window, 1),
            count(params.search, 1),
            # The metrics' moving average: about sensor_noise / (100 mm/s² x interval²) samples each side,
            # the least that keeps the noise of a second difference near 100 mm/s² (0 up to ~40 Hz at
            # 0.05 mm, 1 at 60 Hz, 5 at 100 Hz); chosen by measurement (benchmarks, "metrics").
            int(params.sensor_noise / (ACCEL_NOISE * interval * interval) + 1e-9),
            math.cos(math.radians(params.turn_angle)),
        )

    @property
    def lag(self) -> int:
        """Samples after a stroke's last sample by which its end is certainly decided (an upper bound)."""
        return self.kr + 2 * self.k + 2 * self.span + max(self.kr, self.w) + 4


def smoothing_samples(params: SegmentationParams, sample_rate: float) -> int:
    """Half-width (samples) of the moving average the metrics apply at ``sample_rate``."""
    return _Resolved.of(params, 1.0 / sample_rate).m


def decision_delay(params: SegmentationParams, sample_rate: float) -> float:
    """The longest time (s) from a stroke's last sample until :class:`StreamSegmenter` can emit it."""
    return _Resolved.of(params, 1.0 / sample_rate).lag / sample_rate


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


# --------------------------------------------------------------------------------------------------------------
# Kernels. Each value depends only on a fixed window of samples, accumulated in a fixed order, so computing it over
# a whole run or over a short slice gives the same float (the batch/stream equality rests on this).
# --------------------------------------------------------------------------------------------------------------


def _forward_slopes(t: np.ndarray, p: np.ndarray, k: int) -> np.ndarray:
    """Least-squares velocity over samples [i, i + k] for every i with a full window: shape (len(t) - k, 3)."""
    m = len(t) - k
    mean = np.zeros(m)
    for j in range(k + 1):
        mean += t[j : j + m]
    mean /= k + 1
    stt = np.zeros(m)
    stp = np.zeros((m, 3))
    for j in range(k + 1):
        d = t[j : j + m] - mean
        stt += d * d
        stp += d[:, None] * p[j : j + m]
    return stp / stt[:, None]


def _forward_spread(p: np.ndarray, k: int) -> np.ndarray:
    """RMS distance of samples [i, i + k] from their mean, for every i with a full window."""
    m = len(p) - k
    mean = np.zeros((m, 3))
    for j in range(k + 1):
        mean += p[j : j + m]
    mean /= k + 1
    ss = np.zeros(m)
    for j in range(k + 1):
        d = p[j : j + m] - mean
        ss += (d * d).sum(axis=1)
    return np.sqrt(ss / (k + 1))


def _best_break(t: np.ndarray, p: np.ndarray, lo_c: int, hi_c: int, lo_f: int, hi_f: int, kind: int) -> int:
    """The candidate c in [lo_c, hi_c] whose break fits samples [lo_f, hi_f] best (least squares, all axes).

    End of a stroke: p = p_c + v (t - t_c) before c, p_c after. Start: p_c before, p_c + v (t - t_c) after.
    Turn: p_c + v1 (t - t_c) before, p_c + v2 (t - t_c) after.
    """
    tw = t[lo_f : hi_f + 1]
    pw = p[lo_f : hi_f + 1]
    idx = np.arange(lo_f, hi_f + 1)
    cands = np.arange(lo_c, hi_c + 1)
    tau = tw[None, :] - t[cands][:, None]  # (C, W)
    before = idx[None, :] < cands[:, None]
    after = idx[None, :] > cands[:, None]
    ones = np.ones_like(tau)
    if kind == _TURN:
        design = np.stack([ones, np.where(before, tau, 0.0), np.where(after, tau, 0.0)], axis=2)  # (C, W, 3)
    else:
        moving = before if kind == _END else after
        design = np.stack([ones, np.where(moving, tau, 0.0)], axis=2)  # (C, W, 2)
    gram = np.einsum("cwi,cwj->cij", design, design)
    rhs = np.einsum("cwi,wd->cid", design, pw)  # (C, P, 3)
    coef = np.linalg.solve(gram + 1e-12 * np.eye(gram.shape[1]), rhs)
    fitted = np.einsum("cwi,cid->cwd", design, coef)
    sse = ((pw[None, :, :] - fitted) ** 2).sum(axis=(1, 2))
    return int(cands[int(np.argmin(sse))])


# --------------------------------------------------------------------------------------------------------------
# The incremental engine for one run
# --------------------------------------------------------------------------------------------------------------


@dataclass
class _Cut:
    """A stroke found by the state machine, waiting for the samples its metrics need."""

    start: int
    end: int
    before: str
    after: str


class _RunEngine:
    """Segments one run, fed samples in order in chunks of any size; yields strokes as soon as they are decided."""

    def __init__(self, cfg: _Resolved, cut_before: str) -> None:
        self.cfg = cfg
        self.first_cut = cut_before
        cap = 256
        self.t = np.empty(cap)
        self.p = np.empty((cap, 3))
        self.f = np.empty(cap)
        self.rows = np.empty(cap, dtype=np.int64)
        self.n = 0
        self.finished = False
        self.fk = np.full((cap, 3), np.nan)  # velocity over [i, i + k]
        self.n_fk = 0
        self.nb = np.full(cap, np.nan)
        self.nf = np.full(cap, np.nan)
        self.cos = np.full(cap, np.nan)
        self.restwin = np.zeros(cap, dtype=bool)
        self.n_rest = 0  # rest windows known for i < n_rest
        self.rest = np.zeros(cap, dtype=bool)  # sample covered by a rest window; final for i < n_rest
        self.n_scan = 0  # rest transitions scanned for i < n_scan
        self.open_pause: int | None = None  # start of the pause still open at n_scan
        self.pending_end: list[int] = []  # pauses (by start a) whose stroke-end event is not computed yet
        self.pending_start: list[tuple[int, int]] = []  # closed pauses (a, b) awaiting their stroke-start event
        self.closed: dict[int, int] = {}  # pause start -> end, for pauses already closed
        self.n_turn = 0  # turn candidates examined for j < n_turn
        self.pending_turn: list[int] = []
        self.events: list[tuple[int, int]] = []  # (index, kind), not yet consumed
        self.state: tuple[bool, int, str] | None = None  # (moving, stroke start, cut before)
        self.cuts: list[_Cut] = []

    # -- feeding ---------------------------------------------------------------------------------------------
    def extend(self, t: np.ndarray, p: np.ndarray, f: np.ndarray, rows: np.ndarray) -> list[_Cut]:
        m = len(t)
        if m == 0:
            return []
        self._reserve(self.n + m)
        self.t[self.n : self.n + m] = t
        self.p[self.n : self.n + m] = p
        self.f[self.n : self.n + m] = f
        self.rows[self.n : self.n + m] = rows
        self.n += m
        return self._advance()

    def finish(self) -> list[_Cut]:
        self.finished = True
        return self._advance()

    def _reserve(self, size: int) -> None:
        cap = len(self.t)
        if size <= cap:
            return
        new = max(size, 2 * cap)
        for name, fill in (
            ("t", None),
            ("f", None),
            ("rows", None),
            ("restwin", False),
            ("rest", False),
            ("nb", np.nan),
            ("nf", np.nan),
            ("cos", np.nan),
        ):
            old = getattr(self, name)
            arr = np.empty(new, dtype=old.dtype) if fill is None else np.full(new, fill, dtype=old.dtype)
            arr[:cap] = old
            setattr(self, name, arr)
        for name, fill in (("p", None), ("fk", np.nan)):
            old = getattr(self, name)
            arr = np.empty((new, 3)) if fill is None else np.full((new, 3), fill)
            arr[:cap] = old
            setattr(self, name, arr)

    # -- features --------------------------------------------------------------------------------------------
    def _features(self) -> None:
        cfg, n = self.cfg, self.n
        k, kr = cfg.k, cfg.kr
        stop = n if self.finished else max(self.n_fk, n - k)
        if stop > self.n_fk:
            lo = self.n_fk
            full = min(stop, n - k)
            if full > lo:
                self.fk[lo:full] = _forward_slopes(self.t[lo : full + k], self.p[lo : full + k], k)
            self.n_fk = stop  # windows that cannot be completed (at the end of a finished run) stay NaN
            # speeds before/after each sample and the cosine of the angle between them (NaN without both)
            vf = self.fk[lo:stop]
            vb = np.full_like(vf, np.nan)
            first = max(lo, k)
            if stop > first:
                vb[first - lo :] = self.fk[first - k : stop - k]
            nb = np.sqrt(vb[:, 0] * vb[:, 0] + vb[:, 1] * vb[:, 1] + vb[:, 2] * vb[:, 2])
            nf = np.sqrt(vf[:, 0] * vf[:, 0] + vf[:, 1] * vf[:, 1] + vf[:, 2] * vf[:, 2])
            dot = vb[:, 0] * vf[:, 0] + vb[:, 1] * vf[:, 1] + vb[:, 2] * vf[:, 2]
            self.nb[lo:stop], self.nf[lo:stop] = nb, nf
            self.cos[lo:stop] = dot / np.maximum(nb * nf, 1e-12)
        stop = n if self.finished else max(self.n_rest, n - kr)
        if stop > self.n_rest:
            lo = self.n_rest
            full = min(stop, n - kr)
            if full > lo:
                slope = _forward_slopes(self.t[lo : full + kr], self.p[lo : full + kr], kr)
                spread = _forward_spread(self.p[lo : full + kr], kr)
                speed = np.sqrt(slope[:, 0] * slope[:, 0] + slope[:, 1] * slope[:, 1] + slope[:, 2] * slope[:, 2])
                self.restwin[lo:full] = (speed < cfg.params.rest_speed) & (spread < cfg.params.rest_spread)
            # a sample is at rest if a rest window [j, j + kr] covers it
            covered = np.zeros(stop - lo, dtype=bool)
            for d in range(kr + 1):
                first = max(lo, d)
                if stop > first:
                    covered[first - lo :] |= self.restwin[first - d : stop - d]
            self.rest[lo:stop] = covered
            self.n_rest = stop

    # -- events ----------------------------------------------------------------------------------------------
    def _advance(self) -> list[_Cut]:
        self._features()
        self._scan_rest()
        self._scan_turns()
        self._compute_pending()
        self._consume()
        return self._release()

    def _scan_rest(self) -> None:
        rest = self.rest
        for i in range(self.n_scan, self.n_rest):
            if rest[i] and (i == 0 or not rest[i - 1]):
                self.open_pause = i
                if i > 0:
                    self.pending_end.append(i)
            elif not rest[i] and i > 0 and rest[i - 1]:
                a = self.open_pause
                assert a is not None
                self.closed[a] = i - 1
                self.pending_start.append((a, i - 1))
                self.open_pause = None
        self.n_scan = self.n_rest
        if self.finished and self.open_pause is not None:
            self.closed[self.open_pause] = self.n - 1  # the run ends at rest: no stroke starts after this pause
            self.open_pause = None

    def _scan_turns(self) -> None:
        k = self.cfg.k
        lo = self.n_turn
        stop = self.n if self.finished else min(self.n_fk - k, self.n_rest)
        if stop <= lo:
            return
        cos = self.cos[lo:stop]
        cand = ~self.rest[lo:stop] & (cos < self.cfg.cos_turn)
        cand &= np.minimum(self.nb[lo:stop], self.nf[lo:stop]) >= self.cfg.params.rest_speed
        if cand.any():
            # the angle peaks here: -cos at least that of the k samples before, more than that of the k after
            top = min(self.n, stop + k)
            base = max(0, lo - k)
            d = -self.cos[base:top]
            d[np.isnan(d)] = -np.inf
            for j in (lo + np.flatnonzero(cand)).tolist():
                here = d[j - base]
                if (d[max(0, j - k) - base : j - base] <= here).all() and (
                    d[j + 1 - base : min(top, j + k + 1) - base] < here
                ).all():
                    self.pending_turn.append(j)
        self.n_turn = stop

    def _compute_pending(self) -> None:
        cfg, n, fin = self.cfg, self.n, self.finished
        k, kr, w, span = cfg.k, cfg.kr, cfg.w, cfg.span
        inf = 1 << 60
        still: list[int] = []
        for a in self.pending_end:
            b = self.closed.get(a)
            if b is None and not fin and self.n_rest <= a + k + span + kr + 1:
                still.append(a)
                continue
            b_eff = inf if b is None else b
            size = n if fin else inf
            lo_c = max(1, max(0, a - 2) - span)
            hi_c = min(size - 2, min(b_eff, a + k) + span)
            lo_f = max(0, lo_c - w)
            hi_f = min(size - 1, hi_c + kr)
            hi_c = min(hi_c, max(lo_c, b_eff - 1))
            hi_f = min(hi_f, max(hi_c + 1, b_eff - 1))
            if not fin and hi_f >= n:
                still.append(a)
                continue
            if hi_c >= lo_c and hi_f > lo_f:
                self.events.append((_best_break(self.t, self.p, lo_c, hi_c, lo_f, hi_f, _END), _END))
        self.pending_end = still
        waiting: list[tuple[int, int]] = []
        for a, b in self.pending_start:
            size = n if fin else inf
            lo_c = max(1, max(a, b - k) - span)
            hi_c = min(size - 2, min(size - 1, b + 2) + span)
            lo_f = max(0, lo_c - kr)
            hi_f = min(size - 1, hi_c + w)
            lo_c = max(lo_c, min(hi_c, a + 1))
            lo_f = max(lo_f, min(lo_c - 1, a + 1))
            if not fin and hi_f >= n:
                waiting.append((a, b))
                continue
            if hi_c >= lo_c and hi_f > lo_f:
                self.events.append((_best_break(self.t, self.p, lo_c, hi_c, lo_f, hi_f, _START), _START))
        self.pending_start = waiting
        turns: list[int] = []
        for j in self.pending_turn:
            size = n if fin else inf
            lo_c, hi_c = max(1, j - span), min(size - 2, j + span)
            lo_f, hi_f = max(0, lo_c - w), min(size - 1, hi_c + w)
            if not fin and hi_f >= n:
                turns.append(j)
                continue
            if hi_c >= lo_c and hi_f > lo_f:
                self.events.append((_best_break(self.t, self.p, lo_c, hi_c, lo_f, hi_f, _TURN), _TURN))
        self.pending_turn = turns

    def _frontier(self) -> int:
        """No event not yet computed can fall on a sample before this one."""
        if self.finished:
            return 1 << 60
        k, span = self.cfg.k, self.cfg.span
        bounds = [self.n_rest - 2 - span, self.n_turn - span]
        bounds += [a - 2 - span for a in self.pending_end]
        bounds += [max(a, b - k) - span for a, b in self.pending_start]
        bounds += [j - span for j in self.pending_turn]
        if self.open_pause is not None:
            bounds.append(max(self.open_pause, self.n_rest - 1 - k) - span)
        return max(0, min(bounds))

    def _consume(self) -> None:
        if self.state is None:
            if self.n_rest == 0:
                return
            self.state = (not bool(self.rest[0]), 0, self.first_cut)
        frontier = self._frontier()
        ready = sorted(e for e in self.events if e[0] < frontier)
        if not ready:
            return
        self.events = [e for e in self.events if e[0] >= frontier]
        moving, s0, before = self.state
        for index, kind in ready:
            if kind == _END:
                if moving:
                    self._cut(s0, index, before, CUT_PAUSE)
                moving = False
            elif kind == _START:
                if moving and index > s0:
                    self._cut(s0, index, before, CUT_PAUSE)
                moving, s0, before = True, index, CUT_PAUSE
            else:
                if moving:
                    self._cut(s0, index, before, CUT_TURN)
                moving, s0, before = True, index, CUT_TURN
        self.state = (moving, s0, before)

    def close_run(self, cut_after: str) -> None:
        """After finish(): the stroke still open at the end of the run ends there."""
        assert self.finished
        if self.state is None:
            self.state = (not bool(self.rest[0]), 0, self.first_cut) if self.n else (False, 0, self.first_cut)
        moving, s0, before = self.state
        if moving and self.n:
            self._cut(s0, self.n - 1, before, cut_after)
        self.state = (False, self.n, cut_after)

    def _cut(self, start: int, end: int, before: str, after: str) -> None:
        prm = self.cfg.params
        if end - start + 1 < prm.min_samples or self.t[end] - self.t[start] < prm.min_duration:
            return
        chord = self.p[end] - self.p[start]
        if math.sqrt(float(chord @ chord)) < prm.min_distance:
            return
        self.cuts.append(_Cut(start, end, before, after))

    def _release(self) -> list[_Cut]:
        """Cuts whose metric samples (one beyond the stroke) are all here."""
        out = [c for c in self.cuts if self.finished or c.end + 1 < self.n]
        self.cuts = [c for c in self.cuts if not (self.finished or c.end + 1 < self.n)]
        return out

    def metrics(self, cut: _Cut) -> dict[str, float]:
        lo, hi = max(0, cut.start - 1), min(self.n - 1, cut.end + 1)
        force = self.f[lo : hi + 1] if not np.isnan(self.f[lo]) else None
        return stroke_metrics(
            self.t[lo : hi + 1],
            self.p[lo : hi + 1],
            force,
            cut.start - lo,
            cut.end - lo,
            smoothing=self.cfg.m,
            noise=self.cfg.params.sensor_noise,
        )


# --------------------------------------------------------------------------------------------------------------
# Sessions and runs: the batch and the stream
# --------------------------------------------------------------------------------------------------------------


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
        if not (isinstance(sample_rate, (int, float)) and math.isfinite(sample_rate) and sample_rate > 0):
            raise InputError(f"sample_rate={sample_rate!r} must be a positive number of samples per second (Hz).")
        self.params = params or SegmentationParams()
        self.cfg = _Resolved.of(self.params, 1.0 / sample_rate)
        self.has_force, self.has_drill, self.name = has_force, has_drill, name
        self.row = 0
        self._key: tuple[str | None, str | None] | None = None
        self._seen: set[tuple[str | None, str | None]] = set()
        self._last_time: float | None = None
        self._engine: _RunEngine | None = None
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
                self._engine = _RunEngine(self.cfg, reason)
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
        cuts += engine._release()
        self._engine = None
        return self._emit(cuts, engine)

    def _emit(self, cuts: list[_Cut], engine: _RunEngine | None = None) -> list[SegmentedStroke]:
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
    rate = log.sample_rate if sample_rate is None else sample_rate
    if not (isinstance(rate, (int, float)) and math.isfinite(rate) and rate > 0):
        raise InputError(
            f"{quote(log.name)}: cannot tell the sample rate (fewer than two samples per session); give sample_rate."
        )
    cfg = _Resolved.of(params, 1.0 / rate)
    strokes: list[SegmentedStroke] = []
    for span in log.sessions:
        number = 0
        for lo, hi, before, after in _runs(log, span, params.max_gap):
            engine = _RunEngine(cfg, before)
            force = log.force[lo:hi] if log.force is not None else np.full(hi - lo, np.nan)
            cuts = engine.extend(log.time[lo:hi], log.position[lo:hi], force, np.arange(lo, hi))
            cuts += engine.finish()
            engine.close_run(after)
            cuts += engine._release()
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
