"""NNFB (Ma et al. 2017): a bounded, L1-regularised sign update of the stroke on the network, then post-selection.

Two selections share the update:

* ``selection="advice"`` (the default, what an educator sees): the update runs with λ = 0 and proposes values;
  together with a line search along every metric within its advice range they are the candidates of
  :func:`nnfb.advice.select`, which picks the target by calibrated confidence, the experts' typicality of the
  new values and λ·(size in experts' IQRs) — a target experts actually use, the smallest change that gets there
  when λ asks for it, and an honest outcome when none does.
* ``selection="paper"`` (:class:`NNFBPaper`, ``--method nnfb-paper``): Problem 1 as written — the post-selected
  candidate of highest H — searched on the data's range, for the paper's tables. The update itself is continuous;
  a whole-number metric (a count) takes the whole number nearest each path point inside its bounds, so the
  candidates rated, and the target, are whole numbers.

Per iteration (Eqs. 4–6): ``S = sign(∇x [CE(net(x), expert) + λ‖x − x0‖₁])`` and
``x ← x − ε·S·(x·S − a/2·(1+S) + b/2·(1−S))``: a step of relative size ε towards the lower bound where the
gradient is positive and towards the upper bound where it is negative, so x never leaves [a, b] (Lemma 1).
A stroke stops when its objective changes by less than ``tol`` or at ``max_iter``.

Post-selection (the paper's "tests all feature changes"): every subset of at most C features, with its values
taken from one point of the search path, is applied to the original stroke; the subset and point with the
lowest regularised loss J' win (see :meth:`NNFB.post_select`), and only candidates that raise H count, so
H(x_f) ≥ H(x) always. Taking values from
``n_checkpoints`` points along the path rather than only its end is our addition: the end of an unconstrained
search usually changes several features at once, and the best *single* change often lies part-way.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, ClassVar

import numpy as np

from nnfb.constraints import Constraints, FeedbackProblem
from nnfb.errors import InputError
from nnfb.methods.base import FeedbackMethod, SearchOutput, WholeNumbers, subset_masks
from nnfb.params import check_param
from nnfb.plausibility import DEFAULT_PLAUSIBILITY

if TYPE_CHECKING:
    from nnfb.advice import Choice
    from nnfb.models.network import TrainedNetwork

# λ, the preference for small changes: the values the dashboard's slider offers and the Tuning page's curve is
# drawn at. The size of a change is in experts' IQRs and the confidence in nats, so λ = 1 trades one IQR for
# one nat; at 10 the suggestion is nearly the smallest change that raises the confidence at all.
LAMBDA_GRID: tuple[float, ...] = (0.0, 0.01, 0.03, 0.1, 0.3, 1.0, 3.0, 10.0)
# λ in the paper's update (its Figure 3: how many features the search moves), for the paper's NNFB.
PAPER_LAMBDA_GRID: tuple[float, ...] = (0.0, 0.001, 0.003, 0.01, 0.03, 0.1, 0.3, 1.0)
SELECTIONS = ("advice", "paper")


def bounded_sign_update(
    x: np.ndarray, sign: np.ndarray, lower: np.ndarray, upper: np.ndarray, eps: float
) -> np.ndarray:
    """Eq. 5 of the paper. For any x in [a, b], sign in {-1, 0, 1} and 0 < eps < 1, the result is in [a, b]."""
    return x - eps * sign * (x * sign - lower / 2 * (1 + sign) + upper / 2 * (1 - sign))


def l1_subgradient_step(gradient: np.ndarray, offset: np.ndarray, lam: float) -> np.ndarray:
    """The descent direction of J' = J + λ‖x − x0‖₁ with the L1 term's subgradient handled exactly.

    Away from the start (offset ≠ 0) it is ∇J + λ·sign(offset). At the start, 0 is a subgradient whenever
    |∂J/∂x_i| ≤ λ, so the feature stays; otherwise it moves with ∂J/∂x_i. This is what makes λ control how many
    features change (the paper's Figure 3).
    """
    moved = offset != 0
    at_start = np.where(np.abs(gradient) > lam, gradient, 0.0)
    return np.where(moved, gradient + lam * np.sign(offset), at_start)


# The candidates post-selection holds at once (8 bytes each); see NNFB.post_select.
_POST_SELECT_BYTES = 256 * 2**20


@dataclass(kw_only=True, eq=False)
class NNFB(
    FeedbackMethod,
    name="nnfb",
    short_name="NNFB",
    model_kind="nn",
    label="NNFB — neural network, a value experts use",
):
    """Neural-network feedback: the paper's bounded, L1-regularised adversarial update, then a target chosen where
    experts are (``selection="advice"``, the default) or the paper's post-selection (``selection="paper"``)."""

    chunk_size: ClassVar[int] = 2048
    # The strokes of a chunk share the update's iteration count (it stops when all of them have converged), and
    # the checkpoints post-selection picks depend on it: a target depends on the other strokes of its chunk.
    batch_block: ClassVar[int | None] = chunk_size

    # The advice range the method searches where neither the educator nor the schema sets one (None: the run's).
    advice_range: ClassVar[str | None] = None

    lam: float = 0.0
    eps: float = 0.2
    max_iter: int = 20
    tol: float = 1e-5
    n_checkpoints: int = 8
    min_change: float = 0.01
    selection: str = "advice"
    # β, the weight of the experts' typicality; None: the one the bundle chose at training (nnfb.plausibility).
    plausibility: float | None = None
    grid_size: int = 12
    refine: int = 8

    def validate_params(self) -> None:
        super().validate_params()
        check_param(0 < self.eps < 1, "eps", "in (0, 1)", self.eps)
        check_param(0 <= self.lam < float("inf"), "lambda", "a finite number ≥ 0", self.lam)
        check_param(self.selection in SELECTIONS, "selection", "'advice' or 'paper'", self.selection)
        check_param(self.max_iter >= 1, "max_iter", "at least 1", self.max_iter)
        check_param(self.n_checkpoints >= 1, "n_checkpoints", "at least 1", self.n_checkpoints)
        check_param(
            self.plausibility is None or 0 <= self.plausibility < float("inf"),
            "plausibility",
            "a finite number ≥ 0 (or None: the model's)",
            self.plausibility,
        )
        check_param(2 <= self.grid_size <= 1000, "grid_size", "between 2 and 1000", self.grid_size)
        check_param(0 <= self.refine <= 1000, "refine", "between 0 and 1000", self.refine)

    def search(self, model: TrainedNetwork, problem: FeedbackProblem, rng: np.random.Generator) -> SearchOutput:
        self.validate_params()
        started = time.perf_counter()
        if self.selection == "paper":
            X_f = self._by_chunk(problem, lambda part: self.post_select(model, part, self.search_path(model, part)))
            details = None
        else:
            parts: list[dict] = []

            def advise(part: FeedbackProblem) -> np.ndarray:
                target, info = self.advise(model, part)
                parts.append(info)
                return target

            X_f = self._by_chunk(problem, advise)
            details = _join_details(parts)
        seconds = (time.perf_counter() - started) / max(problem.n_strokes, 1)
        return SearchOutput(X_f, np.full(problem.n_strokes, seconds), details=details)

    def _by_chunk(self, problem: FeedbackProblem, targets: Callable[[FeedbackProblem], np.ndarray]) -> np.ndarray:
        """``targets`` of ``problem``'s strokes, :attr:`chunk_size` strokes at a time (the chunks bound the memory
        of post-selection, checkpoints × strokes × subsets × features; and a target depends on its chunk)."""
        X_f = np.empty_like(problem.X)
        for start in range(0, problem.n_strokes, self.chunk_size):
            X_f[start : start + self.chunk_size] = targets(problem.take(slice(start, start + self.chunk_size)))
        return X_f

    def applied_params(self, constraints: Constraints) -> dict[str, Any]:
        return {**self.get_params(), "plausibility": self.plausibility_for(constraints)}

    def plausibility_for(self, constraints: Constraints) -> float:
        """β as applied: the one asked for, else the one the model chose at training, else the default."""
        if self.plausibility is not None:
            return float(self.plausibility)
        return DEFAULT_PLAUSIBILITY if constraints.plausibility is None else constraints.plausibility

    def advise(self, model: TrainedNetwork, problem: FeedbackProblem) -> tuple[np.ndarray, dict]:
        """The shipped selection on one chunk: targets and what the records say of them (see the module)."""
        choose = self._chooser(model, problem)
        choice = choose(slice(None), problem.max_changes)
        one_more = np.full_like(problem.X, np.nan)
        stuck = np.flatnonzero(choice.outcome == "not_reached")
        if stuck.size and problem.max_changes < int(problem.mutable.sum()):
            extra = choose(stuck, problem.max_changes + 1, alternatives=False)  # only its targets are used
            reached = extra.outcome == "reached"
            one_more[stuck[reached]] = extra.target[reached]
        info = {
            "outcome": choice.outcome,
            "reaching": choice.reaching,
            "reaching_margin": choice.reaching_margin,
            "one_more": one_more,
            "closest": choice.closest,
            "closest_margin": choice.closest_margin,
            "alternatives": choice.alternatives,
        }
        return choice.target, info

    def main_targets(self, model: TrainedNetwork, problem: FeedbackProblem) -> np.ndarray:
        """The targets :meth:`search` suggests (``selection="advice"``), in the same chunks, without what only the
        records need (the alternatives, the check whether one more metric would reach): what
        :func:`nnfb.plausibility.choose_plausibility` rates at each β."""
        self.validate_params()
        return self._by_chunk(
            problem, lambda part: self._chooser(model, part)(slice(None), part.max_changes, alternatives=False).target
        )

    def _chooser(self, model: TrainedNetwork, problem: FeedbackProblem) -> Callable[..., Choice]:
        """``choose(rows, max_changes, alternatives=True)``: the advice for strokes ``rows`` of one chunk with at
        most ``max_changes`` metrics changed (:func:`nnfb.advice.select` with this method's settings)."""
        from nnfb.advice import AdviceSettings, ExpertProfile, select

        c = problem.constraints
        if c.expert_quantiles is None:
            raise InputError(
                "This model records no expert strokes, so NNFB cannot tell where experts are; retrain it with this "
                "version of nnfb (or use --method nnfb-paper)."
            )
        network = model.advice_network()
        profile = ExpertProfile.from_table(c.expert_quantiles)
        settings = AdviceSettings(
            lam=self.lam, plausibility=self.plausibility_for(c), grid_size=self.grid_size, refine=self.refine
        )
        lower, upper = problem.advice_bounds()
        # No gradient path here: the line search along every metric covers what the paper's sign update proposes
        # (on the tuning folds its proposals changed no target's quality at C = 1 or 2, and cost half the time).
        consequences = c.with_consequences if c.relations is not None else None
        integers = WholeNumbers.of(problem)
        whole = None if integers is None else (integers.mask, integers.minimum, integers.span)

        def choose(rows: slice | np.ndarray, max_changes: int, alternatives: bool = True) -> Choice:
            # A relation that divides by a metric whose range reaches 0 (speed = length / duration) gives candidates
            # an infinite derived value; they are rated NaN and never allowed, which is the answer, not a fault.
            with np.errstate(invalid="ignore", divide="ignore", over="ignore"):
                return select(
                    network,
                    problem.X[rows],
                    lower[rows],
                    upper[rows],
                    problem.mutable,
                    max_changes,
                    profile,
                    settings,
                    consequences=consequences,
                    dependants=c.dependants,
                    frozen_derived=c.frozen_derived,
                    whole=whole,
                    alternatives=alternatives,
                )

        return choose

    def search_path(self, model: TrainedNetwork, problem: FeedbackProblem, lam: float | None = None) -> np.ndarray:
        """The update's iterates, shape (n_iterations + 1, n, m), starting with the clipped stroke."""
        lam = self.lam if lam is None else lam
        lower, upper = problem.stroke_bounds()
        x0 = problem.start()
        mutable = problem.mutable.astype(np.float64)
        x = x0.copy()
        active = np.ones(len(x0), dtype=bool)
        previous = np.full(len(x0), np.inf)
        path = [x0]
        for _ in range(self.max_iter):
            # Only the gradient's sign is used, so float32 arithmetic is ample (and about twice as fast).
            loss, gradient = model.expert_loss_and_gradient(x, dtype=np.float32)
            objective = loss + lam * np.abs(x - x0).sum(axis=1)
            sign = np.sign(l1_subgradient_step(gradient, x - x0, lam)) * mutable * active[:, None]
            x_next = bounded_sign_update(x, sign, lower, upper, self.eps)
            # A step that would carry a feature back across its start stops on the start: the L1 kink is a
            # resting point, as in proximal methods; without this, features oscillate around x0 by ε·(b − a).
            crossed = np.sign(x_next - x0) * np.sign(x - x0) < 0
            x = np.where(crossed, x0, x_next)
            active &= np.abs(previous - objective) >= self.tol
            previous = objective
            path.append(x)
            if not active.any():
                break
        return np.stack(path)

    def _continuation(self, problem: FeedbackProblem, path: np.ndarray) -> np.ndarray:
        """Where the update would take each moved feature if its sign held: x0 + (1 − (1−ε)^k)(bound − x0).

        The bounded update converges geometrically to the bound it moves towards; an unconstrained search stops
        once *several* features together reach the expert region, so a single feature's best value often lies
        further along its own direction than the path went. These points are that direction's iterates.
        """
        x0 = path[0]  # the stroke clipped into its bounds, so every continuation point is within them
        lower, upper = problem.stroke_bounds()
        direction = np.sign(path[-1] - x0)
        bound = np.where(direction > 0, upper, lower)
        ks = np.unique(np.geomspace(1, 4 * self.max_iter, num=self.n_checkpoints).round())
        fraction = 1.0 - (1.0 - self.eps) ** ks
        fraction = np.append(fraction, 1.0)  # the limit itself: the bound
        steps = np.where(direction[None] != 0, fraction[:, None, None] * (bound - x0)[None], 0.0)
        return x0[None] + steps

    def path_picks(self, path: np.ndarray) -> np.ndarray:
        """Indices of the (at most ``n_checkpoints``, geometrically spaced) points of ``path`` after its start."""
        steps = path.shape[0] - 1
        return np.unique(np.geomspace(1, steps, num=min(self.n_checkpoints, steps)).round().astype(int))

    def subset_candidates(
        self, problem: FeedbackProblem, checkpoints: np.ndarray, masks: np.ndarray | None = None
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray] | None:
        """Every subset of ≤ C mutable features (``masks``, when the caller has them), its values from each of
        ``checkpoints`` (K, n, m), on the stroke.

        Returns ``masks`` (S, m), ``valid`` (K, n, S) — every feature of the subset moved by ``min_change`` or
        more at that checkpoint — and ``candidates`` (K, n, S, m); None when no feature may change.
        """
        x0 = problem.X
        if masks is None:
            masks = subset_masks(x0.shape[1], problem.max_changes, problem.mutable)  # (S, m)
        if len(masks) == 0:
            return None
        moved = np.abs(checkpoints - x0[None]) >= self.min_change  # (K, n, m)
        # A subset is a candidate at a checkpoint only if every feature in it really moved there.
        valid = ~(masks[None, None, :, :] & ~moved[:, :, None, :]).any(axis=3)  # (K, n, S)
        candidates = np.where(masks[None, None, :, :], checkpoints[:, :, None, :], x0[None, :, None, :])
        return masks, valid, candidates

    def post_select(self, model: TrainedNetwork, problem: FeedbackProblem, path: np.ndarray) -> np.ndarray:
        """The paper's post-selection: the subset of ≤ C moved features, its values from one point of the path,
        with the highest H (Problem 1 read literally); a candidate must raise H above the stroke's own, or the
        stroke is returned. λ acts in the update (how many features move), as in the paper."""
        x0 = problem.X
        n, m = x0.shape
        if path.shape[0] == 1 or n == 0:
            return x0.copy()
        checkpoints = np.concatenate([path[self.path_picks(path)], self._continuation(problem, path)])  # (K, n, m)
        whole = WholeNumbers.of(problem)
        if whole is not None:
            checkpoints = _whole_checkpoints(problem, checkpoints, whole)
        # Post-selection holds checkpoints × strokes × subsets × metrics candidates: on a wide table at C ≥ 2 that
        # is tens of GB for one chunk (40 metrics, C = 3: 10,700 subsets, 44 MB a stroke), so it runs on blocks of
        # strokes that fit _POST_SELECT_BYTES. Each stroke's choice is its own; a chunk that fits is one block.
        masks = subset_masks(m, problem.max_changes, problem.mutable)  # once: every block has the same subsets
        rows = max(1, _POST_SELECT_BYTES // max(1, len(checkpoints) * len(masks) * m * 8))
        if rows >= n:
            return self._post_select_block(model, problem, checkpoints, masks)
        out = np.empty_like(x0)
        for start in range(0, n, rows):
            block = slice(start, start + rows)
            out[block] = self._post_select_block(model, problem.take(block), checkpoints[:, block], masks)
        return out

    def _post_select_block(
        self, model: TrainedNetwork, problem: FeedbackProblem, checkpoints: np.ndarray, masks: np.ndarray
    ) -> np.ndarray:
        """:meth:`post_select` on strokes ``problem.X`` (n, m) with their path's ``checkpoints`` (K, n, m) and the
        subsets ``masks`` (S, m)."""
        x0 = problem.X
        n, m = x0.shape
        subsets = self.subset_candidates(problem, checkpoints, masks)
        if subsets is None:
            return x0.copy()
        masks, valid, candidates = subsets
        # float32 screening is plenty to rank candidates; the chosen target is re-rated in float64 by the caller.
        if problem.max_changes == 1 and hasattr(model, "single_change_margins"):
            features = masks.argmax(axis=1)  # each mask holds exactly one feature
            margin = model.single_change_margins(x0, checkpoints)[:, :, features]
        else:
            margin = model.decision_margin(candidates.reshape(-1, m), dtype=np.float32).reshape(valid.shape)
        base_margin = model.decision_margin(x0, dtype=np.float32)
        valid &= margin > base_margin[None, :, None] + 1e-9
        distance = np.abs(candidates - x0[None, :, None, :]).sum(axis=3)
        score = margin
        # Ties (common once H saturates) go to fewer changes, then to the smaller change.
        tie_break = 1e-9 * (masks.sum(axis=1)[None, None, :] + distance)
        score = np.where(valid, score - tie_break, -np.inf)
        flat = score.transpose(1, 0, 2).reshape(n, -1)  # (n, K*S)
        best = flat.argmax(axis=1)
        found = np.isfinite(flat[np.arange(n), best])
        k_best, s_best = np.unravel_index(best, (len(checkpoints), len(masks)))
        chosen = candidates[k_best, np.arange(n), s_best]
        return np.where(found[:, None], chosen, x0)


@dataclass(kw_only=True, eq=False)
class NNFBPaper(
    NNFB,
    name="nnfb-paper",
    short_name="NNFB (paper)",
    label="NNFB as published: highest confidence on the data's range (for the paper's tables)",
):
    """NNFB exactly as the paper states Problem 1: the post-selected change of highest H, on the data's range."""

    advice_range: ClassVar[str | None] = "data"

    selection: str = "paper"


def _whole_checkpoints(problem: FeedbackProblem, checkpoints: np.ndarray, whole: WholeNumbers) -> np.ndarray:
    """The path's points (K, n, m) with every mutable whole-number metric at the whole number nearest its value
    inside the stroke's bounds (post-selection then rates whole-number targets); where the bounds hold no whole
    number the metric stays at the stroke's own value (not moved, so no candidate changes it)."""
    lower, upper = problem.stroke_bounds()
    out = checkpoints.copy()
    for j in whole.columns:
        if problem.mutable[j]:
            out[:, :, j] = whole.nearest_or_own(checkpoints[:, :, j], lower[:, j], upper[:, j], problem.X[:, j], j)
    return out


def _join_details(parts: list[dict]) -> dict | None:
    if not parts:
        return None
    out: dict = {}
    for key in parts[0]:
        values = [p[key] for p in parts]
        out[key] = [v for part in values for v in part] if isinstance(values[0], list) else np.concatenate(values)
    return out
