"""Session figures: they build for any feature count, carry the promised traces, and show hostile text inertly."""

from __future__ import annotations

import json

import numpy as np
import plotly.graph_objects as go
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from nnfb.errors import InputError
from nnfb.plots.density import half_violin, kernel_density
from nnfb.plots.session import (
    feature_ranges,
    probability_timeline,
    stroke_profile,
)
from nnfb.plots.style import safe_text
from nnfb.schema import FeatureSpec, Schema

HOSTILE = ('=HYPERLINK("http://x")', "<script>alert(1)</script>", "+1", "@SUM(A1)", "<b>bold</b>&amp;")


def _data(m: int, n: int = 120, seed: int = 0) -> tuple[np.ndarray, np.ndarray]:
    rng = np.random.default_rng(seed)
    labels = (np.arange(n) % 2).astype(int)
    X = rng.normal(size=(n, m)) + labels[:, None]
    return X, labels


def _names(fig: go.Figure) -> list[str]:
    return [t.name for t in fig.data]


def _all_text(fig: go.Figure) -> str:
    return json.dumps(fig.to_plotly_json(), default=str)


# -- probability_timeline ---------------------------------------------------------------------------------------
def test_timeline_flags_novice_strokes_and_draws_threshold():
    p = np.array([0.9, 0.2, 0.7, 0.4, 0.51])
    fig = probability_timeline(p, stroke_ids=["a", "b", "c", "d", "e"])
    by_name = {t.name: t for t in fig.data}
    assert set(by_name) == {"session", "expert-like", "novice"}
    assert list(by_name["novice"].y) == [0.2, 0.4]
    assert list(by_name["novice"].customdata) == ["b", "d"]
    assert list(by_name["expert-like"].x) == [1.0, 3.0, 5.0]  # stroke order when no times are given
    assert "stroke %{customdata}" in by_name["novice"].hovertemplate
    lines = [s for s in fig.layout.shapes if s.type == "line"]
    assert len(lines) == 1 and lines[0].y0 == 0.5 and lines[0].line.dash == "dash"
    assert "2 of 5 novice" in fig.layout.title.text


def test_timeline_uses_times_and_explicit_novice_flags():
    fig = probability_timeline([0.9, 0.8], stroke_ids=[1, 2], times=[3.5, 1.0], novice=[True, False], threshold=0.6)
    by_name = {t.name: t for t in fig.data}
    assert list(by_name["novice"].x) == [3.5]
    assert list(by_name["session"].x) == [1.0, 3.5]  # the line runs in time order
    assert fig.layout.xaxis.title.text == "time (s)"
    assert fig.layout.shapes[0].y0 == 0.6


def test_timeline_empty_session_builds():
    fig = probability_timeline([], stroke_ids=[])
    assert len(fig.data[2].x) == 0


def test_timeline_rejects_mismatched_lengths():
    with pytest.raises(InputError, match="3 probabilities but 2 stroke ids"):
        probability_timeline([0.1, 0.2, 0.3], stroke_ids=["a", "b"])
    with pytest.raises(InputError, match="2 times"):
        probability_timeline([0.1, 0.2, 0.3], stroke_ids="abc", times=[1, 2])


def test_timeline_escapes_hostile_ids_and_title():
    fig = probability_timeline([0.1, 0.9, 0.3, 0.6, 0.2], stroke_ids=HOSTILE, title="<script>alert(1)</script>")
    text = _all_text(fig)
    assert "<script>" not in text and "<b>" not in text
    assert "&lt;script&gt;alert(1)&lt;/script&gt;" in text
    assert fig.layout.title.text == "&lt;script&gt;alert(1)&lt;/script&gt;"


# -- feature_ranges ---------------------------------------------------------------------------------------------
@pytest.mark.parametrize("m", [1, 2, 3, 4, 7, 20])
def test_feature_ranges_one_panel_per_feature(m):
    X, y = _data(m)
    schema = Schema(tuple(FeatureSpec(f"f{i}", unit="mm") for i in range(m)))
    fig = feature_ranges(X[:15], X, y, schema)
    names = _names(fig)
    assert names.count("session") == m
    assert names.count("experts' range") == m and names.count("expert median") == m
    assert sum(t.showlegend is not False for t in fig.data) == 3  # one legend entry per kind, not per panel
    assert [a.text for a in fig.layout.annotations] == [f"f{i} (mm)" for i in range(m)]


