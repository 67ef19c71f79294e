"""The incremental engine that segments one run (consecutive samples, drill on, no gap), fed samples in order in
chunks of any size; both the batch and the stream of :mod:`nnfb.trajectory.segment` run it.

It keeps the run's samples and, as they arrive, the windowed features (velocities, rest windows), the rest and turn
events located to the sample (:mod:`nnfb.trajectory.kernels`), and the strokes between them (:class:`Cut`). A
stroke is released once the samples its metrics need are there; every quantity comes from a fixed window, so the
strokes do not depend on how the samples were chunked.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from nnfb.trajectory.kernels import END, START, TURN, best_break, forward_slopes, forward_spread
from nnfb.trajectory.metrics import stroke_metrics
from nnfb.trajectory.windows import SampleWindows

# Why a stroke starts or ends where it does.
CUT_PAUSE, CUT_TURN, CUT_DRILL, CUT_GAP, CUT_SESSION = "pause", "turn", "drill", "gap", "session"


@dataclass
class Cut:
    """A stroke found by the state machine, waiting for the samples its metrics need."""

    start: int
    end: int
    before: str
    after: str


class RunEngine:
    """Segments one run, fed samples in order in chunks of any size; yields strokes as soon as they are decided."""

    def __init__(self, cfg: SampleWindows, cut_before: str) -> None:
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
        self.cuts: list[Cut] = []

    # -- feeding ---------------------------------------------------------------------------------------------
    def extend(self, t: np.ndarray, p: np.ndarray, f: np.ndarray, rows: np.ndarray) -> list[Cut]:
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

    def finish(self) -> list[Cut]:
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
                self.fk[lo:full] = forward_slopes(self.t[lo : full + k], self.p[lo : full + k], k)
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
                slope = forward_slopes(self.t[lo : full + kr], self.p[lo : full + kr], kr)
                spread = forward_spread(self.p[lo : full + kr], kr)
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
    def _advance(self) -> list[Cut]:
        self._features()
        self._scan_rest()
        self._scan_turns()
        self._compute_pending()
        self._consume()
        return self.release()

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
        size = n if fin else inf
        still: list[int] = []
        for a in self.pending_end:
            b = self.closed.get(a)
            if b is None and not fin and self.n_rest <= a + k + span + kr + 1:
                still.append(a)
                continue
            b_eff = inf if b is None else b
            lo_c = max(1, max(0, a - 2) - span)
            hi_c = min(size - 2, min(b_eff, a + k) + span)
            lo_f = max(0, lo_c - w)
            hi_f = min(size - 1, hi_c + kr)
            hi_c = min(hi_c, max(lo_c, b_eff - 1))
            hi_f = min(hi_f, max(hi_c + 1, b_eff - 1))
            if not self._locate(lo_c, hi_c, lo_f, hi_f, END):
                still.append(a)
        self.pending_end = still
        waiting: list[tuple[int, int]] = []
        for a, b in self.pending_start:
            lo_c = max(1, max(a, b - k) - span)
            hi_c = min(size - 2, min(size - 1, b + 2) + span)
            lo_f = max(0, lo_c - kr)
            hi_f = min(size - 1, hi_c + w)
            lo_c = max(lo_c, min(hi_c, a + 1))
            lo_f = max(lo_f, min(lo_c - 1, a + 1))
            if not self._locate(lo_c, hi_c, lo_f, hi_f, START):
                waiting.append((a, b))
        self.pending_start = waiting
        turns: list[int] = []
        for j in self.pending_turn:
            lo_c, hi_c = max(1, j - span), min(size - 2, j + span)
            lo_f, hi_f = max(0, lo_c - w), min(size - 1, hi_c + w)
            if not self._locate(lo_c, hi_c, lo_f, hi_f, TURN):
                turns.append(j)
        self.pending_turn = turns

    def _locate(self, lo_c: int, hi_c: int, lo_f: int, hi_f: int, kind: int) -> bool:
        """Add the ``kind`` event best placed among the candidates ``lo_c..hi_c`` (fitted on ``lo_f..hi_f``), or none
        where the windows are empty; False, adding nothing, while the fit's samples have not all arrived."""
        if not self.finished and hi_f >= self.n:
            return False
        if hi_c >= lo_c and hi_f > lo_f:
            self.events.append((best_break(self.t, self.p, lo_c, hi_c, lo_f, hi_f, kind), kind))
        return True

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
            if kind == END:
                if moving:
                    self._cut(s0, index, before, CUT_PAUSE)
                moving = False
            elif kind == START:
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
        self.cuts.append(Cut(start, end, before, after))

    def release(self) -> list[Cut]:
        """Cuts whose metric samples (one beyond the stroke) are all here."""
        out = [c for c in self.cuts if self.finished or c.end + 1 < self.n]
        self.cuts = [c for c in self.cuts if not (self.finished or c.end + 1 < self.n)]
        return out

    def metrics(self, cut: Cut) -> dict[str, float]:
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
