"""Every method on whole-number metrics (counts): the record's target is a whole number inside the applied bounds,
C holds, the confidence reported after is the model's on that whole-number target, and a change is still found
where a whole-number change helps.

The data is the unseen 8-metric table (``tests/nnfb/unseen_tables.py``): ``n_corrections`` and ``tremor_um`` are
whole numbers in every training stroke (``magnification`` too, frozen by its schema).
"""

from __future__ import annotations

from itertools import combinations, product

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from nnfb import FeedbackSettings, generate_feedback
from nnfb.bundle import train_bundle
from nnfb.methods import METHODS
from nnfb.methods.base import WholeNumbers
from nnfb.methods.forest_search import first_whole_above, whole_cell_values
from nnfb.ranges import nearest_whole_numbers
from tests.nnfb import unseen_tables
from tests.nnfb.test_unseen_data import validate

WHOLE = ("n_corrections", "tremor_um")
CONTINUOUS = ("path_length_cm", "jerk_m_s3", "idle_time_s", "tool_tilt_deg", "smoothness")
ALL_METHODS = tuple(METHODS)


@pytest.fixture(scope="module")
def wide():
    table = validate(unseen_tables.wide())
    bundle = train_bundle(
        table,
        kinds=("nn", "forest"),
        params={"forest": {"n_estimators": 30, "max_depth": 6, "min_samples_leaf": 5}},
        random_state=0,
    )
    assert set(WHOLE) <= bundle.integer_features
    return table, bundle


def novices(table, n: int):
    return table.subset(np.flatnonzero(table.labels == 0)[:n])


def _applied(run, method: str) -> dict:
    ranges = run.settings["method_advice_ranges"].get(method) or run.settings["advice_ranges"]
    return {name: spec["applied"] for name, spec in ranges["features"].items()}


def _is_whole(value: float) -> bool:
    return abs(value - round(value)) <= 1e-9 * max(1.0, abs(value))


def _scaled_target(bundle, result) -> np.ndarray:
    """The record's target, its whole-number metrics as the whole numbers the record says, scaled."""
    target = np.array(result.target, dtype=np.float64)
    for name in bundle.integer_features:
        j = bundle.feature_names.index(name)
        target[j] = round(target[j])
    return bundle.scale(target[None])


bounds_of = st.one_of(
    st.none(),
    st.tuples(st.one_of(st.none(), st.floats(0, 12)), st.one_of(st.none(), st.floats(0, 12))),
)


@settings(max_examples=12, deadline=None, derandomize=True, suppress_health_check=[HealthCheck.too_slow])
@given(
    corrections=bounds_of,
    tremor=st.one_of(st.none(), st.tuples(st.floats(20, 200), st.floats(20, 200))),
    max_changes=st.integers(1, 3),
    data_range=st.booleans(),
    start=st.integers(0, 300),
)
def test_every_method_sets_whole_number_metrics_to_whole_numbers_within_bounds(
    wide, corrections, tremor, max_changes, data_range, start
):
    """For every method and random bounds (whole or not, or holding no whole number): the record's target of a
    whole-number metric is a whole number within the applied bounds, at most C metrics change, and the confidence
    reported after is the method's model's on that whole-number target (not on a fraction the wording rounded)."""
    table, bundle = wide
    bounds = {}
    if corrections is not None:
        lo, hi = corrections
        if lo is not None and hi is not None and lo > hi:
            lo, hi = hi, lo
        bounds["n_corrections"] = (lo, hi)
    if tremor is not None:
        bounds["tremor_um"] = tuple(sorted(tremor))
    fs = FeedbackSettings.create(max_changes, bounds=bounds, advice_range="data" if data_range else "experts")
    session = table.subset(np.flatnonzero(table.labels == 0)[start : start + 4])
    # The MILP (C = 3) stops at its time limit on these strokes either way; what it returns then is the better of its
    # incumbent and the exact C = 1 optimum, which must hold the property as a proven optimum does. Its optimality
    # is tested below and in test_ilp.py; a longer limit only makes each example slower.
    ilp = {"ilp": {"time_limit": 0.5}}
    run = generate_feedback(bundle, session, methods=ALL_METHODS, settings=fs, method_params=ilp)
    for result in run.results:
        applied = _applied(run, result.method)
        assert len(result.changes) <= max_changes, result
        for change in (*result.changes, *(c for a in result.alternatives for c in a.changes)):
            if change.feature in WHOLE:
                lo, hi = applied[change.feature]
                assert _is_whole(change.to_value), (result.method, change)
                assert lo - 1e-9 <= change.to_value <= hi + 1e-9, (result.method, change, (lo, hi))
        if result.changes:
            kind = METHODS[result.method].model_kind
            p = bundle.model(kind).expert_probability(_scaled_target(bundle, result))[0]
            assert p == pytest.approx(result.p_expert_after, rel=1e-9, abs=1e-12), result.method


