"""Does a session look like the strokes a model was trained on? A check against a model from another procedure.

Two procedures can share feature names and ranges (a tympanotomy's strokes lie inside a mastoidectomy's ranges),
so a range check cannot tell them apart, and a stroke-level likelihood cannot either: the other procedure's strokes
fall where one procedure's hesitant novices are dense, and a held-out participant's personal style lowers the
likelihood more than the procedure does (measured: see ``benchmarks/measure_shift.py``). What differs is the
*session*: the joint shape of its strokes. So the model is of sessions, built from the training strokes:

1. Every stroke is mapped feature by feature to normal scores ``z`` through the training strokes' quantile table
   (101 levels, all strokes; skewed and bounded features become comparable), and to ``phi = [z, z²]``: per session
   the mean of ``phi`` holds each feature's typical level and spread.
2. A session of ``n`` strokes has mean ``phi`` ~ N(mean, between + within / n): ``between`` is how much training
   sessions differ (participants' styles, expert and novice), ``within`` the strokes' spread inside a session.
   Its score is the squared Mahalanobis distance of its mean from ``mean`` under that covariance.
3. The threshold is calibrated at training on the training participants' own sessions, each held out: for each
   participant, the model is fitted on the others and that participant's sessions are scored; the threshold is
   the largest such score (:data:`THRESHOLD_QUANTILE`), so no training participant's held-out session warns —
   and never less than the 99.9th percentile of chi-square with 2m degrees of freedom (what a session drawn from
   the training distribution itself would exceed once in a thousand), so that few training sessions do not make
   it jumpy.
4. A session warns only when it is that far *and* at least one of its strokes lies where no training stroke is:
   outside the region that holds 99.9 % of the training strokes' normal scores (a normal distribution with the
   training sessions' mean and the between- plus within-session covariance of ``z``; :data:`OUTSIDE_LEVEL`).
   Why: a session can be far from every training session without a single unfamiliar stroke — a selection of
   ordinary ones, such as 20 textbook expert strokes, all further on the experts' side than any expert session's
   level. Its ``z²`` then exceeds what the training sessions' covariance expects at that level (a level beyond
   theirs raises ``z²`` as its square), and the distance alone warned ("distance 302; … at most 118" on the
   dashboard's mastoidectomy model); nothing in it is another procedure's. Another procedure brings strokes of its
   own: every tympanotomy session the distance flags has some outside that region (measured: the same 85 % of
   them with or without this condition, and 99 % of mastoidectomy sessions against a tympanotomy model; held-out
   sessions of the model's own procedure: 1 false alarm of 5 before, 0 after, with E01 and N08 held out).

Arrays only (numpy; fitting also uses scipy's chi-square quantile): the fitted :class:`StrokeDistribution` is stored in a
bundle's ``metadata.json`` as ``stroke_distribution`` and checked when loaded (:mod:`nnfb.bundle.checks`).
"""

from __future__ import annotations

import functools
import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from nnfb.text import names_text, quote

METHOD = "session-moments"
LEVELS = np.round(np.linspace(0.0, 1.0, 101), 2)
MAX_FEATURES = 32  # phi has 2m entries and its covariances (2m)² each: beyond this the check is not fitted
MIN_PARTICIPANTS = 3  # the calibration holds out participants: fewer cannot say what another one looks like
MIN_STROKES = 20  # a session with fewer strokes is not checked (its mean says too little)
THRESHOLD_QUANTILE = 1.0  # of the held-out sessions' scores
FLOOR_LEVEL = 0.999  # the threshold is at least this quantile of chi-square (2m degrees of freedom)
OUTSIDE_LEVEL = 0.999  # a stroke outside the region holding this share of the training strokes is unfamiliar
_CLIP = 1e-3  # normal scores are clipped at ±3.09 (a level outside the training range is "beyond the last one")
_RIDGE = 1e-4  # added to every covariance's diagonal (a constant feature has none of its own)
WARNING = (
    "This session's strokes do not look like the ones the model was trained on ({detail}); its advice may not "
    "apply — train on this procedure's data."
)


