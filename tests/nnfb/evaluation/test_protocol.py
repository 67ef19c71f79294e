"""The protocol (nnfb.evaluation.protocol): no leak into training, its output, seeds, parallel folds, progress."""

from __future__ import annotations

import warnings

import numpy as np
import pytest

import nnfb.evaluation.steps as protocol
from nnfb.constraints import FeedbackSettings
from nnfb.errors import InputError
from nnfb.evaluation import CLASSIFIERS, FoldOptions, resolve_methods, run_protocol, tables_markdown
from nnfb.methods import METHODS
from nnfb.methods.base import FeedbackMethod, SearchOutput
from tests.nnfb.evaluation.conftest import FAST, METHODS_USED, MODEL_PARAMS, without_timings


def test_no_test_novice_stroke_reaches_training(table, monkeypatch):
    seen = []
    real_train_bundle = protocol.train_bundle
    real_classifiers = protocol.train_classifiers

    def spy_bundle(train_table, **kwargs):
        seen.append(("bundle", set(train_table.column_or_none("participant")), len(train_table)))
        return real_train_bundle(train_table, **kwargs)

    def spy_classifiers(X, y, **kwargs):
        seen.append(("classifiers", None, len(X)))
        return real_classifiers(X, y, **kwargs)

    monkeypatch.setattr(protocol, "train_bundle", spy_bundle)
    monkeypatch.setattr(protocol, "train_classifiers", spy_classifiers)
    options = FoldOptions(settings=FeedbackSettings(), model_params=MODEL_PARAMS, svm_train_size=200, latency_strokes=0)
    fold = protocol.evaluate_fold(table, "N05", ("rr",), options)
    n_novice = int((table.frame["participant"] == "N05").sum())
    (_, participants, n_bundle), (_, _, n_classifiers) = seen
    assert "N05" not in participants and participants == set(fold.train_participants)
    assert n_bundle == n_classifiers == len(table) - n_novice == fold.n_train
    assert fold.n_test == fold.n_evaluated == n_novice


def test_result_has_one_fold_per_novice_and_every_method_and_classifier(result, table):
    assert len(result.folds) == 2
    assert result.methods == METHODS_USED
    for fold in result.folds:
        assert fold.novice not in fold.train_participants
        assert fold.n_train + fold.n_test == len(table)
        assert fold.n_evaluated == min(fold.n_test, FAST["max_test_strokes"])
        assert set(fold.baseline) == set(CLASSIFIERS)
        assert [m.method for m in fold.methods] == list(METHODS_USED)
        for scores in fold.methods:
            assert tuple(scores.effectiveness) == CLASSIFIERS
            assert all(0.0 <= v <= 1.0 for v in scores.effectiveness.values())
            assert scores.n_strokes == fold.n_evaluated
            assert scores.violations == 0
            assert 0 <= scores.mean_changes <= 1  # C = 1
            assert scores.seconds_mean >= 0 and scores.latency_mean >= 0


def test_nnfb_beats_random_changes_on_its_own_model(result):
    if "nnfb" not in result.methods or "rr" not in result.methods:
        pytest.skip("needs nnfb and rr")
    for fold in result.folds:
        assert fold.method("nnfb").own_share_expert > fold.method("rr").own_share_expert


def test_same_seed_same_numbers(result, table):
    again = run_protocol(table, test_novices=2, methods=METHODS_USED, random_state=5, **FAST)
    assert without_timings(again.to_dict()) == without_timings(result.to_dict())


def test_parallel_folds_give_the_same_numbers_and_report_progress(result, table):
    # A fold's numbers depend only on (data, novice, seed, parameters): rr alone, in worker processes, must
    # reproduce rr's numbers from the sequential run with more methods.
    calls = []
    parallel = run_protocol(
        table,
        test_novices=2,
        methods=("rr",),
        random_state=5,
        n_jobs=2,
        progress=lambda done, total, message: calls.append((done, total, message)),
        **FAST,
    )
    for fold, reference in zip(parallel.folds, result.folds, strict=True):
        assert fold.novice == reference.novice and fold.baseline == reference.baseline
        assert without_timings(fold.method("rr").to_dict()) == without_timings(reference.method("rr").to_dict())
    assert calls[0][:2] == (0, 6) and calls[-1][:2] == (6, 6)
    assert [c[0] for c in calls] == list(range(7))