def _whole_only(C: int) -> FeedbackSettings:
    """Only the whole-number metrics may change (every continuous one frozen): what a method finds is whole."""
    return FeedbackSettings.create(C, frozen=CONTINUOUS)


def _best_whole_changes(bundle, kind: str, result, C: int, applied: dict) -> dict[tuple[int, ...], float]:
    """Per set of at most C whole-number metrics, the model's highest confidence over every change of exactly
    those metrics to whole numbers in their applied ranges, the stroke itself included (brute force: the exact
    optimum over whole-number targets)."""
    stroke = np.array(result.target, dtype=np.float64)
    for change in result.changes:
        stroke[bundle.feature_names.index(change.feature)] = change.from_value
    x = bundle.scale(stroke[None])[0]
    columns = [bundle.feature_names.index(f) for f in WHOLE]
    values = {
        j: np.arange(np.ceil(applied[f][0]), np.floor(applied[f][1]) + 1) for f, j in zip(WHOLE, columns, strict=True)
    }
    model = bundle.model(kind)
    minimum, span = bundle.scaler.minimum, bundle.scaler.span
    best = {}
    for size in range(1, C + 1):
        for group in combinations(columns, size):
            # Every combination of the group's whole numbers (itertools.product's order), one candidate a row.
            combos = np.array(list(product(*(values[j] for j in group))), dtype=np.float64).reshape(-1, size)
            candidates = np.repeat(x[None, :], len(combos) + 1, axis=0)
            candidates[1:, list(group)] = (combos - minimum[list(group)]) / span[list(group)]
            best[group] = float(model.expert_probability(candidates).max())
    return best


@pytest.mark.parametrize("C", [1, 2])
def test_each_method_still_finds_a_whole_number_change_where_one_exists(wide, C):
    """With only the two whole-number metrics changeable, on novice strokes: ILP reaches the brute-force optimum
    over whole-number targets (and the exhaustive grid too for C = 1, where its grid holds every whole number), RI
    the optimum of the one metric it drew, RR changes every stroke (each range holds whole numbers besides the
    stroke's own), and NNFB, the paper's NNFB and SV find an improving change on most strokes where a whole-number
    change helps clearly."""
    table, bundle = wide
    session = novices(table, 40)
    run = generate_feedback(bundle, session, methods=ALL_METHODS, settings=_whole_only(C))
    helped: dict[str, list[bool]] = {m: [] for m in ALL_METHODS}
    for result in run.results:
        if not result.predicted_novice:
            continue
        kind = METHODS[result.method].model_kind
        best = _best_whole_changes(bundle, kind, result, C, _applied(run, result.method))
        top = max(best.values())
        after, before = result.p_expert_after, result.p_expert_before
        assert after <= top + 1e-12, result.method  # nothing beats the brute force over whole numbers
        if result.method == "ilp":
            assert after == pytest.approx(top, rel=1e-9, abs=1e-12), result.stroke
        if result.method == "exhaustive" and C == 1:  # it takes a change only if it gains more than 1e-9
            assert after == pytest.approx(top, rel=1e-9, abs=2e-9), result.stroke
        if result.method == "ri":
            singles = [v for group, v in best.items() if len(group) == 1]
            assert any(after == pytest.approx(v, rel=1e-9, abs=1e-12) for v in singles), (result.stroke, after, best)
        if result.method == "rr":
            assert len(result.changes) == 1, result
        if top > before + 0.05:
            helped[result.method].append(after > before + 1e-12)
    for method in ("nnfb", "nnfb-paper", "sv", "ri", "ilp", "exhaustive"):
        assert helped[method], f"no stroke where a whole-number change helps ({method}): the data no longer tests this"
    assert all(helped["ilp"]) and all(helped["exhaustive"])
    for method in ("nnfb", "nnfb-paper", "sv", "ri"):
        assert np.mean(helped[method]) >= 0.5, (method, np.mean(helped[method]), len(helped[method]))


