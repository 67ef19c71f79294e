"""The advice selection: constraints hold, it agrees with brute force, λ only shrinks, outcomes are honest."""

from __future__ import annotations

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from nnfb.advice import AdviceSettings, ExpertProfile, Network, confidence, drivers, log_confidence, select

M = 4


def random_network(seed: int, hidden: int = 16) -> Network:
    rng = np.random.default_rng(seed)
    return Network(
        rng.normal(0, 2, (hidden, M)), rng.normal(0, 1, hidden), rng.normal(0, 1, hidden), float(rng.normal())
    )


def profile(seed: int) -> ExpertProfile:
    rng = np.random.default_rng(seed + 1)
    experts = rng.uniform(0.2, 0.8, (300, M))
    return ExpertProfile.from_table(np.quantile(experts, np.linspace(0, 1, 101), axis=0))


def problem(seed: int, n: int = 12):
    rng = np.random.default_rng(seed + 2)
    x0 = rng.uniform(0, 1, (n, M))
    lower = np.broadcast_to(rng.uniform(0.0, 0.3, M), (n, M)).copy()
    upper = np.broadcast_to(rng.uniform(0.7, 1.0, M), (n, M)).copy()
    return x0, lower, upper


def sizes(choice, x0, prof):
    return (np.abs(choice.target - x0) / prof.iqr).sum(axis=1)


@settings(max_examples=40, deadline=None)
@given(
    seed=st.integers(0, 10_000), c=st.integers(1, 2), lam=st.sampled_from([0.0, 0.1, 1.0]), frozen=st.integers(0, M - 1)
)
def test_targets_obey_every_constraint(seed, c, lam, frozen):
    net, prof = random_network(seed), profile(seed)
    x0, lower, upper = problem(seed)
    changeable = np.ones(M, dtype=bool)
    changeable[frozen] = False
    choice = select(net, x0, lower, upper, changeable, c, prof, AdviceSettings(lam=lam, grid_size=9))
    changed = np.abs(choice.target - x0) > 1e-9
    assert (changed.sum(axis=1) <= c).all()
    assert not changed[:, frozen].any()
    assert ((choice.target >= lower - 1e-9) | ~changed).all() and ((choice.target <= upper + 1e-9) | ~changed).all()
    # reached means the network rates the target expert-like; no_change means nothing changed
    margin = net.margin(choice.target)
    np.testing.assert_allclose(margin, choice.margin, atol=1e-4)
    searched = choice.outcome != "no_change"
    assert np.array_equal(choice.outcome[searched] == "reached", margin[searched] >= -1e-6)
    assert not changed[choice.outcome == "no_change"].any()
    # never worse than the stroke itself
    assert (margin >= net.margin(x0) - 1e-6).all()


@settings(max_examples=30, deadline=None)
@given(seed=st.integers(0, 10_000))
def test_single_change_agrees_with_brute_force_over_the_grid(seed):
    """With λ = 0 and no plausibility term, the pick is the grid point of highest confidence (brute force; where
    the network saturates, equal confidences may go to the smaller change)."""
    net, prof = random_network(seed), profile(seed)
    x0, lower, upper = problem(seed, n=6)
    grid = 7
    choice = select(net, x0, lower, upper, np.ones(M, bool), 1, prof, AdviceSettings(plausibility=0.0, grid_size=grid))
    for i in range(len(x0)):
        best_margin = net.margin(x0[i : i + 1])[0]
        for j in range(M):
            for v in np.linspace(lower[i, j], upper[i, j], grid):
                candidate = x0[i].copy()
                candidate[j] = v
                value = net.margin(candidate[None])[0]
                if value > best_margin + 1e-6:
                    best_margin = value
        picked = log_confidence(net.margin(choice.target[i : i + 1]))[0]
        assert picked >= log_confidence(np.array([best_margin]))[0] - 1e-6


@settings(max_examples=30, deadline=None)
@given(seed=st.integers(0, 10_000), c=st.integers(1, 2))
def test_raising_lambda_never_makes_a_suggestion_larger(seed, c):
    net, prof = random_network(seed), profile(seed)
    x0, lower, upper = problem(seed)
    previous = None
    for lam in (0.0, 0.01, 0.1, 0.3, 1.0, 3.0, 10.0):
        current = sizes(
            select(net, x0, lower, upper, np.ones(M, bool), c, prof, AdviceSettings(lam=lam, grid_size=9)), x0, prof
        )
        if previous is not None:
            assert (current <= previous + 1e-9).all()
        previous = current


def test_smaller_preferred_only_when_lambda_chose_a_smaller_change():
    rng = np.random.default_rng(3)
    net, prof = random_network(3), profile(3)
    x0 = rng.uniform(0, 1, (200, M))
    lower, upper = np.zeros((200, M)), np.ones((200, M))
    at_zero = select(net, x0, lower, upper, np.ones(M, bool), 1, prof, AdviceSettings(lam=0.0))
    assert "smaller_preferred" not in set(at_zero.outcome)
    large = select(net, x0, lower, upper, np.ones(M, bool), 1, prof, AdviceSettings(lam=50.0))
    smaller = large.outcome == "smaller_preferred"
    assert smaller.any()
    reach_size = (np.abs(large.reaching[smaller] - x0[smaller]) / prof.iqr).sum(axis=1)
    assert (sizes(large, x0, prof)[smaller] < reach_size).all()
    assert (large.reaching_margin[smaller] >= 0).all() and (large.margin[smaller] < 0).all()


