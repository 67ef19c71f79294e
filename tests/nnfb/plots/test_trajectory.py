"""The trajectory figure: a stroke's colour follows its expert probability, the path is drawn in its own plane at
true scale, user strings are escaped."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from nnfb.plots.trajectory import drilling_plane, trajectory_figure
from nnfb.results import NOVICE_THRESHOLD


def path(n: int = 60) -> np.ndarray:
    t = np.linspace(0, 2 * np.pi, n)
    return np.column_stack([10 * np.cos(t), 4 * np.sin(t), 0.01 * t])


def rgb(colour: str) -> tuple[float, ...]:
    if colour.startswith("#"):
        return tuple(int(colour[i : i + 2], 16) for i in (1, 3, 5))
    return tuple(float(v) for v in colour[colour.index("(") + 1 : -1].split(","))


def test_novice_strokes_are_red_and_expert_strokes_green():
    fig = trajectory_figure(path(), [(0, 20), (25, 40), (45, 59)], [0.05, NOVICE_THRESHOLD, 0.97])
    lines = [t for t in fig.data if t.mode == "lines" and (t.name or "").startswith("stroke ")]
    red, middle, green = (rgb(t.line.color) for t in lines)
    assert red[0] > 150 and red[1] < 100
    assert green[1] > 150 and green[0] < 100
    assert middle[0] > 200 and middle[1] > 150  # yellow at the threshold
    assert [len(t.x) for t in lines] == [21, 16, 15]
    assert "confidence 0.05 (novice)" in lines[0].hovertext


def test_user_strings_are_escaped():
    fig = trajectory_figure(path(), [(0, 20)], [0.3], stroke_ids=["<b>x</b>"], title="<i>t</i>")
    assert "&lt;b&gt;x&lt;/b&gt;" in fig.data[1].hovertext and "<b>x" not in fig.data[1].hovertext
    assert fig.layout.title.text == "&lt;i&gt;t&lt;/i&gt;"


def test_mismatched_inputs_are_refused():
    with pytest.raises(ValueError, match="2 strokes but 1"):
        trajectory_figure(path(), [(0, 10), (20, 30)], [0.5])


@settings(max_examples=30, deadline=None)
@given(st.floats(-np.pi, np.pi), st.floats(0.5, 20), st.integers(20, 200))
def test_the_drilling_plane_keeps_distances_of_a_planar_path(angle, size, n):
    flat = np.column_stack([size * np.cos(np.linspace(0, 3, n)), np.linspace(0, size, n), np.zeros(n)])
    c, s = np.cos(angle), np.sin(angle)
    rotated = flat @ np.array([[1, 0, 0], [0, c, -s], [0, s, c]]).T + 5.0
    xy = drilling_plane(rotated)
    steps = lambda q: np.linalg.norm(np.diff(q, axis=0), axis=1)  # noqa: E731
    assert np.allclose(steps(xy), steps(flat), atol=1e-9)
