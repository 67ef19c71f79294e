"""ILP (Cui et al. 2015, optimal action extraction): the change of at most C features that maximises the forest.

Problem: maximise H(x_f) = (1/T) Σ_t value(leaf_t(x_f)) subject to ≤ C changed features, each within [a, b],
frozen features unchanged. Solved exactly in three ways:

* **C = 1, exact decomposition.** Changing one feature f can only reach leaves that agree with x on every other
  feature; the splits on their paths cut f's range into cells on which H is constant. Each tree's leaf values are
  painted onto those cells (a difference array per feature), and the near-best cells are re-rated with the
  evaluator: the exact optimum over every mutable feature, without walking the trees per cell.
* **C = 2, exact pair decomposition** (``solver="auto"``): for every pair of features, the leaves that agree
  with x elsewhere tile the pair's plane; painting their values onto the grid of cells (2-D difference arrays)
  rates every cell at once, and the best cells are re-rated with the evaluator. Exact, and milliseconds.
* **C ≥ 3 (or ``solver="milp"`` for C ≥ 2), a mixed-integer program** in the split-threshold encoding of
  Mišić (Operations Research 2020), solved by HiGHS through ``scipy.optimize.milp``:

  - binaries ``z[f, j] = 1`` iff x_f ≤ t[f, j], with ``z[f, j] ≤ z[f, j+1]`` (thresholds sorted);
  - leaf weights ``y[t, l] ≥ 0`` with ``Σ_l y[t, l] = 1`` per tree; for every split s on threshold j of f:
    ``Σ_{l left of s} y ≤ z[f, j]`` and ``Σ_{l right of s} y ≤ 1 − z[f, j]``;
  - per feature a binary ``δ_f ≥ 1 − z[f, kx]`` and ``δ_f ≥ z[f, kx − 1]`` (kx: x's own cell), ``Σ δ ≤ C``;
  - bounds by fixing z outside [a, b]'s cells (with a disjunction through δ when x itself lies outside [a, b]);
  - ``Σ_{l in tree t disagreeing with x on f} y[t, l] ≤ δ_f`` (valid, and it tightens the LP relaxation);
  - objective ``max Σ value[t, l] / T · y[t, l]``.

  Pruning keeps it small: a leaf whose box disagrees with x on more than C features, or holds no feasible value
  on some feature, is dropped; thresholds are those of splits on the paths of kept leaves, minus splits that
  every feasible value passes on the same side. Any z that the solver may pick then determines y exactly.

A whole-number metric (a count) takes only whole numbers in [a, b]: every way above sets it to the whole number of
the chosen cell nearest the stroke's own, and a cell holding none is not a candidate (in the MILP, a row forbids
it); the answer is then the exact optimum over whole-number targets.

Every decoded answer is re-evaluated with the forest: the leaves the solver chose must be the leaves the
evaluator reaches, or :class:`~nnfb.errors.SolverError` is raised (an encoding bug, never silently returned).
The answer is never worse than x nor than the exact best of at most two changes. ``optimal`` is True when
proven optimal; when HiGHS stops at ``time_limit`` (which also covers building the program) the better of its
best feasible answer and the exact pair optimum is returned with ``optimal`` False.
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from itertools import combinations
from typing import TYPE_CHECKING, ClassVar

import numpy as np

from nnfb.constraints import FeedbackProblem
from nnfb.errors import SolverError
from nnfb.methods.base import FeedbackMethod, SearchOutput, WholeNumbers, search_each
from nnfb.methods.forest_search import (
    RECHECK_ATOL,
    StrokeGeometry,
    best_single_change,
    cell_of,
    recheck,
)
from nnfb.models.forest import RandomForestModel
from nnfb.params import check_param
from nnfb.text import names_text

if TYPE_CHECKING:  # scipy is imported where the MILP is built and solved: C = 1 and C = 2 never pay for it
    from scipy import sparse

_DECODE_ATOL = 1e-9
# "auto": exact decompositions for C ≤ 2, the MILP beyond; "milp": the MILP for every C ≥ 2.
SOLVERS = ("auto", "milp")


@dataclass(frozen=True)
class ILPSolution:
    """One stroke's answer: target, its forest probability, and whether it is proven optimal."""

    x_f: np.ndarray
    value: float
    optimal: bool
    status: str