def hopeless_network(seed: int) -> Network:
    """A network no single change convinces: its output bias keeps every margin far below 0."""
    net = random_network(seed)
    return Network(net.W1T.T, net.b1, net.w, net.c - 100.0)


@settings(max_examples=20, deadline=None)
@given(seed=st.integers(0, 10_000))
def test_lambda_also_shrinks_the_step_of_a_stroke_no_change_fixes_and_the_closest_is_kept(seed):
    net, prof = hopeless_network(seed), profile(seed)
    x0, lower, upper = problem(seed, n=30)
    at_zero = select(net, x0, lower, upper, np.ones(M, bool), 1, prof, AdviceSettings(lam=0.0, grid_size=9))
    stuck = at_zero.outcome == "not_reached"
    assert stuck.any() and not (at_zero.outcome == "reached").any()
    assert np.isnan(at_zero.closest).all()  # at λ = 0 the suggestion is the closest attempt itself
    previous = sizes(at_zero, x0, prof)
    for lam in (0.1, 1.0, 10.0, 100.0):
        choice = select(net, x0, lower, upper, np.ones(M, bool), 1, prof, AdviceSettings(lam=lam, grid_size=9))
        np.testing.assert_array_equal(choice.outcome, at_zero.outcome)  # λ changes the step, not the verdict
        current = sizes(choice, x0, prof)
        assert (current <= previous + 1e-9).all()
        previous = current
        # Where λ chose a smaller step, the closest attempt is the λ = 0 suggestion, with its margin.
        smaller = ~np.isnan(choice.closest).any(axis=1)
        assert (smaller <= stuck).all()
        np.testing.assert_allclose(choice.closest[smaller], at_zero.target[smaller])
        np.testing.assert_allclose(choice.closest_margin[smaller], at_zero.margin[smaller])
        if smaller.any():
            np.testing.assert_allclose(net.margin(choice.closest[smaller]), choice.closest_margin[smaller], atol=1e-3)
        assert np.isnan(choice.closest[~smaller]).all()
        assert (current[smaller] < sizes(at_zero, x0, prof)[smaller]).all()
    assert smaller.any()  # at λ = 100 some stroke gets a smaller step


def test_nothing_allowed_means_no_change():
    net, prof = random_network(1), profile(1)
    x0, lower, upper = problem(1)
    choice = select(net, x0, lower, upper, np.zeros(M, bool), 1, prof, AdviceSettings())
    assert set(choice.outcome) == {"no_change"} and np.array_equal(choice.target, x0)


def test_consequences_are_applied_checked_and_not_counted_against_c():
    net, prof = random_network(5), profile(5)
    x0, lower, upper = problem(5)

    # column 3 = mean of columns 0 and 1 (a stand-in relation); it is never changed directly
    def consequences(base, cand):
        out = cand.copy()
        out[..., 3] = base[..., 3] + (cand[..., 0] - base[..., 0]) / 2
        return out

    dependants = np.zeros((M, M), dtype=bool)
    dependants[0, 3] = True
    changeable = np.array([True, True, True, False])
    lower[:, 3], upper[:, 3] = -10, 10
    settings = AdviceSettings(grid_size=9)
    relation = {"consequences": consequences, "dependants": dependants}
    choice = select(net, x0, lower, upper, changeable, 1, prof, settings, **relation)
    moved_0 = np.abs(choice.target[:, 0] - x0[:, 0]) > 1e-9
    np.testing.assert_allclose(
        choice.target[moved_0, 3], x0[moved_0, 3] + (choice.target[moved_0, 0] - x0[moved_0, 0]) / 2
    )
    assert (np.abs(choice.target[~moved_0, 3] - x0[~moved_0, 3]) < 1e-12).all()
    # a frozen derived metric forbids every change that would move it
    frozen_derived = np.array([0, 0, 0, 1], bool)  # metric 3 may not move
    frozen = select(net, x0, lower, upper, changeable, 1, prof, settings, **relation, frozen_derived=frozen_derived)
    assert (np.abs(frozen.target[:, 0] - x0[:, 0]) < 1e-12).all()


def test_alternatives_change_other_metrics_and_are_ranked():
    net, prof = random_network(7), profile(7)
    x0, lower, upper = problem(7)
    choice = select(net, x0, lower, upper, np.ones(M, bool), 1, prof, AdviceSettings(grid_size=9))
    for i, alternatives in enumerate(choice.alternatives):
        main = set(np.flatnonzero(np.abs(choice.target[i] - x0[i]) > 1e-9))
        seen = set()
        for target, margin in alternatives:
            changed = frozenset(np.flatnonzero(np.abs(target - x0[i]) > 1e-9))
            assert changed and changed != frozenset(main) and changed not in seen
            seen.add(changed)
            assert abs(net.margin(target[None])[0] - margin) < 1e-4
        assert len(alternatives) <= 3


def test_drivers_name_every_metric_frozen_or_not():
    net, prof = random_network(9), profile(9)
    x0, _, _ = problem(9)
    effect = drivers(net, x0, prof)
    assert effect.shape == x0.shape
    j = 2
    moved = x0.copy()
    moved[:, j] = prof.median[j]
    np.testing.assert_allclose(effect[:, j], confidence(net.margin(moved)) - confidence(net.margin(x0)), atol=1e-5)
