"""β, the weight of the experts' typicality in NNFB's advice, chosen per training table (:mod:`nnfb.plausibility`)."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from nnfb import FeedbackProblem, FeedbackSettings, generate_feedback, load_strokes
from nnfb.bundle import train_bundle
from nnfb.constraints import Constraints
from nnfb.data import EXPERT
from nnfb.errors import BundleError, InputError
from nnfb.methods.nnfb import NNFB
from nnfb.plausibility import (
    DEFAULT_PLAUSIBILITY,
    EDGE_LIMIT,
    PLAUSIBILITY_GRID,
    SAMPLE_STROKES,
    PlausibilityChoice,
    choose_plausibility,
    chosen_by_user,
    model_plausibility,
    share_on_edge,
    user_choice,
    within_edge_limit,
)
from nnfb.results import NOVICE_THRESHOLD
from tests.nnfb import unseen_tables


@pytest.fixture(scope="module")
def three(tmp_path_factory):
    """A three-metric table unlike the sample, whose network's confidence keeps rising towards the experts' edge:
    at the sample's β most suggestions sit exactly on it."""
    train_path, session_path = unseen_tables.write(unseen_tables.three(), tmp_path_factory.mktemp("three"))
    table = load_strokes(train_path, require_labels=True)
    return table, train_bundle(table, kinds=("nn",), random_state=0), session_path


def _advised_novices(bundle, table, rows):
    X = bundle.scale(table.X[rows])
    return FeedbackProblem(X, bundle.constraints(FeedbackSettings()))


def _edge_share(bundle, problem, beta):
    output = NNFB(plausibility=beta).search(bundle.model("nn"), problem, np.random.default_rng(0))
    return share_on_edge(problem, problem.finalise(output.X_f))


def test_the_bundle_records_the_smallest_beta_of_the_grid_that_keeps_suggestions_off_the_edge(three):
    table, bundle, _ = three
    advice = bundle.advice
    beta, trials = advice["plausibility"], advice["plausibility_trials"]["on_edge"]
    tried = [b for b, _ in trials]
    assert tried == list(PLAUSIBILITY_GRID[: len(tried)])  # in order, stopping at the first that meets the limit
    shares = dict(trials)
    assert within_edge_limit(advice) == (shares[beta] <= EDGE_LIMIT)
    if shares[beta] <= EDGE_LIMIT:
        assert all(shares[b] > EDGE_LIMIT for b in tried if b < beta) and tried[-1] == beta
    else:  # none met it: all were tried, and the chosen one has the fewest on an edge
        assert tried == list(PLAUSIBILITY_GRID) and shares[beta] == min(shares.values())
    # The case this exists for: the sample's β puts more than the limit on an edge of this table.
    assert (
        tried[0] == DEFAULT_PLAUSIBILITY and shares[DEFAULT_PLAUSIBILITY] > EDGE_LIMIT and beta > DEFAULT_PLAUSIBILITY
    )


def test_the_recorded_shares_are_what_nnfb_gives_on_the_training_novices(three):
    """Recompute the rule by brute force: every novice stroke the network rates novice, every β of the grid."""
    table, bundle, _ = three
    network = bundle.model("nn")
    novice = np.flatnonzero(
        (table.labels != EXPERT) & (network.expert_probability(bundle.scale(table.X)) < NOVICE_THRESHOLD)
    )
    assert bundle.advice["plausibility_trials"]["strokes"] == min(novice.size, 500)
    choice = choose_plausibility(bundle, table, random_state=0)
    assert choice is not None and choice.to_dict() == {k: bundle.advice[k] for k in choice.to_dict()}
    if novice.size <= 500:  # then the sample is every such stroke, and the shares can be recomputed here
        problem = _advised_novices(bundle, table, novice)
        for beta, share in bundle.advice["plausibility_trials"]["on_edge"]:
            assert _edge_share(bundle, problem, beta) == pytest.approx(share, abs=1e-6)


def _full_search_choice(bundle, table, random_state=0):
    """The choice as it was first written: NNFB's whole search (alternatives, the C + 1 check) at each β."""
    network = bundle.model("nn")
    X = bundle.scale(table.X)
    novice = np.flatnonzero((table.labels != EXPERT) & (network.expert_probability(X) < NOVICE_THRESHOLD))
    rng = np.random.default_rng([random_state, 0x5EED])
    rows = np.sort(rng.choice(novice, size=min(SAMPLE_STROKES, novice.size), replace=False))
    problem = FeedbackProblem(X[rows], bundle.constraints(FeedbackSettings()))
    shares = []
    for beta in PLAUSIBILITY_GRID:
        share = _edge_share(bundle, problem, beta)
        shares.append((beta, 0.0 if np.isnan(share) else share))
        if shares[-1][1] <= EDGE_LIMIT:
            break
    within = [b for b, s in shares if s <= EDGE_LIMIT]
    chosen = within[0] if within else min(shares, key=lambda s: (s[1], s[0]))[0]
    return PlausibilityChoice(chosen, tuple(shares), int(rows.size)), problem