@dataclass(frozen=True, eq=False)
class StrokeDistribution:
    """The training sessions' distribution (see the module): quantile table (101, m) in original units, and the
    mean (2m,) and covariances ``between``, ``within`` (2m, 2m) of a session's mean ``phi``; ``threshold`` the
    calibrated score above which a session warns; ``calibration`` how it was found."""

    quantiles: np.ndarray
    mean: np.ndarray
    between: np.ndarray
    within: np.ndarray
    threshold: float
    calibration: dict[str, Any] = field(default_factory=dict)

    @property
    def n_features(self) -> int:
        return int(self.quantiles.shape[1])

    def score(self, X: np.ndarray) -> float:
        """The squared Mahalanobis distance of the strokes ``X`` (n, m; original units), taken as one session, from
        the training sessions."""
        phi = _phi(self.quantiles, np.asarray(X, dtype=np.float64))
        # Scored as a session of at most the training sessions' typical length: the threshold was calibrated at
        # that length, and a longer session's smaller sampling noise must not make style differences look larger.
        n = min(len(phi), int(self.calibration.get("session_strokes", len(phi))))
        return _distance(phi.mean(axis=0), n, self.mean, self.between, self.within)

    def strokes_outside(self, X: np.ndarray) -> int:
        """How many strokes of ``X`` (n, m; original units) lie where no training stroke is: their normal scores
        outside the region that holds :data:`OUTSIDE_LEVEL` of the training strokes' (see the module, step 4)."""
        m = self.n_features
        z = _normal_scores(self.quantiles, np.asarray(X, dtype=np.float64))
        cov = self.between[:m, :m] + self.within[:m, :m] + _RIDGE * np.eye(m)
        d = z - self.mean[:m]
        squared = np.einsum("ij,ij->i", d, np.linalg.solve(cov, d.T).T)
        return int(np.count_nonzero(squared > chi2_quantile(OUTSIDE_LEVEL, m)))

    def flags(self, X: np.ndarray) -> bool:
        """Whether the strokes ``X``, as one session, look like another procedure's: further from the training
        sessions than :attr:`threshold`, with at least one stroke where no training stroke is (the module, step 4)."""
        return self.score(X) > self.threshold and self.strokes_outside(X) > 0

    def to_dict(self) -> dict[str, Any]:
        return {
            "method": METHOD,
            "quantiles": self.quantiles.tolist(),
            "mean": self.mean.tolist(),
            "between": self.between.tolist(),
            "within": self.within.tolist(),
            "threshold": float(self.threshold),
            "calibration": dict(self.calibration),
        }


_A = (-3.969683028665376e01, 2.209460984245205e02, -2.759285104469687e02, 1.383577518672690e02,
      -3.066479806614716e01, 2.506628277459239e00)  # fmt: skip
_B = (-5.447609879822406e01, 1.615858368580409e02, -1.556989798598866e02, 6.680131188771972e01,
      -1.328068155288572e01)  # fmt: skip
_C = (-7.784894002430293e-03, -3.223964580411365e-01, -2.400758277161838e00, -2.549732539343734e00,
      4.374664141464968e00, 2.938163982698783e00)  # fmt: skip
_D = (7.784695709041462e-03, 3.224671290700398e-01, 2.445134137142996e00, 3.754408661907416e00)


def _poly(coefficients: Sequence[float], x: np.ndarray) -> np.ndarray:
    out = np.zeros_like(x)
    for c in coefficients:
        out = out * x + c
    return out


