"""NNFB: Lemma 1, the constraints, post-selection, reproducibility, and closeness to the exhaustive optimum."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra import numpy as hnp

from nnfb.constraints import FeedbackProblem, FeedbackSettings, changed_mask, check_targets
from nnfb.errors import InputError
from nnfb.feedback import generate_feedback
from nnfb.methods import get_method
from nnfb.methods.nnfb import LAMBDA_GRID, NNFB, NNFBPaper, bounded_sign_update
from tests.schemas import speed_relation_schema

FAST = settings(max_examples=60, deadline=None, derandomize=True)


@FAST
@given(
    data=st.data(),
    m=st.integers(1, 8),
    eps=st.floats(1e-6, 1 - 1e-6),
)
def test_lemma_1_update_stays_within_bounds(data, m, eps):
    """Any x in [a, b], any gradient signs, any ε in (0, 1): the bounded update stays in [a, b]."""
    a = data.draw(hnp.arrays(np.float64, m, elements=st.floats(-10, 10)))
    width = data.draw(hnp.arrays(np.float64, m, elements=st.floats(0, 10)))
    b = a + width
    t = data.draw(hnp.arrays(np.float64, m, elements=st.floats(0, 1)))
    x = a + t * (b - a)
    sign = data.draw(hnp.arrays(np.float64, m, elements=st.sampled_from([-1.0, 0.0, 1.0])))
    x_new = bounded_sign_update(x, sign, a, b, eps)
    assert np.all(x_new >= a - 1e-12) and np.all(x_new <= b + 1e-12)
    # and the direction is the paper's: towards a where the gradient is positive, towards b where negative
    assert np.all(x_new[sign > 0] <= x[sign > 0] + 1e-12)
    assert np.all(x_new[sign < 0] >= x[sign < 0] - 1e-12)
    assert np.all(x_new[sign == 0] == x[sign == 0])


def _problem(bundle, table, settings_: FeedbackSettings, rows=slice(0, 200)) -> FeedbackProblem:
    return FeedbackProblem(bundle.scale(table.X[rows]), bundle.constraints(settings_))


feature_subsets = st.sets(
    st.sampled_from(["stroke_length", "drill_speed", "acceleration", "duration", "straightness", "drill_force"]),
    max_size=5,
)


@settings(max_examples=25, deadline=None, derandomize=True)
@given(
    frozen=feature_subsets,
    max_changes=st.integers(1, 3),
    lam=st.floats(0, 2),
    eps=st.floats(0.01, 0.5),
    start=st.integers(0, 1000),
)
def test_nnfb_respects_constraints_and_never_lowers_confidence(
    small_bundle, small_table, frozen, max_changes, lam, eps, start
):
    fs = FeedbackSettings.create(max_changes=max_changes, frozen=frozen)
    problem = _problem(small_bundle, small_table, fs, slice(start, start + 40))
    model = small_bundle.model("nn")
    X_f = NNFB(lam=lam, eps=eps, max_iter=30).search(model, problem, np.random.default_rng(0)).X_f
    assert check_targets(problem, X_f) == [None] * problem.n_strokes
    changed = changed_mask(problem.X, X_f)
    assert changed.sum(axis=1).max() <= max_changes
    frozen_idx = [small_bundle.feature_names.index(f) for f in frozen]
    assert not changed[:, frozen_idx].any()
    assert np.all(model.expert_probability(X_f) >= model.expert_probability(problem.X) - 1e-12)


def test_user_bounds_hold_in_original_units(small_bundle, small_table):
    fs = FeedbackSettings.create(max_changes=2, bounds={"drill_force": (0.3, 0.45), "drill_speed": (None, 33.0)})
    run = generate_feedback(small_bundle, small_table.subset(range(300)), methods="nnfb", settings=fs)
    moved = [c for r in run for c in r.changes]
    assert moved, "expected some suggestions on novice strokes"
    for change in moved:
        if change.feature == "drill_force":
            assert 0.3 - 1e-9 <= change.to_value <= 0.45 + 1e-9
        if change.feature == "drill_speed":
            assert change.to_value <= 33.0 + 1e-9


def test_frozen_feature_never_appears_in_any_suggestion(small_bundle, small_table):
    plain = generate_feedback(small_bundle, small_table, methods="nnfb")
    favourite = max(small_bundle.feature_names, key=lambda f: sum(f in r.changed_features for r in plain))
    frozen = generate_feedback(
        small_bundle, small_table, methods="nnfb", settings=FeedbackSettings.create(frozen=[favourite])
    )
    assert sum(favourite in r.changed_features for r in plain) > 0
    assert all(favourite not in r.changed_features for r in frozen)


def test_same_seed_same_feedback(small_bundle, small_table):
    a = generate_feedback(small_bundle, small_table, methods="nnfb", random_state=3).to_records()
    b = generate_feedback(small_bundle, small_table, methods="nnfb", random_state=3).to_records()
    for ra, rb in zip(a, b, strict=True):
        ra.pop("seconds"), rb.pop("seconds")
        assert ra == rb


def test_nnfb_gets_close_to_the_exhaustive_optimum(small_bundle, small_table):
    """On strokes the network calls novice, the paper's NNFB (Problem 1 on the data's range) turns ≥ 95% as many
    expert as a dense grid search does."""
    problem = _problem(small_bundle, small_table, FeedbackSettings(advice_range="data"), slice(0, 1200))
    model = small_bundle.model("nn")
    novice = model.expert_probability(problem.X) < 0.5
    problem = FeedbackProblem(problem.X[novice], problem.constraints)
    rng = np.random.default_rng(0)
    p_nnfb = model.expert_probability(NNFBPaper().search(model, problem, rng).X_f)
    p_exh = model.expert_probability(get_method("exhaustive").search(model, problem, rng).X_f)
    assert problem.n_strokes > 100
    assert (p_nnfb >= 0.5).mean() >= 0.95 * (p_exh >= 0.5).mean()
    # the grid is a yardstick, not a bound NNFB can beat by much (NNFB's values are off-grid)
    assert p_nnfb.mean() <= p_exh.mean() + 0.02


def test_a_stroke_outside_its_bounds_is_changed_into_them(small_bundle, small_table):
    x = small_table.X[:1].copy()
    force = small_bundle.feature_names.index("drill_force")
    x[0, force] = 5.0  # far beyond any bound
    problem = FeedbackProblem(small_bundle.scale(x), small_bundle.constraints(FeedbackSettings()))
    X_f = NNFB().search(small_bundle.model("nn"), problem, np.random.default_rng(0)).X_f
    assert check_targets(problem, X_f) == [None]


def test_everything_frozen_gives_no_change_and_says_why(small_bundle, small_table):
    fs = FeedbackSettings.create(frozen=small_bundle.feature_names)
    run = generate_feedback(small_bundle, small_table.subset(range(100)), methods="nnfb", settings=fs)
    novice = [r for r in run if r.predicted_novice]
    assert novice and all(not r.changes for r in novice)
    assert all("frozen" in r.message for r in novice)


@pytest.mark.parametrize(
    ("params", "match"),
    [({"eps": 0.0}, "eps must be in"), ({"eps": 1.5}, "eps must be in"), ({"lam": -1}, "lambda must be")],
)
def test_bad_hyper_parameters_are_refused(small_bundle, small_table, params, match):
    with pytest.raises(InputError, match=match):
        generate_feedback(small_bundle, small_table, methods="nnfb", method_params={"nnfb": params})


def test_batched_equals_one_by_one(small_bundle, small_table):
    """Batching is an implementation detail: each stroke's feedback is the same alone or in a batch."""
    problem = _problem(small_bundle, small_table, FeedbackSettings(), slice(0, 30))
    model = small_bundle.model("nn")
    batched = NNFB().search(model, problem, np.random.default_rng(0)).X_f
    single = np.vstack(
        [NNFB().search(model, problem.take(slice(i, i + 1)), np.random.default_rng(0)).X_f for i in range(30)]
    )
    np.testing.assert_allclose(batched, single, atol=1e-5)