@dataclass(kw_only=True, eq=False)
class ILP(FeedbackMethod, name="ilp", short_name="ILP", model_kind="forest", label="ILP — exact optimum on the forest"):
    """Exact optimum on the forest: per-feature decomposition for C ≤ 2, a MILP (HiGHS) beyond."""

    batch_block: ClassVar[int | None] = 1  # stroke by stroke (search_each)

    time_limit: float = 5.0
    mip_rel_gap: float = 1e-9
    solver: str = "auto"

    def validate_params(self) -> None:
        super().validate_params()
        check_param(self.time_limit > 0, "time_limit", "a positive number of seconds", self.time_limit)
        check_param(0 <= self.mip_rel_gap < 1, "mip_rel_gap", "in [0, 1)", self.mip_rel_gap)
        check_param(self.solver in SOLVERS, "solver", f"one of {names_text(SOLVERS, last='or')}", self.solver)

    def search(self, model: RandomForestModel, problem: FeedbackProblem, rng: np.random.Generator) -> SearchOutput:
        self.validate_params()
        optimal = np.ones(problem.n_strokes, dtype=bool)
        whole = WholeNumbers.of(problem)

        def target(i: int, x: np.ndarray, lower: np.ndarray, upper: np.ndarray) -> np.ndarray:
            solution = self.solve(model, x, lower, upper, problem.mutable, problem.max_changes, whole)
            optimal[i] = solution.optimal
            return solution.x_f

        found = search_each(problem, target)
        return SearchOutput(found.X_f, found.seconds, optimal)

    def solve(
        self,
        model: RandomForestModel,
        x: np.ndarray,
        lower: np.ndarray,
        upper: np.ndarray,
        mutable: np.ndarray,
        max_changes: int,
        whole: WholeNumbers | None = None,
    ) -> ILPSolution:
        """The best target for one stroke ``x`` (scaled) within per-feature ``lower``/``upper``; the metrics of
        ``whole`` only ever set to whole numbers."""
        g = StrokeGeometry.of(model, x, lower, upper, whole)
        features = np.flatnonzero(mutable & g.feasible)
        x1, h1, base = best_single_change(model, g, features)
        if max_changes <= 1 or len(features) <= 1:
            return ILPSolution(x1, h1, True, "decomposition")
        # If the C = 1 answer already reaches the best leaf of every tree, no program can beat it.
        kept = (g.n_disagree <= max_changes) & g.reachable.all(axis=1)
        if h1 >= _best_leaf_bound(model, kept) - _DECODE_ATOL:
            return ILPSolution(x1, h1, True, "bound")
        x2, h2 = best_pair_change(model, g, features)
        if h1 >= h2:
            x2, h2 = x1, h1
        exact_pairs = max_changes == 2 or len(features) == 2
        if self.solver == "auto" and exact_pairs:
            return ILPSolution(x2, h2, True, "decomposition")
        return self._solve_milp(model, g, features, max_changes, kept, x2, h2)

    def _solve_milp(
        self,
        model: RandomForestModel,
        g: StrokeGeometry,
        features: np.ndarray,
        max_changes: int,
        kept: np.ndarray,
        incumbent: np.ndarray,
        incumbent_value: float,
    ) -> ILPSolution:
        """Solve the MILP; ``incumbent`` (the exact best of ≤ 2 changes) is returned when the program does no better."""
        from scipy.optimize import Bounds, LinearConstraint, milp

        started = time.perf_counter()
        program = _build_program(model, g, features, max_changes, kept)
        # The limit covers building the program too: it is the user's budget for this stroke.
        budget = max(float(self.time_limit) - (time.perf_counter() - started), 1e-3)
        result = milp(
            program.c,
            constraints=LinearConstraint(program.A, program.lb, program.ub),
            integrality=program.integrality,
            bounds=Bounds(program.var_lb, program.var_ub),
            options={"time_limit": budget, "mip_rel_gap": float(self.mip_rel_gap), "presolve": True},
        )
        elapsed = time.perf_counter() - started
        if result.x is None:
            if result.status == 1:  # time limit without any feasible point: the C = 1 optimum stands
                return ILPSolution(incumbent, incumbent_value, False, f"time limit ({elapsed:.1f} s), no solution")
            raise SolverError(f"HiGHS failed on the forest program: {result.message} (status {result.status}).")
        x_f = program.decode(result.x)
        chosen = program.chosen_leaves(result.x)
        reached = model.apply(x_f[None, :])[0]
        if not np.array_equal(np.sort(chosen), np.sort(reached)):
            raise SolverError(
                "The forest program's leaves differ from the forest's own evaluation of the decoded stroke; "
                "this is a bug in the ILP encoding, please report it with the stroke."
            )
        value = float(model.expert_probability(x_f[None, :])[0])
        if abs(value - (-result.fun)) > max(1e-6, 10 * self.mip_rel_gap):
            raise SolverError(
                f"Decoded forest probability {value:.9f} differs from the program's objective {-result.fun:.9f}; "
                "this is a bug in the ILP encoding, please report it with the stroke."
            )
        proven = result.status == 0
        status = "milp" if proven else f"time limit ({elapsed:.1f} s)"
        if value <= incumbent_value:
            # The incumbent is as good and changes no more features; it is optimal if the program proved its bound.
            return ILPSolution(incumbent, incumbent_value, proven, status)
        return ILPSolution(x_f, value, proven, status)