def test_feature_ranges_band_is_the_experts_default_advice_range_or_the_one_given():
    X, y = _data(2, n=400)
    fig = feature_ranges(X[:5], X, y, Schema.infer(["a", "b"]))
    band = [t for t in fig.data if t.name == "experts' range"][1]
    lo, hi = np.quantile(X[y == 1, 1], [0.05, 0.95])
    assert min(band.y) == pytest.approx(lo) and max(band.y) == pytest.approx(hi)
    given = feature_ranges(X[:5], X, y, Schema.infer(["a", "b"]), band=([0.0, 1.0], [2.0, 3.0]), band_label="allowed")
    band = [t for t in given.data if t.name == "allowed"][1]
    assert min(band.y) == 1.0 and max(band.y) == 3.0
    median = [t for t in fig.data if t.name == "expert median"][0]
    assert median.y[0] == pytest.approx(np.median(X[y == 1, 0]))
    box = [t for t in fig.data if t.name == "session"][0]
    np.testing.assert_allclose(box.y, X[:5, 0])


def test_feature_ranges_names_each_band_once_per_label():
    X, y = _data(3, n=200)
    labels = ["experts' range (5th–95th percentile)", "allowed range", "experts' range (5th–95th percentile)"]
    fig = feature_ranges(X[:5], X, y, Schema.infer(["a", "b", "c"]), band=([0, 0, 0], [1, 2, 3]), band_label=labels)
    bands = _bands(fig)
    assert [t.name for t in bands] == labels
    assert [t.showlegend for t in bands] == [True, True, False]  # the legend lists each label once
    with pytest.raises(InputError, match="2 labels but the schema 3"):
        feature_ranges(X[:5], X, y, Schema.infer(["a", "b", "c"]), band=([0, 0, 0], [1, 2, 3]), band_label=labels[:2])


def test_feature_ranges_without_experts_still_shows_session():
    X, _ = _data(3)
    fig = feature_ranges(X[:5], X, np.zeros(len(X)), Schema.infer(["a", "b", "c"]))
    assert _names(fig) == ["session"] * 3


def test_feature_ranges_stroke_ids_in_hover_and_escaped():
    X, y = _data(2, n=len(HOSTILE) * 4)
    fig = feature_ranges(X[: len(HOSTILE)], X, y, Schema.infer(["a", "b"]), stroke_ids=HOSTILE)
    box = [t for t in fig.data if t.name == "session"][0]
    assert list(box.customdata) == [safe_text(s) for s in HOSTILE]
    assert "<script>" not in _all_text(fig)


def test_feature_ranges_rejects_wrong_shape():
    X, y = _data(3)
    with pytest.raises(InputError, match="schema has 2 features"):
        feature_ranges(X, X, y, Schema.infer(["a", "b"]))


def test_zero_features_gives_a_message_not_an_error():
    fig = feature_ranges(np.empty((3, 0)), np.empty((3, 0)), np.array([1, 0, 1]), Schema())
    assert fig.layout.annotations[0].text == "No features to show."


# -- stroke_profile ---------------------------------------------------------------------------------------------
@pytest.mark.parametrize("m", [1, 3, 6, 11])
def test_stroke_profile_marks_stroke_and_changed_targets_only(m):
    X, y = _data(m)
    target = X[0].copy()
    target[m - 1] += 1.0  # one changed feature
    fig = stroke_profile(X[0], X, y, Schema.infer([f"f{i}" for i in range(m)]), target=target)
    names = _names(fig)
    assert names.count("expert strokes") == m and names.count("novice strokes") == m
    assert names.count("this stroke") == m
    suggested = [t for t in fig.data if t.name == "suggested"]
    assert len(suggested) == 1 and suggested[0].y[-1] == pytest.approx(target[m - 1])
    assert suggested[0].yaxis == ("y" if m == 1 else f"y{m}")  # on the changed feature's own axis


