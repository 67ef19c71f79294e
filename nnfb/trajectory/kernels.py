"""The least-squares kernels of the segmentation: velocity and spread over a window of samples, and the best break
(end, start or turn of a stroke) near a coarse position.

Each value depends only on a fixed window of samples, accumulated in a fixed order, so computing it over a whole
run or over a short slice gives the same float (the batch/stream equality of :mod:`nnfb.trajectory.segment` rests
on this).
"""

from __future__ import annotations

import numpy as np

END, TURN, START = 0, 1, 2  # event kinds; also their order when two fall on the same sample


def forward_slopes(t: np.ndarray, p: np.ndarray, k: int) -> np.ndarray:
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


def forward_spread(p: np.ndarray, k: int) -> np.ndarray:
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


def best_break(t: np.ndarray, p: np.ndarray, lo_c: int, hi_c: int, lo_f: int, hi_f: int, kind: int) -> int:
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
    if kind == TURN:
        design = np.stack([ones, np.where(before, tau, 0.0), np.where(after, tau, 0.0)], axis=2)  # (C, W, 3)
    else:
        moving = before if kind == END else after
        design = np.stack([ones, np.where(moving, tau, 0.0)], axis=2)  # (C, W, 2)
    gram = np.einsum("cwi,cwj->cij", design, design)
    rhs = np.einsum("cwi,wd->cid", design, pw)  # (C, P, 3)
    coef = np.linalg.solve(gram + 1e-12 * np.eye(gram.shape[1]), rhs)
    fitted = np.einsum("cwi,cid->cwd", design, coef)
    sse = ((pw[None, :, :] - fitted) ** 2).sum(axis=(1, 2))
    return int(cands[int(np.argmin(sse))])