def test_progress_is_reported_step_by_step(table):
    calls = []
    run_protocol(
        table,
        test_novices=1,
        methods=("rr",),
        random_state=0,
        progress=lambda done, total, message: calls.append((done, total, message)),
        **FAST,
    )
    assert [c[0] for c in calls] == [0, 1, 2, 3]
    assert all(c[1] == 3 for c in calls) and "rr" in calls[-1][2]


class _Broken(FeedbackMethod, model_kind="nn"):
    """Deliberately broken methods: ``breaks`` spoils the strokes' own values."""

    def breaks(self, X_f: np.ndarray, problem) -> None:
        raise NotImplementedError

    def search(self, model, problem, rng):
        X_f = problem.X.copy()
        self.breaks(X_f, problem)
        return SearchOutput(X_f, np.zeros(problem.n_strokes))


class _TwoChanges(_Broken, name="two_changes"):
    """Changes two features although C = 1, one of them far outside its bounds."""

    def breaks(self, X_f, problem):
        X_f[:, 0] = 5.0
        X_f[:, 1] = 0.5 * (problem.constraints.lower[1] + problem.constraints.upper[1]) + 0.01


class _NotFinite(_Broken, name="not_finite"):
    def breaks(self, X_f, problem):
        X_f[::2, 2] = np.nan


def test_a_method_that_breaks_a_constraint_is_counted_not_raised(table, monkeypatch):
    monkeypatch.setitem(METHODS, _TwoChanges.name, _TwoChanges)
    monkeypatch.setitem(METHODS, _NotFinite.name, _NotFinite)
    out = run_protocol(table, test_novices=1, methods=("rr", "two_changes", "not_finite"), random_state=0, **FAST)
    (fold,) = out.folds
    broken = fold.method("two_changes")
    assert broken.violations == fold.n_evaluated
    assert all(v == 0.0 for v in broken.effectiveness.values())
    assert broken.plausibility == 0.0 and broken.own_share_expert == 0.0
    assert any("changes > C" in r for r in broken.violation_examples)
    assert any("outside bounds" in r for r in broken.violation_examples)
    half = fold.method("not_finite")
    assert half.violations == (fold.n_evaluated + 1) // 2
    assert "non-finite value" in half.violation_examples[0]
    assert fold.method("rr").violations == 0
    assert "| two_changes |" in tables_markdown([out])


def test_methods_are_names_or_configured_instances():
    variant = METHODS["nnfb"](lam=0.2)
    variant.name = "nnfb-strong"
    resolved = resolve_methods(["rr,nnfb", variant], {"nnfb": {"lam": 0.01}})
    assert [m.name for m in resolved] == ["rr", "nnfb", "nnfb-strong"]
    assert resolved[1].lam == 0.01 and resolved[2].lam == 0.2
    with pytest.raises(InputError, match="given twice"):
        resolve_methods(["nnfb", METHODS["nnfb"]()])
    with pytest.raises(InputError, match="Unknown method"):
        resolve_methods(["nope"])


def test_the_evaluation_network_trains_on_a_small_fold_without_a_warning():
    """A fold of fewer than 512 strokes (a small table): scikit-learn clips the MLP's batches of 512 to the fold
    and said so, 'warning: UserWarning: Got `batch_size` less than 1 or larger than sample size. It is going to be
    clipped' on benchmark's standard error. The batches are clipped as before (the same network)."""
    from nnfb.evaluation.classifiers import train_classifiers

    rng = np.random.default_rng(0)
    y = np.repeat([0, 1], 150)
    X = rng.normal(size=(300, 3)) + y[:, None]
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        fitted = train_classifiers(X, y, random_state=0, svm_train_size=5000)
    assert [str(w.message) for w in caught] == []
    assert fitted["NN"].batch_size == 512  # the recorded configuration (describe_classifiers) still holds