@pytest.fixture(scope="module")
def constant_expert(tmp_path_factory):
    """A table on which the choice tries every β of the grid (none meets the limit before 2)."""
    train_path, _ = unseen_tables.write(unseen_tables.constant_expert(), tmp_path_factory.mktemp("constant"))
    table = load_strokes(train_path, require_labels=True)
    return table, train_bundle(table, kinds=("nn",), random_state=0)


@pytest.mark.parametrize("name", ["three", "constant_expert"])
def test_the_lean_choice_gives_the_full_searchs_targets_trials_and_beta(name, request):
    """choose_plausibility rates NNFB's main targets only (NNFB.main_targets): they must be the targets of the
    whole search at every β of the grid, so the trials and the β chosen are the same to the last digit."""
    table, bundle = request.getfixturevalue(name)[:2]
    full, problem = _full_search_choice(bundle, table)
    assert choose_plausibility(bundle, table, random_state=0) == full
    assert len(full.edge_shares) > 1  # more than one β was compared
    network = bundle.model("nn")
    for beta in PLAUSIBILITY_GRID:
        searched = NNFB(plausibility=beta).search(network, problem, np.random.default_rng(0)).X_f
        assert np.array_equal(NNFB(plausibility=beta).main_targets(network, problem), searched), beta


def test_main_targets_keep_nnfbs_chunks(three, monkeypatch):
    """Strokes of a chunk share a selection call: main_targets must cut the strokes where search does."""
    table, bundle, _ = three
    network = bundle.model("nn")
    problem = _advised_novices(bundle, table, np.flatnonzero(table.labels != EXPERT)[:40])
    monkeypatch.setattr(NNFB, "chunk_size", 16)
    calls = []
    original = NNFB._chooser

    def spy(self, model, part):
        calls.append(part.n_strokes)
        return original(self, model, part)

    monkeypatch.setattr(NNFB, "_chooser", spy)
    lean = NNFB().main_targets(network, problem)
    assert calls == [16, 16, 8]
    calls.clear()
    assert np.array_equal(lean, NNFB().search(network, problem, np.random.default_rng(0)).X_f) and calls == [16, 16, 8]


def test_default_nnfb_uses_the_bundles_beta_and_an_explicit_one_wins(three):
    table, bundle, session_path = three
    session = load_strokes(session_path, features=bundle.feature_names)
    beta = bundle.advice["plausibility"]

    def messages(b, **params):
        run = generate_feedback(b, session, methods="nnfb", method_params={"nnfb": params} if params else None)
        return [r.message for r in run.results], run.settings["method_params"]["nnfb"]["plausibility"]

    default, applied = messages(bundle)
    assert applied == beta  # the record says which β was applied
    assert messages(bundle, plausibility=beta) == (default, beta)
    explicit, applied = messages(bundle, plausibility=DEFAULT_PLAUSIBILITY)
    assert applied == DEFAULT_PLAUSIBILITY and explicit != default


def test_a_bundle_saved_before_the_rule_keeps_the_old_default(three, tmp_path):
    table, bundle, session_path = three
    older = dataclasses.replace(
        bundle, advice={k: v for k, v in bundle.advice.items() if not k.startswith("plausibility")}
    )
    reloaded = type(bundle).load(older.save(tmp_path / "older"))
    assert "plausibility" not in reloaded.advice
    session = load_strokes(session_path, features=bundle.feature_names)
    run = generate_feedback(reloaded, session, methods="nnfb")
    same = generate_feedback(bundle, session, methods="nnfb", method_params={"nnfb": {"plausibility": 0.1}})
    assert run.settings["method_params"]["nnfb"]["plausibility"] == DEFAULT_PLAUSIBILITY
    assert [r.message for r in run.results] == [r.message for r in same.results]


def test_the_choice_is_reproducible_and_saved_with_the_bundle(three, tmp_path):
    table, bundle, _ = three
    again = train_bundle(table, kinds=("nn",), random_state=0)
    assert again.advice == bundle.advice
    assert type(bundle).load(bundle.save(tmp_path / "m")).advice == bundle.advice