@functools.lru_cache(maxsize=256)
def chi2_quantile(p: float, dof: int) -> float:
    """The ``p`` quantile of chi-square with ``dof`` degrees of freedom, exactly (to float precision).

    The distribution function has a closed form for whole degrees of freedom — P(χ² ≤ x) = P(Poisson(x / 2) ≥ k)
    for 2k of them, erf(√(x/2)) minus a finite sum for 2k + 1 — so bisection on it needs nothing but numpy and
    ``math.erf``: training would otherwise import scipy.stats (half a second) only for this number.
    """
    if not 0.0 < p < 1.0 or dof < 1:
        raise ValueError(f"chi2_quantile needs 0 < p < 1 and dof >= 1, got {p}, {dof}.")
    half_dof, odd = divmod(dof, 2)
    i = np.arange(half_dof)
    if odd:  # log of x^(i + 1/2) / Γ(i + 3/2) without x: -log Γ(i + 3/2)
        log_gammas = np.array([math.lgamma(k + 1.5) for k in range(half_dof)])
    else:
        log_gammas = np.array([math.lgamma(k + 1.0) for k in range(half_dof)])

    def below(x: float) -> float:
        lam = x / 2.0
        if lam <= 0:
            return 0.0
        if not odd:  # 1 - P(Poisson(lam) < half_dof)
            return 1.0 - float(np.exp(i * np.log(lam) - lam - log_gammas).sum())
        # P(χ²_{2k+1} ≤ x) = erf(√lam) - e^-lam Σ_{i<k} lam^(i+1/2) / Γ(i + 3/2)
        return math.erf(math.sqrt(lam)) - float(np.exp((i + 0.5) * np.log(lam) - lam - log_gammas).sum())

    lo, hi = 0.0, 2.0 * max(half_dof, 1)
    while below(hi) < p:
        hi *= 2.0
    for _ in range(200):
        mid = (lo + hi) / 2.0
        if mid in (lo, hi):
            break
        lo, hi = (mid, hi) if below(mid) < p else (lo, mid)
    return (lo + hi) / 2.0


def ndtri(p: np.ndarray) -> np.ndarray:
    """The standard normal quantile of ``p`` in (0, 1) (Acklam's rational approximation, relative error below
    1.2e-9): numpy only, so that rating a session never imports scipy."""
    p = np.asarray(p, dtype=np.float64)
    low = np.minimum(p, 1.0 - p)
    tail = low < 0.02425
    q = p - 0.5
    r = q * q
    central = _poly(_A, r) * q / (_poly(_B, r) * r + 1.0)
    t = np.sqrt(-2.0 * np.log(np.where(tail, low, 0.5)))
    outer = _poly(_C, t) / (_poly(_D, t) * t + 1.0)
    return np.where(tail, np.where(p < 0.5, outer, -outer), central)


def _normal_scores(quantiles: np.ndarray, X: np.ndarray) -> np.ndarray:
    u = np.empty_like(X, dtype=np.float64)
    for j in range(X.shape[1]):
        values, inverse = np.unique(quantiles[:, j], return_inverse=True)
        if len(values) == 1:  # a constant feature: its own value is the middle, any other one an extreme
            u[:, j] = np.where(X[:, j] == values[0], 0.5, np.where(X[:, j] < values[0], 0.0, 1.0))
            continue
        levels = np.bincount(inverse, LEVELS) / np.bincount(inverse)  # tied quantiles: their mean level
        u[:, j] = np.interp(X[:, j], values, levels)
    return ndtri(np.clip(u, _CLIP, 1.0 - _CLIP))


def _phi(quantiles: np.ndarray, X: np.ndarray) -> np.ndarray:
    z = _normal_scores(quantiles, X)
    return np.hstack([z, z * z])


def _distance(v: np.ndarray, n: int, mean: np.ndarray, between: np.ndarray, within: np.ndarray) -> float:
    cov = between + within / max(n, 1) + _RIDGE * np.eye(len(mean))
    d = v - mean
    return float(d @ np.linalg.solve(cov, d))


def _codes(keys: Sequence[Any] | np.ndarray) -> np.ndarray:
    _, codes = np.unique(np.asarray([str(k) for k in keys], dtype=object), return_inverse=True)
    return codes.astype(np.intp)


