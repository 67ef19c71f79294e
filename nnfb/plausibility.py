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
(``NNFB(plausibility=...)``, ``--typicality B`` of ``feedback``/``report``/``stream``, the Tuning page) always wins.
Training may fix β instead of choosing it (``train_bundle(plausibility=...)``, ``nnfb train --typicality B``): the
bundle records it as the user's (:func:`user_choice`, :func:`chosen_by_user`), with no trials.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, cast

import numpy as np

from nnfb.constraints import BOUND_ATOL, FeedbackProblem, FeedbackSettings, changed_mask
from nnfb.data import EXPERT
from nnfb.errors import InputError
from nnfb.results import NOVICE_THRESHOLD
from nnfb.text import quote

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
MAX_PLAUSIBILITY = 1e6  # the largest β a bundle or a command accepts (any finite weight; the grid's are far below)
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


def user_choice(plausibility: float) -> dict[str, Any]:
    """The ``advice`` record of a β fixed at training rather than chosen (no trials: nothing was measured)."""
    value = float(plausibility)
    if not 0 <= value <= MAX_PLAUSIBILITY:  # NaN fails too
        raise InputError(
            f"The weight of values typical of experts (β) must be a number from 0 to {MAX_PLAUSIBILITY:g}, got "
            f"{quote(plausibility)}."
        )
    return {"plausibility": value, "plausibility_chosen_by": "user"}


def model_plausibility(advice: Mapping[str, Any]) -> float:
    """The β NNFB applies with a bundle (``advice``: its ``advice`` record) when none is asked for: the one it
    records, else :data:`DEFAULT_PLAUSIBILITY` (:meth:`nnfb.methods.nnfb.NNFB.plausibility_for` gives the same)."""
    beta = advice.get("plausibility")
    return DEFAULT_PLAUSIBILITY if beta is None else float(beta)


def chosen_by_user(advice: Mapping[str, Any]) -> bool:
    """Whether a bundle's β (``advice``: its ``advice`` record) was fixed at training (:func:`user_choice`)."""
    return advice.get("plausibility_chosen_by") == "user"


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
    "MAX_PLAUSIBILITY",
    "PLAUSIBILITY_GRID",
    "PlausibilityChoice",
    "choose_plausibility",
    "chosen_by_user",
    "model_plausibility",
    "share_on_edge",
    "user_choice",
    "within_edge_limit",
]