def test_stroke_profile_without_target_has_no_suggestion():
    X, y = _data(2)
    fig = stroke_profile(X[3], X, y, Schema.infer(["a", "b"]))
    assert "suggested" not in _names(fig)
    assert [t.y[0] for t in fig.data if t.name == "this stroke"] == pytest.approx(list(X[3]))


def test_stroke_profile_shades_the_given_band_behind_the_violins():
    X, y = _data(2)
    plain = stroke_profile(X[0], X, y, Schema.infer(["a", "b"]))
    assert not _bands(plain)  # no band unless one is given
    fig = stroke_profile(
        X[0], X, y, Schema.infer(["a", "b"]), band=([0.0, -1.0], [1.0, 2.0]), band_label=["allowed range", "<b>x</b>"]
    )
    bands = _bands(fig)
    assert [(min(t.y), max(t.y)) for t in bands] == [(0.0, 1.0), (-1.0, 2.0)]
    assert [t.name for t in bands] == ["allowed range", "&lt;b&gt;x&lt;/b&gt;"]
    assert fig.data.index(bands[0]) < fig.data.index(_violins(fig)[0])  # drawn first, behind the violins
    with pytest.raises(InputError, match="band has 1/1 values"):
        stroke_profile(X[0], X, y, Schema.infer(["a", "b"]), band=([0.0], [1.0]))


def _bands(fig: go.Figure) -> list:
    return [t for t in fig.data if str(t.legendgroup or "").startswith("band: ")]


def _violins(fig: go.Figure) -> list:
    return [t for t in fig.data if t.legendgroup in ("expert", "novice")]


def test_stroke_profile_violins_are_small_outlines_of_every_stroke_expert_right_novice_left():
    X, y = _data(2, n=30_000)
    fig = stroke_profile(X[0], X, y, Schema.infer(["a", "b"]))
    violins = _violins(fig)
    assert len(violins) == 4  # two panels, two classes
    for trace in violins:
        assert trace.fill == "toself" and len(trace.y) < 200  # an outline, not 15,000 values for the browser
        x = np.array(trace.x)
        assert (x >= 0).all() if trace.legendgroup == "expert" else (x <= 0).all()
        assert np.abs(x).max() == pytest.approx(0.45)  # every violin as wide as the others
        assert x[0] == x[-1] == 0.0  # closed on the axis
    expert_a = next(t for t in violins if t.legendgroup == "expert" and t.xaxis in (None, "x"))
    assert min(expert_a.y) == pytest.approx(X[y == 1, 0].min()) and max(expert_a.y) == pytest.approx(X[y == 1, 0].max())
    again = stroke_profile(X[0], X, y, Schema.infer(["a", "b"]))
    assert [t.to_plotly_json() for t in again.data] == [t.to_plotly_json() for t in fig.data]


@settings(max_examples=40, deadline=None)
@given(
    n=st.integers(2, 3000),
    scale=st.floats(1e-3, 1e4),
    seed=st.integers(0, 2**16),
    skew=st.booleans(),
)
def test_binned_density_equals_the_exact_gaussian_kernel_estimate(n, scale, seed, skew):
    rng = np.random.default_rng(seed)
    values = (rng.lognormal(size=n) if skew else rng.normal(size=n)) * scale
    grid, density = kernel_density(values)
    if np.ptp(values) == 0:
        return
    q1, q3 = np.quantile(values, [0.25, 0.75])
    spread = min(np.std(values, ddof=1), (q3 - q1) / 1.349) or np.std(values, ddof=1)
    h = 1.059 * spread * n ** (-0.2)
    exact = np.exp(-0.5 * ((grid[:, None] - values[None, :]) / h) ** 2).sum(axis=1) / (n * h * np.sqrt(2 * np.pi))
    assert grid[0] == values.min() and grid[-1] == values.max()
    np.testing.assert_allclose(density, exact, rtol=0, atol=0.01 * exact.max())


def test_density_of_no_values_or_one_value_is_drawn_without_error():
    assert half_violin(np.array([]), 1, 0.45) == ([], [])
    assert half_violin(np.array([3.0, 3.0, 3.0]), -1, 0.45) == ([0.0, -0.45], [3.0, 3.0])
    assert half_violin(np.array([np.nan, 2.0]), 1, 0.45) == ([0.0, 0.45], [2.0, 2.0])