def _moments(phi: np.ndarray, codes: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Per-session means (S, d) and sizes, the mean of the means, and the pooled within-session covariance."""
    _, codes = np.unique(codes, return_inverse=True)
    sizes = np.bincount(codes).astype(np.float64)
    sums = np.zeros((len(sizes), phi.shape[1]))
    np.add.at(sums, codes, phi)
    means = sums / sizes[:, None]
    scatter = phi.T @ phi - (means * sizes[:, None]).T @ means
    within = scatter / max(len(phi) - len(sizes), 1)
    return means, sizes, means.mean(axis=0), (within + within.T) / 2


def _between(means: np.ndarray, sizes: np.ndarray, within: np.ndarray) -> np.ndarray:
    """How much sessions' means differ beyond what their strokes' spread explains (positive semi-definite)."""
    raw = np.cov(means.T, ddof=1) - within * float(np.mean(1.0 / sizes))
    raw = (raw + raw.T) / 2
    values, vectors = np.linalg.eigh(raw)
    return (vectors * np.maximum(values, 0.0)) @ vectors.T


def _fit(X: np.ndarray, sessions: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    quantiles = np.quantile(X, LEVELS, axis=0)
    means, sizes, mean, within = _moments(_phi(quantiles, X), sessions)
    return quantiles, mean, _between(means, sizes, within), within


def fit_stroke_distribution(
    X: np.ndarray, participants: Sequence[Any] | np.ndarray | None, sessions: Sequence[Any] | np.ndarray | None
) -> StrokeDistribution | None:
    """The distribution of the training strokes ``X`` (n, m; original units), by session, with its warning
    threshold calibrated by holding out each participant; ``None`` when it cannot be calibrated (no participant
    ids, fewer than :data:`MIN_PARTICIPANTS` participants with a session of :data:`MIN_STROKES` strokes, or more
    than :data:`MAX_FEATURES` features). ``sessions``: each stroke's session id (``None``: one per participant)."""
    X = np.asarray(X, dtype=np.float64)
    if participants is None or X.ndim != 2 or not 1 <= X.shape[1] <= MAX_FEATURES or not np.isfinite(X).all():
        return None
    people = np.asarray([str(p) for p in participants], dtype=object)
    keys = people if sessions is None else np.asarray([f"{p}\x00{s}" for p, s in zip(people, sessions, strict=True)])
    codes = _codes(keys)
    sizes = np.bincount(codes)
    kept = sizes[codes] >= MIN_STROKES
    X, people, codes = X[kept], people[kept], codes[kept]
    names = sorted(set(people))
    if len(names) < MIN_PARTICIPANTS:
        return None
    typical = int(np.median(np.bincount(_codes(codes))))
    held_out: list[float] = []
    for name in names:
        train = people != name
        quantiles, mean, between, within = _fit(X[train], codes[train])
        test_codes = codes[~train]
        phi = _phi(quantiles, X[~train])
        for code in np.unique(test_codes):
            rows = phi[test_codes == code]
            held_out.append(_distance(rows.mean(axis=0), min(len(rows), typical), mean, between, within))
    quantiles, mean, between, within = _fit(X, codes)
    scores = np.asarray(held_out)
    # A few calibration sessions say little about the tail: never below what a session drawn from the training
    # distribution itself exceeds once in a thousand (the score is then about chi-square with 2m degrees of freedom).
    floor = chi2_quantile(FLOOR_LEVEL, 2 * X.shape[1])
    threshold = max(float(np.quantile(scores, THRESHOLD_QUANTILE)), floor)
    calibration = {
        "split": "participants",
        "participants": len(names),
        "sessions": len(scores),
        "quantile": THRESHOLD_QUANTILE,
        "median": float(np.median(scores)),
        "floor": floor,
        "min_strokes": MIN_STROKES,
        "session_strokes": typical,
    }
    return StrokeDistribution(quantiles, mean, between, within, threshold, calibration)


def session_groups(table: Any) -> list[tuple[str, np.ndarray]]:
    """The (label, row indices) of each (participant, session) of a :class:`~nnfb.data.StrokeTable`, in order of
    first appearance; the whole table as one when it has neither column."""
    participants = table.column_or_none("participant")
    sessions = table.column_or_none("session")
    keys = [" ".join(str(v) for v in (p, s) if v is not None) for p, s in zip(participants, sessions, strict=True)]
    order: dict[str, list[int]] = {}
    for i, key in enumerate(keys):
        order.setdefault(key, []).append(i)
    return [(key, np.asarray(rows, dtype=np.intp)) for key, rows in order.items()]


def distribution_warning(bundle: Any, table: Any) -> str | None:
    """One warning when a session of ``table`` (a :class:`~nnfb.data.StrokeTable` with the bundle's features) does
    not look like the bundle's training sessions; ``None`` when every checked session does, when no session has
    :data:`MIN_STROKES` strokes, or when the bundle has no :class:`StrokeDistribution` (saved before it existed)."""
    model: StrokeDistribution | None = getattr(bundle, "stroke_distribution", None)
    if model is None or len(table) == 0 or tuple(table.feature_names) != tuple(bundle.feature_names):
        return None
    X = np.asarray(table.X, dtype=np.float64)
    checked = [(label, rows) for label, rows in session_groups(table) if len(rows) >= MIN_STROKES]
    odd = [(label, rows) for label, rows in checked if model.flags(X[rows])]
    if not odd:
        return None
    reach = f"the training participants' own sessions, held out, reach at most {model.threshold:.3g}"
    if len(checked) == 1:
        rows = odd[0][1]
        detail = (
            f"distance {model.score(X[rows]):.3g} from the training sessions, with {model.strokes_outside(X[rows]):,} "
            f"of its {len(rows):,} strokes where no training stroke is; {reach}"
        )
    else:
        named = ", ".join(quote(label) for label, _ in odd[:3]) + (", …" if len(odd) > 3 else "")
        detail = (
            f"{len(odd)} of its {len(checked)} sessions, {named}, lie further from the training sessions, with strokes "
            f"where no training stroke is, than {reach}"
        )
    return WARNING.format(detail=detail)


TRAINED_ON_WARNING = (
    "The model was trained on strokes of {names}, whose session this is: its confidence and advice are optimistic "
    "for {them} (the model has seen {whose} strokes). For a fair review, use a model trained without {them}."
)


def trained_participants_warning(bundle: Any, table: Any) -> str | None:
    """One warning when participants of ``table`` are among the bundle's training participants (its
    ``training["participants"]``): the network has seen their strokes, so its confidence for them, and the advice
    it rates, are those of the training data, not of a new trainee. ``None`` otherwise, and for a table without a
    participant column."""
    trained = set((getattr(bundle, "training", None) or {}).get("participants") or ())
    if not trained:
        return None
    seen = [p for p in dict.fromkeys(table.column_or_none("participant")) if p is not None and p in trained]
    if not seen:
        return None
    them, whose = ("them", "their") if len(seen) > 1 else ("this trainee", "this trainee's")
    return TRAINED_ON_WARNING.format(names=names_text(seen, limit=3), them=them, whose=whose)


def session_fit_warnings(bundle: Any, table: Any) -> tuple[str, ...]:
    """What to say before a session of ``table`` is reviewed with ``bundle``: it does not look like the training
    sessions (:func:`distribution_warning`), or the model was trained on its participants
    (:func:`trained_participants_warning`). The command line, the report and the dashboard say these."""
    found = (distribution_warning(bundle, table), trained_participants_warning(bundle, table))
    return tuple(w for w in found if w)


__all__ = [
    "TRAINED_ON_WARNING",
    "MAX_FEATURES",
    "METHOD",
    "MIN_STROKES",
    "StrokeDistribution",
    "distribution_warning",
    "trained_participants_warning",
    "fit_stroke_distribution",
    "session_fit_warnings",
    "session_groups",
]