@settings(max_examples=30, deadline=None, derandomize=True)
@given(offsets=hnp.arrays(np.float64, (20, 6), elements=st.floats(-1.5, 1.5)), max_changes=st.integers(1, 2))
def test_strokes_beyond_the_training_range_still_get_valid_feedback(small_bundle, offsets, max_changes):
    """Session strokes can lie outside the bounds (a new trainee); changed values must still land inside."""
    problem = FeedbackProblem(0.5 + offsets, small_bundle.constraints(FeedbackSettings(max_changes=max_changes)))
    X_f = NNFB().search(small_bundle.model("nn"), problem, np.random.default_rng(0)).X_f
    assert check_targets(problem, X_f) == [None] * 20


def test_larger_lambda_moves_fewer_features(small_bundle, small_table):
    """The paper's Figure 3: with every feature free, a larger λ in the update changes fewer features."""
    problem = _problem(small_bundle, small_table, FeedbackSettings(max_changes=6, advice_range="data"), slice(0, 400))
    model = small_bundle.model("nn")
    novice = FeedbackProblem(problem.X[model.expert_probability(problem.X) < 0.5], problem.constraints)
    counts = []
    for lam in (0.0, 0.3, 3.0):
        X_f = NNFBPaper(lam=lam).search(model, novice, np.random.default_rng(0)).X_f
        counts.append(changed_mask(novice.X, X_f).sum(axis=1).mean())
    assert counts[0] > counts[1] > counts[2]