def test_first_whole_above_is_exact_on_float32():
    """The smallest whole number whose scaled float32 value is above a threshold, for thresholds at, just below and
    just above whole numbers' scaled values, and for a span where float32 cannot tell whole numbers apart."""
    rng = np.random.default_rng(0)
    for minimum, span in ((0.0, 30.0), (5.0, 995.0), (-3.0, 7.0), (0.0, 3e8)):
        k = np.arange(-2, 40) * max(1, span // 40)
        s32 = ((k - minimum) / span).astype(np.float32)
        thresholds = np.concatenate(
            [
                s32,
                np.nextafter(s32, np.float32(-1)),
                np.nextafter(s32, np.float32(2)),
                rng.random(50).astype(np.float32),
            ]
        )
        got = first_whole_above(thresholds, minimum, span)
        assert (((got - minimum) / span).astype(np.float32) > thresholds).all()
        assert (((got - 1 - minimum) / span).astype(np.float32) <= thresholds).all()
    inf = first_whole_above(np.array([-np.inf, np.inf], dtype=np.float32), 0.0, 1.0)
    assert inf.tolist() == [-np.inf, np.inf]


def test_a_cell_holding_no_whole_number_has_no_value():
    """Thresholds at 2.5, 2.7 and 3.5 (original units): the cell (2.5, 2.7] holds no whole number and has none;
    the others hold 0–2, 3 and 4–8 and give the one nearest the stroke's own value (5), within 0–8."""
    minimum, span = 0.0, 10.0
    t = np.array([2.5, 2.7, 3.5], dtype=np.float64) / span
    t32 = t.astype(np.float32)
    values = whole_cell_values(t32, 0.0, 8.0, 5.0, minimum, span)
    assert np.isnan(values[1])
    np.testing.assert_allclose(values[[0, 2, 3]] * span, [2.0, 3.0, 5.0])


def test_nearest_whole_numbers_stays_inside_the_range():
    near, inside = nearest_whole_numbers(np.array([1.4, 2.6, 9.0, 0.2]), np.array([0.5, 0.5, 0.5, 0.3]), 2.7)
    assert inside.all()
    assert near.tolist() == [1.0, 2.0, 2.0, 1.0]
    _, none = nearest_whole_numbers(np.array([0.5]), 0.2, 0.8)
    assert not none.any()


def test_whole_numbers_of_a_problem_without_them_is_none(wide):
    from nnfb.constraints import FeedbackProblem, resolve_constraints

    table, bundle = wide
    problem = FeedbackProblem(bundle.scale(table.X[:3]), bundle.constraints(FeedbackSettings()))
    whole = WholeNumbers.of(problem)
    assert whole is not None and [bundle.feature_names[j] for j in whole.columns] == [
        f for f in bundle.feature_names if f in bundle.integer_features
    ]
    # The same constraints without the whole-number flags (a bundle saved before they were recorded).
    plain = resolve_constraints(bundle.schema, bundle.scaler, FeedbackSettings(), bundle.expert_quantiles)
    assert WholeNumbers.of(FeedbackProblem(problem.X, plain)) is None


@pytest.mark.parametrize("C", [2, 3])
def test_the_milp_keeps_whole_numbers_and_matches_the_exact_decomposition(wide, C):
    """The MILP (solver 'milp', and the default's for C = 3) forbids cells holding no whole number: its targets are
    whole numbers and, at C = 2, as good as the exact pair decomposition; at C = 3 never worse."""
    from nnfb.constraints import FeedbackProblem, check_targets
    from nnfb.methods import get_method

    table, bundle = wide
    forest = bundle.model("forest")
    X = bundle.scale(novices(table, 60).X)
    # 12 strokes at C = 2 (exact decomposition, fast); 6 at C = 3, where the MILP may run to its limit per stroke.
    X = X[forest.expert_probability(X) < 0.5][: 12 if C == 2 else 6]
    # Bounds that cut cells: 0.5–2.7 corrections (whole numbers 1 and 2) and 60.5–150.2 µm.
    fs = FeedbackSettings.create(
        C, frozen=CONTINUOUS[:3], bounds={"n_corrections": (0.5, 2.7), "tremor_um": (60.5, 150.2)}
    )
    problem = FeedbackProblem(X, bundle.constraints(fs))
    limit = 5.0 if C == 2 else 2.0  # at C = 3 the default solver is the MILP too: both may run to the limit
    milp = get_method("ilp", solver="milp", time_limit=limit).search(forest, problem, np.random.default_rng(0))
    exact = get_method("ilp", time_limit=limit).search(forest, problem, np.random.default_rng(0))
    assert check_targets(problem, milp.X_f) == [None] * len(X)
    whole = WholeNumbers.of(problem)
    assert whole is not None
    for j in whole.columns:
        values = whole.original(milp.X_f[:, j], j)
        assert np.allclose(values, np.round(values), atol=1e-9)
    h_milp, h_exact = forest.expert_probability(milp.X_f), forest.expert_probability(exact.X_f)
    if C == 2:
        np.testing.assert_allclose(h_milp[milp.optimal], h_exact[milp.optimal], atol=1e-9)
    assert (h_milp >= forest.expert_probability(X) - 1e-12).all()
    assert (np.abs(milp.X_f - X) > 1e-9).any(), "no change at all: the test no longer exercises the program"


def test_the_milp_cannot_choose_a_cell_holding_no_whole_number(wide):
    """``tremor_um`` has thresholds at whole numbers (82 and 82.5, …), so some cells between them hold no whole
    number. Fixing the program's z to choose such a cell makes it infeasible; a cell holding one stays feasible."""
    from scipy.optimize import Bounds, LinearConstraint, milp

    from nnfb.constraints import FeedbackProblem
    from nnfb.methods.forest_search import StrokeGeometry
    from nnfb.methods.ilp import _build_program

    table, bundle = wide
    forest = bundle.model("forest")
    X = bundle.scale(novices(table, 60).X)
    X = X[forest.expert_probability(X) < 0.5][:12]
    problem = FeedbackProblem(X, bundle.constraints(FeedbackSettings.create(2, frozen=CONTINUOUS)))
    whole = WholeNumbers.of(problem)
    lower, upper = problem.stroke_bounds()
    f = bundle.feature_names.index("tremor_um")
    checked = {"empty": 0, "whole": 0}
    for i in range(len(X)):
        g = StrokeGeometry.of(forest, X[i], lower[i], upper[i], whole)
        kept = (g.n_disagree <= 2) & g.reachable.all(axis=1)
        features = np.flatnonzero(problem.mutable & g.feasible)
        program = _build_program(forest, g, features, 2, kept)
        if f not in program.thresholds:
            continue
        t, z0 = program.thresholds[f], program.z_offset[f]
        has_value = ~np.isnan(g.cell_values(t, f))
        kx = int(np.searchsorted(t, g.x32[f], side="left"))
        for cell in range(1, len(t)):
            kind = "whole" if has_value[cell] else "empty"
            if cell == kx or checked[kind] >= 3 or not has_value[:cell].any() or not has_value[cell:].any():
                continue
            lb, ub = program.var_lb.copy(), program.var_ub.copy()
            lb[z0 + cell], ub[z0 + cell - 1] = 1.0, 0.0  # cell chosen: z[cell - 1] = 0, z[cell] = 1
            result = milp(
                program.c,
                constraints=LinearConstraint(program.A, program.lb, program.ub),
                integrality=program.integrality,
                bounds=Bounds(lb, ub),
                options={"time_limit": 5.0},
            )
            assert (result.status == 2) == (kind == "empty"), (i, cell, kind, result.message)
            checked[kind] += 1
    assert checked["empty"] and checked["whole"], checked