def test_stroke_profile_rejects_wrong_lengths():
    X, y = _data(3)
    schema = Schema.infer(["a", "b", "c"])
    with pytest.raises(InputError, match="2 values but the schema 3"):
        stroke_profile(X[0, :2], X, y, schema)
    with pytest.raises(InputError, match="target has 4 values"):
        stroke_profile(X[0], X, y, schema, target=np.zeros(4))


@settings(max_examples=25, derandomize=True, deadline=None)
@given(
    names=st.lists(st.text(min_size=1, max_size=12), min_size=1, max_size=5, unique=True),
    unit=st.sampled_from(["", "N", "<i>mm</i>", "=1+1"]),
)
def test_hostile_feature_names_are_escaped_everywhere(names, unit):
    m = len(names)
    X, y = _data(m, n=40)
    schema = Schema(tuple(FeatureSpec(n, unit=unit) for n in names))
    target = X[0] + 1.0
    for fig in (feature_ranges(X[:5], X, y, schema), stroke_profile(X[0], X, y, schema, target=target)):
        titles = [a.text for a in fig.layout.annotations]
        expected = [safe_text(FeatureSpec(n, unit=unit).label + (f" ({unit})" if unit else "")) for n in names]
        assert titles == expected
        for title in titles:
            assert "<" not in title and ">" not in title
        fig.to_json()  # serialisable whatever the names


def test_hostile_schema_names_in_a_figure_never_emit_tags():
    schema = Schema(tuple(FeatureSpec(n) for n in HOSTILE))
    X, y = _data(len(HOSTILE))
    text = _all_text(stroke_profile(X[0], X, y, schema, target=X[1])) + _all_text(feature_ranges(X, X, y, schema))
    assert "<script>" not in text and "<b>" not in text


def test_a_prebuilt_background_gives_the_same_figure_and_is_never_changed():
    from nnfb.plots.session import profile_background

    X, y = _data(4, n=400)
    schema = Schema.infer(["a", "b", "c", "d"])
    band = ([0.0, 0.0, 0.0, 0.0], [1.0, 2.0, 1.5, 1.0])
    background = profile_background(X, y, schema, band=band)
    before = background.to_plotly_json()
    for row in (0, 7, 33):
        built = stroke_profile(X[row], X, y, schema, X[row + 1], band=band)
        reused = stroke_profile(X[row], X, y, schema, X[row + 1], band=band, background=background)
        assert reused.to_plotly_json() == built.to_plotly_json()
    assert background.to_plotly_json() == before


def test_the_timeline_says_confidence_as_the_report_and_the_dashboard_do():
    # the report's chart read "Expert probability per stroke" over an axis "expert probability"
    fig = probability_timeline([0.2, 0.8], stroke_ids=["1", "2"])
    assert "probability" not in fig.to_json().lower()
    assert fig.layout.yaxis.title.text == "confidence"


def test_the_ranges_figure_is_titled_in_the_report_s_words():
    # it read "Session features against the expert range (training data)" under a heading "Metrics against the
    # expert range", also when the band is an allowed range the educator set
    X = np.random.default_rng(0).normal(size=(40, 2))
    y = np.arange(40) % 2
    title = feature_ranges(X[:5], X, y, Schema.infer(["a", "b"])).layout.title.text
    assert "features" not in title and "training data" not in title and "metric" in title


@pytest.mark.parametrize("scale", [1e-4, 5e4])
def test_metric_axes_write_plain_numbers_not_si_prefixes(scale):
    """A tremor in metres (1e-4) or a count in µm (5e4): Plotly's default ticks read "150µ" on an axis titled
    "(m)" and "50k"; the panels of both figures write the number itself, with thousands separated."""
    X, y = _data(3)
    X = X * scale
    schema = Schema.infer(["tremor_m", "path_um", "n"])
    for fig in (stroke_profile(X[0], X, y, schema), feature_ranges(X[:10], X, y, schema)):
        axes = [fig.layout[name] for name in fig.layout if name.startswith("yaxis")]
        assert len(axes) == 3
        assert all(a.exponentformat == "none" and a.separatethousands for a in axes)