def test_l1_subgradient_keeps_weak_features_at_their_start():
    from nnfb.methods.nnfb import l1_subgradient_step

    gradient = np.array([[0.5, -2.0, 0.5, -0.2]])
    offset = np.array([[0.0, 0.0, 0.1, -0.1]])
    step = l1_subgradient_step(gradient, offset, lam=1.0)
    np.testing.assert_allclose(step, [[0.0, -2.0, 1.5, -1.2]])


def test_by_default_every_suggestion_stays_where_experts_are(small_bundle, small_table):
    """The default advice range is the experts' 5th–95th percentile of the training table; the educator's own
    bound wins over it, and every method keeps to the range it searched."""
    experts = small_table.X[small_table.labels == 1]
    lower, upper = np.quantile(experts, 0.05, axis=0), np.quantile(experts, 0.95, axis=0)
    fs = FeedbackSettings.create(max_changes=2, bounds={"drill_speed": (None, 60.0)})
    run = generate_feedback(small_bundle, small_table.subset(range(150)), methods="nnfb,exhaustive", settings=fs)
    moved = [c for r in run for c in r.changes]
    assert moved
    for change in moved:
        j = small_bundle.feature_names.index(change.feature)
        if change.feature == "drill_speed":  # the user's own bound wins over the expert range
            assert change.to_value <= 60.0 + 1e-9
        else:
            assert lower[j] - 1e-6 <= change.to_value <= upper[j] + 1e-6
    applied = run.settings["advice_ranges"]["features"]
    assert applied["drill_speed"]["applied"][1] == 60.0 and applied["drill_speed"]["source"] == "experts/educator"
    assert applied["drill_force"]["applied"] == pytest.approx([lower[-1], upper[-1]], rel=1e-3)


def test_raising_lambda_shrinks_the_median_suggestion_at_c_1(small_bundle, small_table):
    """λ does what its label says: on a fixed set of novice strokes, the median change (in experts' IQRs) falls
    monotonically, and across the dashboard's range (LAMBDA_GRID) by at least 3×."""
    table = small_table.subset(range(600))
    experts = small_table.X[small_table.labels == 1]
    iqr = np.quantile(experts, 0.75, axis=0) - np.quantile(experts, 0.25, axis=0)
    names = small_bundle.feature_names
    medians = []
    for lam in LAMBDA_GRID:
        run = generate_feedback(small_bundle, table, methods="nnfb", method_params={"nnfb": {"lam": lam}})
        sizes = [
            sum(abs(c.to_value - c.from_value) / iqr[names.index(c.feature)] for c in r.changes)
            for r in run
            if r.predicted_novice
        ]
        medians.append(float(np.median(sizes)))
    assert all(b <= a + 1e-9 for a, b in zip(medians, medians[1:], strict=False)), medians
    assert medians[-1] * 3 <= medians[0], medians


def speed_table(seed: int, n: int, force: tuple[float, float]):
    """Strokes whose expertise lies in speed (30 against 15 mm/s), with speed = length / duration, and a force of
    mean ``force`` (experts, novices): ``(expert mask, frame)``; experts and novices alternate."""
    import pandas as pd

    rng = np.random.default_rng(seed)
    expert = np.arange(n) % 2 == 0
    duration = rng.uniform(0.2, 0.8, n)
    speed = np.where(expert, rng.normal(30, 3, n), rng.normal(15, 3, n))
    frame = pd.DataFrame(
        {
            "participant": [f"{'E' if e else 'N'}{i % 5}" for i, e in enumerate(expert)],
            "label": np.where(expert, "expert", "novice"),
            "stroke_length": speed * duration,
            "drill_speed": speed,
            "duration": duration,
            "drill_force": np.where(expert, rng.normal(force[0], 0.1, n), rng.normal(force[1], 0.1, n)),
        }
    )
    return expert, frame