def test_a_beta_fixed_at_training_is_recorded_as_the_users_saved_and_applied(three, tmp_path):
    table, chosen, session_path = three
    fixed = train_bundle(table, kinds=("nn",), random_state=0, plausibility=0.3)
    assert {k: v for k, v in fixed.advice.items() if k.startswith("plausibility")} == user_choice(0.3)
    assert chosen_by_user(fixed.advice) and not chosen_by_user(chosen.advice)
    assert (
        model_plausibility(fixed.advice) == 0.3 and model_plausibility(chosen.advice) == chosen.advice["plausibility"]
    )
    assert model_plausibility({}) == DEFAULT_PLAUSIBILITY  # a bundle saved before the rule
    assert fixed.model_id != chosen.model_id  # other advice, other model
    reloaded = type(fixed).load(fixed.save(tmp_path / "fixed"))
    assert reloaded.advice == fixed.advice and reloaded.model_id == fixed.model_id
    session = load_strokes(session_path, features=fixed.feature_names)
    run = generate_feedback(reloaded, session, methods="nnfb")
    same = generate_feedback(chosen, session, methods="nnfb", method_params={"nnfb": {"plausibility": 0.3}})
    assert run.settings["method_params"]["nnfb"]["plausibility"] == 0.3
    assert [r.message for r in run.results] == [r.message for r in same.results]


@pytest.mark.parametrize("beta", [-0.1, float("nan"), float("inf"), 2e6])
def test_a_fixed_beta_out_of_range_is_refused_before_training(three, beta, monkeypatch):
    table, _, _ = three
    with pytest.raises(InputError, match=r"typical of experts \(β\) must be a number from 0 to 1e\+06"):
        user_choice(beta)

    def no_training(table):
        raise AssertionError("the table was checked for training before the β")

    monkeypatch.setattr("nnfb.bundle.training.check_training_table", no_training)
    with pytest.raises(InputError, match="must be a number from 0"):
        train_bundle(table, kinds=("nn",), random_state=0, plausibility=beta)


def test_a_bundle_whose_beta_says_another_origin_is_refused(three, tmp_path):
    _, bundle, _ = three
    odd = dataclasses.replace(bundle, advice={**bundle.advice, "plausibility_chosen_by": "someone"})
    with pytest.raises(BundleError, match="advice.plausibility_chosen_by must be 'user'"):
        type(bundle).load(odd.save(tmp_path / "odd"))


def test_a_bundle_without_a_network_records_no_beta(three):
    table, _, _ = three
    forest_only = train_bundle(table, kinds=("forest",), random_state=0)
    assert "plausibility" not in forest_only.advice and choose_plausibility(forest_only, table, 0) is None


def test_on_the_unseen_table_the_default_advice_keeps_off_the_edge_for_a_new_trainee(three):
    """The session is a participant the table does not hold: the β chosen on training strokes carries over (the
    issue's target is at most 10 % of suggested values exactly on an edge of the applied range)."""
    _, bundle, session_path = three
    session = load_strokes(session_path, features=bundle.feature_names)
    X = bundle.scale(session.X)
    novice = X[bundle.model("nn").expert_probability(X) < NOVICE_THRESHOLD]
    problem = FeedbackProblem(novice, bundle.constraints(FeedbackSettings()))
    chosen = _edge_share(bundle, problem, bundle.advice["plausibility"])
    assert chosen <= 0.10 < _edge_share(bundle, problem, DEFAULT_PLAUSIBILITY)


def _constraints(lower, upper):
    m = len(lower)
    return Constraints(
        np.asarray(lower, float), np.asarray(upper, float), np.ones(m, bool), 1, tuple(f"f{j}" for j in range(m))
    )


@settings(max_examples=60, deadline=None)
@given(st.data())
def test_share_on_edge_counts_changed_values_on_a_bound_of_a_range_wider_than_one_value(data):
    n, m = data.draw(st.integers(1, 6)), data.draw(st.integers(1, 4))
    grid = st.sampled_from([0.0, 0.25, 0.5, 0.75, 1.0])
    lower = np.array(data.draw(st.lists(st.sampled_from([0.0, 0.25, 0.5]), min_size=m, max_size=m)))
    upper = np.maximum(lower, data.draw(st.lists(st.sampled_from([0.5, 0.75, 1.0]), min_size=m, max_size=m)))
    X = np.array(data.draw(st.lists(st.lists(grid, min_size=m, max_size=m), min_size=n, max_size=n)))
    X_f = np.clip(
        np.array(data.draw(st.lists(st.lists(grid, min_size=m, max_size=m), min_size=n, max_size=n))), lower, upper
    )
    problem = FeedbackProblem(X, _constraints(lower, upper))
    counted = [
        X_f[i, j] in (lower[j], upper[j])
        for i in range(n)
        for j in range(m)
        if X_f[i, j] != X[i, j] and upper[j] > lower[j]
    ]
    share = share_on_edge(problem, X_f)
    assert (np.isnan(share) and not counted) or share == pytest.approx(np.mean(counted))
