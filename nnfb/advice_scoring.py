"""What the advice selection rates a candidate stroke with: the network's calibrated margins and the experts'
profile (quantile table, median, IQR, typicality). Numpy only, in scaled units; :mod:`nnfb.advice` chooses with
them and re-exports these names.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

# Network._bases keeps the hidden layer of the last strokes rated while it and their copy take at most this many
# float32 values (32 MB).
_KEPT_FLOATS = 1 << 23
# Normal scores are clipped at the 0.5th/99.5th percentile: beyond the experts' extremes, all values are atypical.
_Z_CLIP = 0.005


def ndtri(p: np.ndarray) -> np.ndarray:
    """The standard normal quantile function (Acklam's rational approximation, relative error < 1.2e-9): numpy
    only, so that rating a stroke never imports scipy."""
    p = np.asarray(p, dtype=np.float64)
    a = (
        -3.969683028665376e01,
        2.209460984245205e02,
        -2.759285104469687e02,
        1.383577518672690e02,
        -3.066479806614716e01,
        2.506628277459239e00,
    )
    b = (
        -5.447609879822406e01,
        1.615858368580409e02,
        -1.556989798598866e02,
        6.680131188771972e01,
        -1.328068155288572e01,
    )
    c = (
        -7.784894002430293e-03,
        -3.223964580411365e-01,
        -2.400758277161838e00,
        -2.549732539343734e00,
        4.374664141464968e00,
        2.938163982698783e00,
    )
    d = (7.784695709041462e-03, 3.224671290700398e-01, 2.445134137142996e00, 3.754408661907416e00)
    low, high = 0.02425, 1 - 0.02425
    out = np.empty_like(p)
    q = np.sqrt(-2 * np.log(np.where(p < low, p, 0.5)))
    tail_low = (((((c[0] * q + c[1]) * q + c[2]) * q + c[3]) * q + c[4]) * q + c[5]) / (
        (((d[0] * q + d[1]) * q + d[2]) * q + d[3]) * q + 1
    )
    q = np.sqrt(-2 * np.log(np.where(p > high, 1 - p, 0.5)))
    tail_high = -(((((c[0] * q + c[1]) * q + c[2]) * q + c[3]) * q + c[4]) * q + c[5]) / (
        (((d[0] * q + d[1]) * q + d[2]) * q + d[3]) * q + 1
    )
    q = p - 0.5
    r = q * q
    central = (
        (((((a[0] * r + a[1]) * r + a[2]) * r + a[3]) * r + a[4]) * r + a[5])
        * q
        / (((((b[0] * r + b[1]) * r + b[2]) * r + b[3]) * r + b[4]) * r + 1)
    )
    out = np.where(p < low, tail_low, np.where(p > high, tail_high, central))
    return out


@dataclass(frozen=True, eq=False)
class ExpertProfile:
    """What the selection knows about experts, in scaled units: the quantile table (L, m), median and IQR (m,)."""

    quantiles: np.ndarray
    iqr: np.ndarray
    median: np.ndarray

    @classmethod
    def from_table(cls, table_scaled: np.ndarray) -> ExpertProfile:
        table = np.asarray(table_scaled, dtype=np.float64)
        levels = np.linspace(0, 1, table.shape[0])

        def at(q: float) -> np.ndarray:
            return np.array([np.interp(q, levels, table[:, j]) for j in range(table.shape[1])])

        # A metric experts barely vary gets 1/100 of their whole range as its unit, never zero.
        iqr = np.maximum(at(0.75) - at(0.25), 0.01 * np.maximum(table[-1] - table[0], 1e-6))
        return cls(table, iqr, at(0.5))

    def typicality_of(self, values: np.ndarray, cols: Sequence[int]) -> np.ndarray:
        """−z²/2 of ``values`` whose last axis holds the columns ``cols`` (in that order)."""
        values = np.asarray(values, dtype=np.float64)
        levels = np.linspace(0, 1, self.quantiles.shape[0])
        u = np.empty(values.shape)
        for k, j in enumerate(cols):
            column = self.quantiles[:, j]
            u[..., k] = np.interp(values[..., k], column, levels)
            if not np.all(np.diff(column) > 0):
                # Tied quantiles (a value many experts share: a count, a setting every expert uses): the value
                # sits in the middle of its levels, not at their top (every expert at 3 makes 3 typical, z = 0).
                u[..., k] = 0.5 * (u[..., k] + np.interp(-values[..., k], -column[::-1], levels[::-1]))
        # One normal-score call for every column: its cost is mostly per call, not per value.
        return -0.5 * ndtri(np.clip(u, _Z_CLIP, 1 - _Z_CLIP)) ** 2


# The strokes a Network rates at once (its methods' ``chunk``): a stroke's float32 products are those of its chunk.
RATING_CHUNK = 512


class Network:
    """Margins of candidate strokes from a two-layer ReLU network's weights (float32 arithmetic for ranking)."""

    def __init__(self, W1: np.ndarray, b1: np.ndarray, w: np.ndarray, c: float, temperature: float = 1.0) -> None:
        self.W1T = np.ascontiguousarray(np.asarray(W1, dtype=np.float32).T)  # (m, H)
        self.b1 = np.asarray(b1, dtype=np.float32)
        self.w = np.asarray(w, dtype=np.float32)
        self.c = float(c)
        self.temperature = float(temperature)
        # The strokes rated last and their hidden pre-activations, a chunk at a time (see _bases).
        self._rated: tuple[np.ndarray, int, list[np.ndarray]] | None = None

    def _bases(self, x0_32: np.ndarray, chunk: int) -> list[np.ndarray]:
        """The hidden pre-activations ``x0 · W1ᵀ + b1`` of strokes ``x0`` (float32), one (r, H) array per chunk of
        ``chunk`` strokes. The selection rates the same strokes once per metric it tries: computed for each of
        them, these products made its cost grow with the square of the metric count (m products of n·m·H). They are
        kept for the last strokes rated (compared by value, so an array changed in place is rated afresh; the
        comparison costs n·m, the product n·m·H), unless they would take more than 32 MB."""
        rated = self._rated
        if rated is not None and rated[1] == chunk and np.array_equal(rated[0], x0_32):
            return rated[2]
        bases = [x0_32[start : start + chunk] @ self.W1T + self.b1 for start in range(0, len(x0_32), chunk)]
        if x0_32.size + len(x0_32) * self.W1T.shape[1] <= _KEPT_FLOATS:
            self._rated = (x0_32.copy(), chunk, bases)
        return bases

    def margins(
        self, x0: np.ndarray, candidates: np.ndarray, cols: Sequence[int] | None = None, chunk: int = RATING_CHUNK
    ) -> np.ndarray:
        """Calibrated margins of ``candidates`` (K, n, m) of strokes ``x0`` (n, m): shape (K, n).

        ``cols`` lists the only columns in which candidates may differ from ``x0``: a change of c columns moves
        the hidden pre-activations along c rows of W1, so a candidate costs (c + 1)·H operations, not (m + 1)·H.
        """
        m = candidates.shape[2]
        cols = list(range(m)) if cols is None else list(cols)
        return self.margins_at(x0, cols, candidates[:, :, cols], chunk)

    def margins_at(
        self, x0: np.ndarray, cols: Sequence[int], values: np.ndarray, chunk: int = RATING_CHUNK
    ) -> np.ndarray:
        """Calibrated margins (K, n) of candidates that are strokes ``x0`` (n, m) with columns ``cols`` set to
        ``values`` (K, n, len(cols)): the candidates' other columns are never built."""
        K, n = values.shape[:2]
        cols = list(cols)
        out = np.empty((K, n), dtype=np.float64)
        bases = self._bases(np.asarray(x0, dtype=np.float32), chunk)
        for start in range(0, n, chunk):
            rows = slice(start, start + chunk)
            base = bases[start // chunk]  # (r, H)
            if not cols:
                pre = np.repeat(base[None], K, axis=0)  # (K, r, H)
            for k, j in enumerate(cols):
                delta = (values[:, rows, k] - x0[None, rows, j]).astype(np.float32)  # (K, r)
                if k == 0:
                    # base + δ·W1[j] in one pass (addition commutes exactly: the same numbers as adding to a copy)
                    pre = delta[..., None] * self.W1T[j][None, None, :]
                    pre += base[None]
                else:
                    pre += delta[..., None] * self.W1T[j][None, None, :]
            np.maximum(pre, 0.0, out=pre)
            out[:, rows] = pre @ self.w + self.c
        return out / self.temperature

    def margins_of_slots(
        self, x0: np.ndarray, cols: np.ndarray, values: np.ndarray, chunk: int = RATING_CHUNK, floats: int = 1 << 22
    ) -> np.ndarray:
        """Calibrated margins (K, n) of candidates that differ from strokes ``x0`` (n, m) only in their own few
        columns: candidate k of stroke i has ``values[k, i, s]`` in column ``cols[k, i, s]`` (K, n, S; ascending
        along s, −1 for an unused slot). The same arithmetic as :meth:`margins` with every column listed (a
        column a candidate leaves alone adds exactly 0), at (S + 1)·H operations a candidate; candidates are
        rated ``floats`` hidden values at a time, so memory does not grow with K."""
        K, n, S = cols.shape
        out = np.empty((K, n), dtype=np.float64)
        bases = self._bases(np.asarray(x0, dtype=np.float32), chunk)
        H = self.W1T.shape[1]
        for start in range(0, n, chunk):
            rows = slice(start, start + chunk)
            base = bases[start // chunk]  # (r, H)
            r = base.shape[0]
            step = max(1, floats // max(r * H, 1))
            x0_rows = np.asarray(x0[rows], dtype=np.float64)
            at = np.arange(r)[None, :, None]
            for k0 in range(0, K, step):
                c = cols[k0 : k0 + step, rows]
                used = c >= 0
                safe = np.where(used, c, 0)
                delta = np.where(used, values[k0 : k0 + step, rows] - x0_rows[at, safe], 0.0).astype(np.float32)
                if S == 0:
                    pre = np.repeat(base[None], c.shape[0], axis=0)
                for s in range(S):
                    if s == 0:
                        pre = delta[..., s, None] * self.W1T[safe[..., s]]
                        pre += base[None]
                    else:
                        pre += delta[..., s, None] * self.W1T[safe[..., s]]
                np.maximum(pre, 0.0, out=pre)
                out[k0 : k0 + step, rows] = pre @ self.w + self.c
        return out / self.temperature

    def margin(self, X: np.ndarray) -> np.ndarray:
        """Calibrated margins of strokes ``X`` (n, m)."""
        return self.margins(X, np.asarray(X)[None], cols=[])[0]


def log_confidence(margin: np.ndarray) -> np.ndarray:
    """log H for a calibrated margin, overflow-free."""
    return -np.logaddexp(0.0, -margin)


def confidence(margin: np.ndarray) -> np.ndarray:
    """H for a calibrated margin (the logistic function, overflow-free)."""
    return 0.5 * (1.0 + np.tanh(0.5 * np.asarray(margin, dtype=np.float64)))


def drivers(network: Network, x: np.ndarray, profile: ExpertProfile) -> np.ndarray:
    """Why each stroke is novice: the confidence gained by moving each metric alone to the experts' median.

    Shape (n, m), in probability units (H after − H before); frozen and derived metrics are included — that is
    how an educator learns a stroke cannot be fixed without them.
    """
    n, m = x.shape
    cands = np.repeat(x[None], m, axis=0)
    for j in range(m):
        cands[j, :, j] = profile.median[j]
    p = confidence(network.margins(x, cands))  # (m, n)
    p0 = confidence(network.margin(x))
    return (p - p0[None]).T


__all__ = ["ExpertProfile", "Network", "confidence", "drivers", "log_confidence", "ndtri"]
