"""The evaluation protocol (nnfb.evaluation), its figures and ``python -m nnfb benchmark``, on tiny data."""

from __future__ import annotations

import json
import time

import numpy as np
import pandas as pd
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import nnfb.evaluation as evaluation
from nnfb.bundle import train_bundle
from nnfb.cli import main
from nnfb.constraints import FeedbackSettings
from nnfb.data import validate_frame
from nnfb.errors import InputError
from nnfb.evaluation import (
    CLASSIFIERS,
    choose_test_novices,
    effectiveness_summary,
    lambda_sweep,
    load_results,
    novice_participants,
    results_to_json,
    run_protocol,
    table1,
    table2,
    tables_markdown,
)
from nnfb.methods import METHODS
from nnfb.methods.base import FeedbackMethod, SearchOutput
from nnfb.plots.evaluation import effectiveness_vs_time, lambda_curve
from tests.conftest import make_table

# Small models so that a whole fold trains in about a second.
MODEL_PARAMS = {"nn": {"hidden_size": 16, "max_epochs": 8}, "forest": {"n_estimators": 15, "max_depth": 4}}
FAST = dict(model_params=MODEL_PARAMS, svm_train_size=200, latency_strokes=2, max_test_strokes=60)
METHODS_USED = ("nnfb", "rr", "sv")
TIMING_KEYS = {"seconds_mean", "seconds_std", "latency_mean", "latency_std", "train_seconds", "seconds"}


@pytest.fixture(scope="module")
def table():
    return make_table(n=900, seed=3)


@pytest.fixture(scope="module")
def result(table):
    return run_protocol(table, test_novices=2, methods=METHODS_USED, random_state=5, **FAST)


def _without_timings(value):
    if isinstance(value, dict):
        return {k: _without_timings(v) for k, v in value.items() if k not in TIMING_KEYS}
    if isinstance(value, list):
        return [_without_timings(v) for v in value]
    return value


# -- folds -----------------------------------------------------------------------------------------------------
def test_novices_are_the_participants_labelled_novice(table):
    assert novice_participants(table) == ("N04", "N05", "N06", "N07")


def test_choice_of_test_novices_is_seeded(table):
    first = choose_test_novices(table, 2, random_state=1)
    assert first == choose_test_novices(table, 2, random_state=1)
    assert len(set(first)) == 2 and set(first) <= set(novice_participants(table))
    picks = {choose_test_novices(table, 2, random_state=s) for s in range(12)}
    assert len(picks) > 1  # the seed matters


@pytest.mark.parametrize("n", [0, 4, 9])
def test_too_many_or_too_few_test_novices_is_an_input_error(table, n):
    with pytest.raises(InputError, match="test novice|at least 1"):
        choose_test_novices(table, n)


def test_a_table_without_participants_is_an_input_error(table):
    frame = table.frame.drop(columns=["participant"])
    with pytest.raises(InputError, match="no 'participant' column"):
        run_protocol(validate_frame(frame, name="anon.csv"), test_novices=1)


def test_no_test_novice_stroke_reaches_training(table, monkeypatch):
    seen = []
    real_train_bundle = evaluation.train_bundle
    real_classifiers = evaluation.train_classifiers

    def spy_bundle(train_table, **kwargs):
        seen.append(("bundle", set(train_table.column_or_none("participant")), len(train_table)))
        return real_train_bundle(train_table, **kwargs)

    def spy_classifiers(X, y, **kwargs):
        seen.append(("classifiers", None, len(X)))
        return real_classifiers(X, y, **kwargs)

    monkeypatch.setattr(evaluation, "train_bundle", spy_bundle)
    monkeypatch.setattr(evaluation, "train_classifiers", spy_classifiers)
    fold = evaluation.evaluate_fold(
        table, "N05", methods=("rr",), settings=FeedbackSettings(), model_params=MODEL_PARAMS, svm_train_size=200,
        latency_strokes=0,
    )
    n_novice = int((table.frame["participant"] == "N05").sum())
    (_, participants, n_bundle), (_, _, n_classifiers) = seen
    assert "N05" not in participants and participants == set(fold.train_participants)
    assert n_bundle == n_classifiers == len(table) - n_novice == fold.n_train
    assert fold.n_test == fold.n_evaluated == n_novice


# -- the protocol's output -------------------------------------------------------------------------------------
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
    assert _without_timings(again.to_dict()) == _without_timings(result.to_dict())


def test_parallel_folds_give_the_same_numbers_and_report_progress(result, table):
    # A fold's numbers depend only on (data, novice, seed, parameters): rr alone, in worker processes, must
    # reproduce rr's numbers from the sequential run with more methods.
    calls = []
    parallel = run_protocol(
        table, test_novices=2, methods=("rr",), random_state=5, n_jobs=2,
        progress=lambda done, total, message: calls.append((done, total, message)), **FAST,
    )
    for fold, reference in zip(parallel.folds, result.folds, strict=True):
        assert fold.novice == reference.novice and fold.baseline == reference.baseline
        assert _without_timings(fold.method("rr").to_dict()) == _without_timings(reference.method("rr").to_dict())
    assert calls[0][:2] == (0, 6) and calls[-1][:2] == (6, 6)
    assert [c[0] for c in calls] == list(range(7))


