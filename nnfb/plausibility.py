"""How strongly NNFB prefers values typical of experts (β, the plausibility weight), chosen per training table.

NNFB rates a candidate target by ``log H + β · typicality`` (:mod:`nnfb.advice`). How large β must be depends on
the network: where its confidence keeps rising towards the edge of the experts' range, a small β leaves the
suggestions on that edge ("decrease task time to 2.8 s (experts: 2.8–8.6 s)") — the extrapolation the advice range
exists to stop — and where it peaks inside, a large β only costs confidence. A β chosen once on the sample data
(0.1, by the rule in BENCHMARKS.md "Advice quality") put 4–56 % of the suggestions of other tables exactly on an
edge. So each bundle chooses its own, at training, by the second step of that rule applied to its own data:

    the smallest β of :data:`PLAUSIBILITY_GRID` for which at most :data:`EDGE_LIMIT` of NNFB's suggested values
    lie exactly on an edge of the default advice range, over a seeded sample of the training table's novice
    strokes that the network rates novice; if no β gets there, the one with the fewest on an edge.

Training data only, the network's own suggestions only (no evaluation classifier); deterministic for a seed. A
bundle from before this rule records no β and keeps :data:`DEFAULT_PLAUSIBILITY`; an explicit ``plausibility``
(``NNFB(plausibility=...)``) always wins.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, cast

import numpy as np

from nnfb.constraints import BOUND_ATOL, FeedbackProblem, FeedbackSettings, changed_mask
from nnfb.data import EXPERT
from nnfb.results import NOVICE_THRESHOLD

if TYPE_CHECKING:
    from nnfb.bundle import ModelBundle
    from nnfb.data import StrokeTable
    from nnfb.models.network import TrainedNetwork

# β for a bundle that records none (trained before the rule), and the smallest β the rule considers: the value the
# sample data's tuning folds chose (BENCHMARKS.md "Advice quality").
DEFAULT_PLAUSIBILITY = 0.1
# β = 1 weighs a value at the experts' 5th percentile like H falling by a factor e^1.35, β = 3 by e^4: beyond it
# typicality alone would decide, and the confidence other classifiers give the target falls (BENCHMARKS.md).
PLAUSIBILITY_GRID: tuple[float, ...] = (0.1, 0.2, 0.3, 0.5, 1.0, 2.0, 3.0)
EDGE_LIMIT = 0.05  # the tuning rule's limit (the target is 10 %: half of it leaves room for new trainees)
SAMPLE_STROKES = 500  # a share to ±2 %; each β tried costs one selection of NNFB's targets for them


@dataclass(frozen=True)
class PlausibilityChoice:
    """The β chosen for a bundle, and the evidence: the share on an edge at each β tried, over ``n_strokes``."""

    plausibility: float
    edge_shares: tuple[tuple[float, float], ...]
    n_strokes: int

    def to_dict(self) -> dict[str, Any]:
        return {
            "plausibility": self.plausibility,
            "plausibility_trials": {
                "strokes": self.n_strokes,
                "on_edge": [[beta, round(share, 6)] for beta, share in self.edge_shares],
            },
        }


def within_edge_limit(advice: Mapping[str, Any]) -> bool:
    """Whether a bundle's recorded β (``advice``: its ``advice`` record) met :data:`EDGE_LIMIT` on its training
    strokes, rather than being the best of a grid that none met."""
    shares = dict(advice.get("plausibility_trials", {}).get("on_edge", []))
    return shares.get(advice.get("plausibility"), 1.0) <= EDGE_LIMIT


def share_on_edge(problem: FeedbackProblem, X_f: np.ndarray, valid: np.ndarray | None = None) -> float:
    """The share of the values a target changed directly (derived ones and one-value ranges aside) that sit
    exactly on an edge of the problem's advice range; NaN when nothing changed. The protocol's ``share_on_edge``
    is this same number."""
    c = problem.constraints
    # A range of one value (every expert records the same setting) is all edge: setting it is not extrapolation.
    changed = changed_mask(problem.X, X_f) & ~c.derived[None, :] & (c.upper > c.lower)[None, :]
    if valid is not None:
        changed &= np.asarray(valid, dtype=bool)[:, None]
    rows, cols = np.nonzero(changed)
    if rows.size == 0:
        return float("nan")
    values = np.asarray(X_f)[rows, cols]
    tol = BOUND_ATOL * np.maximum(1.0, np.abs(values))
    edge = (np.abs(values - c.lower[cols]) <= tol) | (np.abs(values - c.upper[cols]) <= tol)
    return float(edge.mean())


def choose_plausibility(bundle: ModelBundle, table: StrokeTable, random_state: int) -> PlausibilityChoice | None:
    """β for ``bundle`` (see the module): ``None`` when it has no network, no expert profile, or ``table`` no
    novice stroke the network rates novice (nothing to measure: the bundle keeps the default)."""
    from nnfb.methods.nnfb import NNFB  # methods import the bundle package; this runs after training

    if "nn" not in bundle.models or bundle.expert_quantiles is None or table.labels is None:
        return None
    network = cast("TrainedNetwork", bundle.model("nn"))
    X = bundle.scale(table.X)
    novice = np.flatnonzero((table.labels != EXPERT) & (network.expert_probability(X) < NOVICE_THRESHOLD))
    if novice.size == 0:
        return None
    rng = np.random.default_rng([int(random_state), 0x5EED])
    rows = np.sort(rng.choice(novice, size=min(SAMPLE_STROKES, novice.size), replace=False))
    problem = FeedbackProblem(X[rows], bundle.constraints(FeedbackSettings()))
    shares: list[tuple[float, float]] = []
    for beta in PLAUSIBILITY_GRID:
        # The main targets only (no alternatives, no C + 1 check): the same targets as NNFB's search, for less.
        targets = NNFB(plausibility=beta).main_targets(network, problem)
        share = share_on_edge(problem, problem.finalise(targets))
        shares.append((beta, 0.0 if np.isnan(share) else share))
        if shares[-1][1] <= EDGE_LIMIT:
            break
    within = [beta for beta, share in shares if share <= EDGE_LIMIT]
    chosen = within[0] if within else min(shares, key=lambda s: (s[1], s[0]))[0]
    return PlausibilityChoice(chosen, tuple(shares), int(rows.size))


__all__ = [
    "DEFAULT_PLAUSIBILITY",
    "EDGE_LIMIT",
    "PLAUSIBILITY_GRID",
    "PlausibilityChoice",
    "choose_plausibility",
    "share_on_edge",
    "within_edge_limit",
]
