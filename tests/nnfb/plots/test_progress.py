"""nnfb.plots.progress: the Progress page's figures."""

from __future__ import annotations

import pytest

from nnfb import InputError
from nnfb.plots.progress import advice_figure, progress_figure, top_advice


def test_progress_figures_escape_text_and_check_lengths():
    fig = progress_figure(["<b>S1</b>", "S2"], [0.8, 0.5], [0.3, 0.6], strokes=[10, 12])
    assert [t.name for t in fig.data] == ["share rated novice", "mean confidence"]
    assert list(fig.data[0].x) == ["&lt;b&gt;S1&lt;/b&gt;", "S2"] and list(fig.data[1].y) == [0.3, 0.6]
    with pytest.raises(InputError, match="one per session"):
        progress_figure(["S1"], [0.8, 0.5], [0.3])
    counts = [{("drill_force", "increase"): 3, ("duration", "decrease"): 1}, {("drill_force", "increase"): 2}]
    heat = advice_figure(["S1", "S2"], counts, novice_strokes=[4, 4], labels={"drill_force": "drill force"})
    assert list(heat.data[0].y) == ["increase drill force", "decrease duration"]
    assert heat.data[0].z.tolist() == [[0.75, 0.5], [0.25, 0.0]]
    assert top_advice(counts[0]) == (("drill_force", "increase"), 3) and top_advice({}) is None
    assert "No advice" in advice_figure(["S1"], [{}]).layout.annotations[0].text