def test_progress_is_reported_step_by_step(table):
    calls = []
    run_protocol(table, test_novices=1, methods=("rr",), random_state=0,
                 progress=lambda done, total, message: calls.append((done, total, message)), **FAST)
    assert [c[0] for c in calls] == [0, 1, 2, 3]
    assert all(c[1] == 3 for c in calls) and "rr" in calls[-1][2]


class _TwoChanges(FeedbackMethod):
    """Deliberately broken: changes two features although C = 1, one of them far outside its bounds."""

    name = "two_changes"
    model_kind = "nn"

    def __init__(self) -> None:
        pass

    def search(self, model, problem, rng):
        X_f = problem.X.copy()
        X_f[:, 0] = 5.0
        X_f[:, 1] = 0.5 * (problem.constraints.lower[1] + problem.constraints.upper[1]) + 0.01
        return SearchOutput(X_f, np.zeros(problem.n_strokes))


class _NotFinite(FeedbackMethod):
    name = "not_finite"
    model_kind = "nn"

    def __init__(self) -> None:
        pass

    def search(self, model, problem, rng):
        X_f = problem.X.copy()
        X_f[::2, 2] = np.nan
        return SearchOutput(X_f, np.zeros(problem.n_strokes))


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
    from nnfb.evaluation import resolve_methods

    variant = METHODS["nnfb"](lam=0.2)
    variant.name = "nnfb-strong"
    resolved = resolve_methods(["rr,nnfb", variant], {"nnfb": {"lam": 0.01}})
    assert [m.name for m in resolved] == ["rr", "nnfb", "nnfb-strong"]
    assert resolved[1].lam == 0.01 and resolved[2].lam == 0.2
    with pytest.raises(InputError, match="given twice"):
        resolve_methods(["nnfb", METHODS["nnfb"]()])
    with pytest.raises(InputError, match="Unknown method"):
        resolve_methods(["nope"])


# -- tables and JSON -------------------------------------------------------------------------------------------
def test_tables_have_the_papers_layout(result):
    first = table1([result])
    assert list(first.columns) == [*CLASSIFIERS, "mean"]
    assert list(first.index) == [(result.dataset, m) for m in METHODS_USED]
    assert all(" ± " in cell for cell in first.to_numpy().ravel())
    second = table2([result, result])
    assert list(second.index) == list(METHODS_USED) and second.shape == (len(METHODS_USED), 1)
    text = tables_markdown([result])
    assert "**Table 1.**" in text and "**Table 2.**" in text and text.count("**0.") + text.count("**1.") >= 6


def test_table1_means_match_the_fold_numbers(result):
    frame = table1([result], digits=4)
    method = METHODS_USED[0]
    values = [f.method(method).effectiveness["KNN"] for f in result.folds]
    mean, std = frame.loc[(result.dataset, method), "KNN"].strip("*").split(" ± ")
    assert float(mean) == pytest.approx(np.mean(values), abs=1e-4)
    assert float(std) == pytest.approx(np.std(values, ddof=1), abs=1e-4)


@settings(max_examples=40, derandomize=True, deadline=None)
@given(st.lists(st.lists(st.floats(0, 10), min_size=1, max_size=8), min_size=1, max_size=4))
def test_pooled_time_statistics_equal_those_of_all_strokes(groups):
    stats = [(float(np.mean(g)), float(np.std(g))) for g in groups]
    mean, std = evaluation._pooled([len(g) for g in groups], stats)
    everything = np.concatenate(groups)
    assert mean == pytest.approx(everything.mean(), abs=1e-9)
    assert std == pytest.approx(everything.std(), abs=1e-6)


def test_results_round_trip_through_json(result, tmp_path):
    path = tmp_path / "results.json"
    path.write_text(results_to_json([result]), encoding="utf-8")
    (back,) = load_results(path)
    assert back.to_dict() == json.loads(results_to_json([result]))["results"][0]
    assert table1([back]).equals(table1([result]))


def test_a_file_that_is_not_results_is_an_input_error(tmp_path):
    path = tmp_path / "other.json"
    path.write_text('{"format": "something-else"}', encoding="utf-8")
    with pytest.raises(InputError, match="not an nnfb benchmark results file"):
        load_results(path)


# -- Figure 3 and Figure 4 -------------------------------------------------------------------------------------
@pytest.fixture(scope="module")
def bundle(table):
    return train_bundle(table, kinds=("nn",), params={"nn": {"hidden_size": 16, "max_epochs": 15}}, random_state=0)