def best_pair_change(model: RandomForestModel, g: StrokeGeometry, features: np.ndarray) -> tuple[np.ndarray, float]:
    """The exact best change of at most two of ``features``: (target, H(target)), x itself if nothing helps.

    For a pair (f, h), the leaves that agree with x on every other feature tile the (f, h) plane into boxes; the
    splits on their paths cut it into a grid of cells on which H is constant. Every tree's leaf values are painted
    onto the grid with 2-D difference arrays, so one pair costs O(cells + leaves). The best cells (by these sums,
    which round) are then re-rated with the forest evaluator, which decides.
    """
    x = g.x
    rows: list[np.ndarray] = []
    scores: list[np.ndarray] = []
    for a, b in combinations(features.tolist(), 2):
        mask = (g.n_disagree - g.disagree[:, a] - g.disagree[:, b] == 0) & g.reachable[:, a] & g.reachable[:, b]
        ax, bx = g.axis(model, mask, a), g.axis(model, mask, b)
        grid = np.zeros((len(ax.values) + 1, len(bx.values) + 1))
        v = model.leaf_value_[ax.leaves]
        np.add.at(grid, (ax.start, bx.start), v)
        np.add.at(grid, (ax.end, bx.start), -v)
        np.add.at(grid, (ax.start, bx.end), -v)
        np.add.at(grid, (ax.end, bx.end), v)
        score = grid.cumsum(axis=0).cumsum(axis=1)[: len(ax.values), : len(bx.values)]
        score[np.isnan(ax.values), :] = -np.inf
        score[:, np.isnan(bx.values)] = -np.inf
        ia, ib = np.nonzero(score >= score.max() - RECHECK_ATOL)
        block = np.repeat(x[None, :], len(ia), axis=0)
        block[:, a] = ax.values[ia]
        block[:, b] = bx.values[ib]
        rows.append(block)
        scores.append(score[ia, ib])
    if not rows:
        return x.copy(), float(model.expert_probability(x[None, :])[0])
    return recheck(model, x, np.concatenate(rows), np.concatenate(scores))


def _best_leaf_bound(model: RandomForestModel, kept: np.ndarray) -> float:
    """Upper bound on H: every tree at its best kept leaf (summed like the evaluator)."""
    best = np.full(model.n_trees_, -np.inf)
    np.maximum.at(best, model.leaf_tree_[kept], model.leaf_value_[kept])
    return float(model.mean_of_trees(best[None, :])[0])