def test_a_relation_input_is_suggested_when_it_moves_the_derived_metric_within_its_range():
    """Expertise lies in speed, and speed = length / duration: the advice must change duration (or length) and
    move speed as a consequence, inside the experts' range — not give up because speed itself cannot be set."""
    from nnfb.bundle import train_bundle
    from nnfb.data import validate_frame

    expert, frame = speed_table(seed=3, n=1600, force=(0.5, 0.5))
    schema = speed_relation_schema(force="drill_force")
    table = validate_frame(frame, name="relation.csv", schema=schema, require_labels=True)
    bundle = train_bundle(table, kinds=("nn",), params={"nn": {"hidden_size": 32, "max_epochs": 40}}, random_state=0)
    novices = table.subset(np.flatnonzero(~expert)[:80])
    run = generate_feedback(bundle, novices, methods="nnfb")
    searched = [r for r in run if r.predicted_novice]
    assert searched
    moved = [r for r in searched if {c.feature for c in r.changes} & {"duration", "stroke_length"}]
    assert len(moved) >= 0.8 * len(searched)
    for r in moved:
        assert [c.feature for c in r.consequences] == ["drill_speed"]
        (change,) = [c for c in r.changes if c.feature in ("duration", "stroke_length")]
        before = dict(zip(bundle.feature_names, novices.X[r.row], strict=True))
        after = dict(before, **{change.feature: change.to_value})
        expected = (
            before["drill_speed"]
            * (after["stroke_length"] / before["stroke_length"])
            / (after["duration"] / before["duration"])
        )
        assert r.consequences[0].to_value == pytest.approx(expected, rel=1e-6)
    assert sum(r.reached_expert for r in searched) >= 0.8 * len(searched)