def test_lambda_sweep_trades_changes_for_confidence_and_is_fast(bundle, table):
    novices = table.subset(np.flatnonzero(table.labels == 0)[:300])
    lams = (0.0, 0.001, 0.01, 0.03, 0.1, 0.3, 1.0, 3.0)
    lambda_sweep(bundle, novices, lams=(0.1,))  # warm-up: first torch call pays one-off costs
    started = time.perf_counter()
    sweep = lambda_sweep(bundle, novices, FeedbackSettings(), lams)
    elapsed = time.perf_counter() - started
    assert list(sweep.columns) == ["lam", "mean_changes", "mean_p_after", "share_expert", "n_strokes"]
    assert list(sweep["lam"]) == list(lams)
    assert sweep["mean_changes"].iloc[-1] <= sweep["mean_changes"].iloc[0]
    assert sweep["mean_changes"].iloc[0] > 1  # with C = all features and λ = 0 several features move
    assert ((sweep["mean_p_after"] >= 0) & (sweep["mean_p_after"] <= 1)).all()
    assert elapsed < 6.0  # ~1 s measured; generous for a busy 2-core machine


def test_lambda_sweep_respects_frozen_features(bundle, table):
    frozen = set(bundle.feature_names) - {"drill_force"}
    sweep = lambda_sweep(bundle, table.X[:80], FeedbackSettings.create(frozen=frozen), (0.0, 0.1), only_novice=False)
    assert (sweep["mean_changes"] <= 1).all()


def test_lambda_sweep_rejects_bad_input(bundle):
    with pytest.raises(InputError, match="expects"):
        lambda_sweep(bundle, np.zeros((3, 2)))
    with pytest.raises(InputError, match="λ values"):
        lambda_sweep(bundle, np.zeros((3, 6)), lams=(-1.0,))


def test_lambda_curve_has_two_axes_and_a_log_lambda_axis():
    sweep = pd.DataFrame({"lam": [0.0, 0.01, 1.0], "mean_changes": [3.0, 2.0, 1.0], "mean_p_after": [0.9, 0.8, 0.7],
                          "share_expert": [1.0, 0.9, 0.8]})
    figure = lambda_curve(sweep)
    assert figure.layout.xaxis.type == "log"
    assert [trace.yaxis for trace in figure.data] == ["y", "y2"]
    assert min(figure.data[0].x) > 0  # λ = 0 is drawn at a positive position


def test_effectiveness_vs_time_draws_one_box_per_method_and_data_set(result):
    other = evaluation.ProtocolResult.from_dict({**result.to_dict(), "dataset": "second"})
    summary = effectiveness_summary([result, other])
    figure = effectiveness_vs_time(summary)
    assert len(figure.data) == 2 * len(METHODS_USED)
    assert all(len(trace.y) == len(CLASSIFIERS) for trace in figure.data)
    with pytest.raises(InputError, match="needs columns"):
        effectiveness_vs_time(summary.drop(columns=["seconds"]))


# -- command line ----------------------------------------------------------------------------------------------
@pytest.fixture(scope="module")
def csv_path(table, tmp_path_factory):
    path = tmp_path_factory.mktemp("bench") / "tiny.csv"
    table.frame.to_csv(path, index=False)
    return path


def test_cli_writes_json_and_markdown(csv_path, tmp_path, capsys):
    out, md = tmp_path / "results.json", tmp_path / "tables.md"
    code = main(["benchmark", "--data", str(csv_path), "--test-novices", "1", "--methods", "rr", "--seed", "2",
                 "--max-test-strokes", "40", "--svm-train-size", "200", "--out", str(out), "--markdown", str(md),
                 "--no-progress"])
    assert code == 0, capsys.readouterr().err
    document = json.loads(out.read_text(encoding="utf-8"))
    assert document["format"] == "nnfb-benchmark" and len(document["results"]) == 1
    (run,) = document["results"]
    assert run["dataset"] == "tiny" and run["config"]["methods"] == ["rr"]
    assert run["config"]["random_state"] == 2 and len(run["folds"]) == 1
    fold = run["folds"][0]
    assert fold["novice"] not in fold["train_participants"] and fold["n_evaluated"] == 40
    assert set(fold["methods"][0]["effectiveness"]) == set(CLASSIFIERS)
    assert "**Table 1.**" in md.read_text(encoding="utf-8")


@pytest.mark.parametrize(
    ("extra", "expected"),
    [
        (["--test-novices", "4"], "4 test novice"),
        (["--test-novices", "0"], "at least 1"),
        (["--methods", "nope"], "Unknown method"),
        (["--jobs", "0"], "--jobs"),
        (["--max-test-strokes", "0"], "max_test_strokes"),
    ],
)
def test_cli_bad_input_exits_2_with_one_line(csv_path, capsys, extra, expected):
    code = main(["benchmark", "--data", str(csv_path), "--no-progress", *extra])
    err = capsys.readouterr().err
    assert code == 2
    assert expected in err and err.count("\n") == 1 and "Traceback" not in err


def test_cli_missing_file_exits_2(tmp_path, capsys):
    assert main(["benchmark", "--data", str(tmp_path / "missing.csv")]) == 2
    assert "does not exist" in capsys.readouterr().err