@dataclass(frozen=True, eq=False)
class _Program:
    """A built MILP plus what decoding needs."""

    c: np.ndarray
    A: sparse.csr_array
    lb: np.ndarray
    ub: np.ndarray
    integrality: np.ndarray
    var_lb: np.ndarray
    var_ub: np.ndarray
    leaves: np.ndarray  # kept leaf numbers, one per y variable
    z_offset: dict[int, int]  # feature -> index of its first z variable
    thresholds: dict[int, np.ndarray]
    geometry: StrokeGeometry

    def decode(self, solution: np.ndarray) -> np.ndarray:
        g = self.geometry
        x_f = g.x.copy()
        for f, t in self.thresholds.items():
            z = np.round(solution[self.z_offset[f] : self.z_offset[f] + len(t)])
            cell = len(t) - int(z.sum())
            if cell == cell_of(t, g.x32[f]):
                continue
            value = g.cell_values(t, f)[cell]
            if np.isnan(value):
                raise SolverError("The forest program chose an empty cell; this is a bug in the ILP encoding.")
            x_f[f] = value
        return x_f

    def chosen_leaves(self, solution: np.ndarray) -> np.ndarray:
        y = solution[: len(self.leaves)]
        chosen = self.leaves[y > 0.5]
        return chosen


def _build_program(
    model: RandomForestModel, g: StrokeGeometry, features: np.ndarray, max_changes: int, kept: np.ndarray
) -> _Program:
    leaves = np.flatnonzero(kept)
    n_y = len(leaves)
    thresholds: dict[int, np.ndarray] = {}
    z_offset: dict[int, int] = {}
    position = n_y
    for f in features.tolist():
        t = g.thresholds_on_paths(model, kept, f)
        if len(t):
            thresholds[f] = t
            z_offset[f] = position
            position += len(t)
    delta = {f: position + k for k, f in enumerate(thresholds)}
    n_var = position + len(delta)

    rows: list[np.ndarray] = []
    cols: list[np.ndarray] = []
    vals: list[np.ndarray] = []
    lbs: list[float] = []
    ubs: list[float] = []
    n_rows = 0

    def add(row_cols: np.ndarray, row_vals: np.ndarray, lo: float, hi: float) -> None:
        nonlocal n_rows
        rows.append(np.full(len(row_cols), n_rows))
        cols.append(np.asarray(row_cols, dtype=np.intp))
        vals.append(np.asarray(row_vals, dtype=np.float64))
        lbs.append(lo)
        ubs.append(hi)
        n_rows += 1

    # Σ_l y[t, l] = 1 for every tree (x's own leaf is always kept, so this is feasible).
    tree_of_y = model.leaf_tree_[leaves]
    for tree_rows in np.split(np.arange(n_y), np.flatnonzero(np.diff(tree_of_y)) + 1):
        add(tree_rows, np.ones(len(tree_rows)), 1.0, 1.0)

    # Split constraints, built from each kept leaf's ancestors: one row per (split, side) that has kept leaves.
    y_index = np.full(model.n_leaves(), -1, dtype=np.intp)
    y_index[leaves] = np.arange(n_y)
    entry = kept[model.ancestor_leaf_]
    anc_leaf = model.ancestor_leaf_[entry]
    anc_node = model.ancestor_node_[entry]
    anc_left = model.ancestor_left_[entry]
    anc_feat = model.feature_[anc_node]
    anc_z = np.full(len(anc_node), -1, dtype=np.intp)
    for f, t in thresholds.items():
        on_f = anc_feat == f
        j = np.searchsorted(t, model.threshold_[anc_node[on_f]])
        found = (j < len(t)) & (t[np.minimum(j, len(t) - 1)] == model.threshold_[anc_node[on_f]])
        anc_z[np.flatnonzero(on_f)[found]] = z_offset[f] + j[found]
    # Splits without a z passed the same way by every feasible value: their far side holds no kept leaf.
    use = anc_z >= 0
    keys = anc_node[use] * 2 + anc_left[use]
    order = np.argsort(keys, kind="stable")
    keys_sorted = keys[order]
    leaf_sorted = y_index[anc_leaf[use]][order]
    z_sorted = anc_z[use][order]
    left_sorted = anc_left[use][order]
    starts = np.flatnonzero(np.r_[True, np.diff(keys_sorted) != 0])
    ends = np.r_[starts[1:], len(keys_sorted)]
    for s, e in zip(starts.tolist(), ends.tolist(), strict=True):
        zc = int(z_sorted[s])
        members = leaf_sorted[s:e]
        if left_sorted[s]:  # Σ left ≤ z
            add(np.r_[members, zc], np.r_[np.ones(len(members)), -1.0], -np.inf, 0.0)
        else:  # Σ right + z ≤ 1
            add(np.r_[members, zc], np.r_[np.ones(len(members)), 1.0], -np.inf, 1.0)

    var_lb = np.zeros(n_var)
    var_ub = np.ones(n_var)
    for f, t in thresholds.items():
        z0 = z_offset[f]
        k = len(t)
        for j in range(k - 1):  # z[f, j] ≤ z[f, j+1]
            add(np.array([z0 + j, z0 + j + 1]), np.array([1.0, -1.0]), -np.inf, 0.0)
        kx = cell_of(t, g.x32[f])
        d = delta[f]
        if kx < k:  # cell > kx (z[kx] = 0) means changed
            add(np.array([d, z0 + kx]), np.array([1.0, 1.0]), 1.0, np.inf)
        if kx > 0:  # cell < kx (z[kx-1] = 1) means changed
            add(np.array([d, z0 + kx - 1]), np.array([1.0, -1.0]), 0.0, np.inf)
        has_value = ~np.isnan(g.cell_values(t, f))
        valid = np.flatnonzero(has_value)
        if not valid.size:
            var_ub[d] = 0.0  # no value in [a, b] on any cell: the feature stays
            continue
        klo, khi = int(valid[0]), int(valid[-1])
        # A cell between them without a value (a whole-number metric's cell holding no whole number) is never
        # chosen, unless it is x's own: cell c (0 < c < k) is chosen iff z[c-1] = 0 and z[c] = 1, so z[c] ≤ z[c-1].
        for cell in range(klo + 1, khi):
            if not has_value[cell] and cell != kx:
                add(np.array([z0 + cell, z0 + cell - 1]), np.array([1.0, -1.0]), -np.inf, 0.0)
        # Cells below min(klo, kx) and above max(khi, kx) are never feasible.
        var_ub[z0 : z0 + min(klo, kx)] = 0.0
        var_lb[z0 + max(khi, kx) : z0 + k] = 1.0
        if kx < klo:  # changed ⇒ cell ≥ klo ⇔ z[klo-1] = 0
            add(np.array([z0 + klo - 1, d]), np.array([1.0, 1.0]), -np.inf, 1.0)
        elif kx > khi:  # changed ⇒ cell ≤ khi ⇔ z[khi] = 1
            add(np.array([d, z0 + khi]), np.array([1.0, -1.0]), -np.inf, 0.0)
    if delta:
        add(np.array(list(delta.values())), np.ones(len(delta)), -np.inf, float(max_changes))
    # Σ_{l in tree t disagreeing with x on f} y ≤ δ_f: implied by the rows above for integral z, but it ties the
    # LP relaxation's leaf weights to the change budget, which is what lets HiGHS prove optimality quickly.
    for f, d in delta.items():
        on_f = np.flatnonzero(g.disagree[leaves, f])
        if not on_f.size:
            continue
        trees = tree_of_y[on_f]
        for members in np.split(on_f, np.flatnonzero(np.diff(trees)) + 1):
            add(np.r_[members, d], np.r_[np.ones(len(members)), -1.0], -np.inf, 0.0)

    c = np.zeros(n_var)
    c[:n_y] = -model.leaf_value_[leaves] / model.n_trees_
    integrality = np.ones(n_var, dtype=np.uint8)
    integrality[:n_y] = 0
    from scipy import sparse

    A = sparse.csr_array((np.concatenate(vals), (np.concatenate(rows), np.concatenate(cols))), shape=(n_rows, n_var))
    return _Program(c, A, np.array(lbs), np.array(ubs), integrality, var_lb, var_ub, leaves, z_offset, thresholds, g)
