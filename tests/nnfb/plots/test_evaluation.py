"""The paper's evaluation figures (nnfb.plots.evaluation): Figure 3 (the λ curve) and Figure 4 (effectiveness vs time)."""

from __future__ import annotations

import pandas as pd
import pytest

from nnfb.errors import InputError
from nnfb.evaluation import CLASSIFIERS, FoldResult, MethodScores, ProtocolResult, effectiveness_summary
from nnfb.plots.evaluation import advice_curve_figure, effectiveness_vs_time, lambda_curve

METHODS_USED = ("nnfb", "rr", "sv")


def _scores(method: str, fold: int) -> MethodScores:
    return MethodScores(
        method=method,
        params={},
        n_strokes=10,
        effectiveness={c: (i + fold) / 10 for i, c in enumerate(CLASSIFIERS)},
        seconds_mean=1e-3 * (1 + fold),
        seconds_std=1e-4,
        latency_mean=2e-3,
        latency_std=1e-4,
        mean_changes=1.0,
        mean_l1=0.1,
        violations=0,
        violation_examples=(),
        plausibility=0.5,
        own_share_expert=0.5,
        own_mean_p_after=0.6,
    )


def _result(dataset: str) -> ProtocolResult:
    folds = tuple(
        FoldResult(
            novice=f"N{k}",
            seed=k,
            n_train=90,
            n_test=10,
            n_evaluated=10,
            train_participants=("E1",),
            baseline=dict.fromkeys(CLASSIFIERS, 0.1),
            train_seconds=1.0,
            methods=tuple(_scores(m, k) for m in METHODS_USED),
        )
        for k in (1, 2)
    )
    return ProtocolResult(dataset=dataset, config={"methods": list(METHODS_USED)}, seconds=1.0, folds=folds)


def test_lambda_curve_has_two_axes_and_a_log_lambda_axis():
    sweep = pd.DataFrame(
        {
            "lam": [0.0, 0.01, 1.0],
            "mean_changes": [3.0, 2.0, 1.0],
            "mean_p_after": [0.9, 0.8, 0.7],
            "share_expert": [1.0, 0.9, 0.8],
        }
    )
    figure = lambda_curve(sweep)
    assert figure.layout.xaxis.type == "log"
    assert [trace.yaxis for trace in figure.data] == ["y", "y2"]
    assert min(figure.data[0].x) > 0  # λ = 0 is drawn at a positive position


def test_advice_curve_plots_change_size_and_share_reached_against_every_lambda_in_plain_words():
    curve = pd.DataFrame(
        {
            "lam": [0.3, 0.0, 1.0],
            "median_change_iqr": [1.0, 2.0, 0.1],
            "share_reached": [0.5, 0.9, 0.0],
            "mean_p_after": [0.5, 0.7, 0.2],
            "n_strokes": [40, 40, 40],
        }
    )
    figure = advice_curve_figure(curve, current=0.3)
    assert list(figure.data[0].x) == ["0", "0.3", "1"]  # λ = 0 on the axis itself, in the grid's order
    assert list(figure.data[0].y) == [2.0, 1.0, 0.1] and list(figure.data[1].y) == [90.0, 50.0, 0.0]
    assert [trace.yaxis for trace in figure.data] == ["y", "y2"]
    titles = [figure.layout.xaxis.title.text, figure.layout.yaxis.title.text, figure.layout.yaxis2.title.text]
    assert not any(word in " ".join(titles) for word in ("IQR", "H(", "x_f", "L1"))
    assert "40 novice strokes" in figure.layout.title.text
    assert figure.layout.shapes[0].x0 == 1  # the sidebar's λ is marked
    assert not advice_curve_figure(curve, current=0.5).layout.shapes  # not on the grid: not marked
    with pytest.raises(InputError, match="needs columns"):
        advice_curve_figure(curve.drop(columns=["share_reached"]))


def test_effectiveness_vs_time_draws_one_box_per_method_and_data_set():
    summary = effectiveness_summary([_result("first"), _result("second")])
    figure = effectiveness_vs_time(summary)
    assert len(figure.data) == 2 * len(METHODS_USED)
    assert all(len(trace.y) == len(CLASSIFIERS) for trace in figure.data)
    with pytest.raises(InputError, match="needs columns"):
        effectiveness_vs_time(summary.drop(columns=["seconds"]))