def test_post_selection_in_blocks_of_strokes_keeps_the_targets_and_the_memory_bound(
    small_bundle, small_table, monkeypatch
):
    """The paper's post-selection holds checkpoints × strokes × subsets × metrics candidates (tens of GB for one chunk
    of a 40-metric table at C = 3); it runs on blocks of strokes that fit its budget, and each stroke's choice is
    its own, so blocks give the targets one block gives (up to the float32 screening of near-ties)."""
    import nnfb.methods.nnfb as nnfb_module

    fs = FeedbackSettings.create(max_changes=3, advice_range="data")
    problem = _problem(small_bundle, small_table, fs, slice(0, 150))
    model = small_bundle.model("nn")
    method = NNFBPaper(max_iter=30)
    whole = method.search(model, problem, np.random.default_rng(0)).X_f

    blocks: list[int] = []
    block_bytes: list[int] = []
    one_block = NNFBPaper._post_select_block

    def spy(self, model_, part, checkpoints, masks):
        blocks.append(part.n_strokes)
        out = one_block(self, model_, part, checkpoints, masks)
        _, _, candidates = self.subset_candidates(part, checkpoints, masks)
        block_bytes.append(candidates.nbytes)
        return out

    per_stroke = 0

    def budget_of_seven_strokes(self, model_, part, path):
        nonlocal per_stroke
        checkpoints = len(self.path_picks(path)) + self._continuation(part, path).shape[0]
        per_stroke = checkpoints * 41 * 6 * 8  # 41 subsets of at most 3 of 6 metrics
        monkeypatch.setattr(nnfb_module, "_POST_SELECT_BYTES", 7 * per_stroke)
        return post_select(self, model_, part, path)

    post_select = NNFBPaper.post_select
    monkeypatch.setattr(NNFBPaper, "_post_select_block", spy)
    monkeypatch.setattr(NNFBPaper, "post_select", budget_of_seven_strokes)
    blocked = method.search(model, problem, np.random.default_rng(0)).X_f

    assert len(blocks) == -(-150 // 7) and max(blocks) == 7 and sum(blocks) == 150
    assert max(block_bytes) <= 7 * per_stroke
    assert check_targets(problem, blocked) == [None] * problem.n_strokes
    np.testing.assert_allclose(model.expert_probability(blocked), model.expert_probability(whole), atol=1e-5)
    assert (changed_mask(problem.X, blocked) == changed_mask(problem.X, whole)).mean() >= 0.98


def test_a_frozen_derived_metric_leaves_every_method_the_other_metrics():
    """Speed = length / duration, and the educator freezes speed: a change of length or of duration alone would move
    it, so no method may make one. Methods that rate changes without their consequences (the paper's NNFB, the
    exhaustive grid, the forest's ILP) chose such a change, had it refused, and said "no change" for strokes that
    force — which experts differ in too — would have helped. (The exhaustive grid also rated H itself, which rounds
    to 0 for half of these strokes: no gain was then a gain; it rates the network's margin now.)"""
    from nnfb.bundle import train_bundle
    from nnfb.data import validate_frame

    expert, frame = speed_table(seed=5, n=1600, force=(0.6, 0.35))
    table = validate_frame(frame, name="relation.csv", schema=speed_relation_schema(force="drill_force"))
    bundle = train_bundle(
        table, kinds=("nn", "forest"), params={"nn": {"hidden_size": 32, "max_epochs": 40}}, random_state=0
    )
    novices = table.subset(np.flatnonzero(~expert)[:60])
    settings = FeedbackSettings(frozen=("drill_speed",))
    problem = FeedbackProblem(bundle.scale(novices.X), bundle.constraints(settings))
    names = bundle.feature_names
    assert [names[j] for j in np.flatnonzero(problem.mutable)] == ["drill_force"]
    methods = ["nnfb", "nnfb-paper", "exhaustive", "ilp"]
    run = generate_feedback(bundle, novices, methods=methods, settings=settings)
    for method in methods:
        records = [r for r in run if r.method == method and r.predicted_novice]
        assert records, method
        assert all({c.feature for c in r.changes} <= {"drill_force"} for r in records), method
        assert not [r for r in records if r.outcome == "no_change"], method


def test_a_relation_dividing_by_a_range_that_reaches_zero_warns_nothing():
    """Speed = length / duration with duration allowed down to 0: candidates at duration 0 have an infinite speed.
    They are never allowed (the answer is right), but numpy's "invalid value encountered in matmul" reached the
    terminal three times per run of feedback, report and stream."""
    import warnings

    from nnfb.bundle import train_bundle
    from nnfb.data import validate_frame
    from nnfb.schema import Schema

    expert, frame = speed_table(seed=7, n=1200, force=(0.5, 0.5))
    features = {"stroke_length": {}, "drill_speed": {"derived": "stroke_length / duration"}}
    features |= {"duration": {"lower": 0.0, "upper": 5.0}, "drill_force": {}}
    table = validate_frame(frame, name="zero.csv", schema=Schema.from_dict({"version": 2, "features": features}))
    bundle = train_bundle(table, kinds=("nn",), params={"nn": {"hidden_size": 16, "max_epochs": 20}}, random_state=0)
    novices = table.subset(np.flatnonzero(~expert)[:40])
    settings = FeedbackSettings.create(bounds={"duration": (0.0, 1.0)})
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        run = generate_feedback(bundle, novices, methods=["nnfb", "nnfb-paper"], settings=settings)
    assert all(np.isfinite(c.to_value) for r in run for c in r.changes)


def test_a_baseline_change_a_relation_carries_out_of_range_says_so():
    """RR sets a random length, which moves speed (= length / duration) as a consequence, often outside its
    range: the change is refused. Its record said "No change within the allowed ranges makes this stroke more
    expert-like … widen the ranges", which is false — RR did not search; its one draw was not allowed."""
    from nnfb.bundle import train_bundle
    from nnfb.data import validate_frame

    expert, frame = speed_table(seed=9, n=1200, force=(0.6, 0.35))
    table = validate_frame(frame, name="relation.csv", schema=speed_relation_schema(force="drill_force"))
    bundle = train_bundle(table, kinds=("nn", "forest"), params={"forest": {"n_estimators": 10}}, random_state=0)
    novices = table.subset(np.flatnonzero(~expert)[:200])
    run = generate_feedback(bundle, novices, methods="rr", random_state=1)
    nothing = [r for r in run if r.predicted_novice and not r.changes]
    assert nothing, "some random change should leave speed's range here"
    for r in nothing:
        assert r.outcome == "no_change"
        assert r.message.startswith("This method's change would move drill speed outside its allowed range"), r.message
