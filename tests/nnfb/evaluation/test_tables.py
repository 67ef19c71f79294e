"""The paper's tables (nnfb.evaluation.tables): layout, means over folds, pooled time statistics."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from nnfb.evaluation import CLASSIFIERS, table1, table2, tables_markdown
from nnfb.evaluation.tables import _pooled
from tests.nnfb.evaluation.conftest import METHODS_USED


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
    mean, std = _pooled([len(g) for g in groups], stats)
    everything = np.concatenate(groups)
    assert mean == pytest.approx(everything.mean(), abs=1e-9)
    assert std == pytest.approx(everything.std(), abs=1e-6)


def test_a_dataset_named_with_a_pipe_keeps_every_markdown_table_in_its_columns():
    """Table 2 has one column per dataset, named after its file: 'pipe|name.csv' gave the header
    '| method | pipe|name |', three cells over rows of two, and the table fell apart. Headers are escaped as cells are."""
    import re

    import pandas as pd

    from nnfb.evaluation.tables import frame_to_markdown

    frame = pd.DataFrame({"pipe|name": ["0.001 ± 0.000"]}, index=pd.Index(["nnfb"], name="method"))
    lines = frame_to_markdown(frame).splitlines()
    cells = [len(re.findall(r"(?<!\\)\|", line)) for line in lines]
    assert len(set(cells)) == 1, lines
    assert lines[0] == "| method | pipe\\|name |"


def test_time_per_feedback_is_written_so_that_sub_millisecond_methods_do_not_read_zero(result):
    # The shipped methods take well under a millisecond a stroke in a batch: "0.000 ± 0.000" said nothing.
    text = tables_markdown([result])
    table = text.split("**Table 2.**")[1].split("Feedback quality")[0]
    assert "Milliseconds per feedback" in table and "0.000 ± 0.000" not in table
    frame = table2([result], digits=2, milliseconds=True)
    for method in METHODS_USED:
        fold_means = [f.method(method).seconds_mean for f in result.folds]
        mean = float(frame.loc[method, result.dataset].split(" ± ")[0].replace(",", ""))
        assert mean == pytest.approx(
            1000 * np.average(fold_means, weights=[f.method(method).n_strokes for f in result.folds]), rel=0.05
        )
        assert mean > 0


def test_ids_from_the_data_are_text_in_the_markdown(result):
    """A novice id or a data set's name is the data's, not Markdown: '<img src=x onerror=alert(1)>' went into the
    run line as HTML, '[x](http://e.vil)' as a link and a backtick in a file name ended its code span, in a file
    made to be rendered. They are escaped (backslashes; the data set's name stays in a code span, fenced by as many
    backticks as it needs), our own bold and table pipes are not."""
    import dataclasses
    import re

    names = {
        f.novice: name
        for f, name in zip(result.folds, ["<img src=x onerror=alert(1)>", "[x](http://e.vil)", "*N*"], strict=False)
    }
    hostile = dataclasses.replace(
        result,
        dataset="d`a*ta",
        config={**result.config, "test_novices": [names[n] for n in result.config["test_novices"]]},
        folds=tuple(dataclasses.replace(f, novice=names[f.novice]) for f in result.folds),
    )
    text = tables_markdown([hostile])
    assert not re.search(r"(?<!\\)<img|(?<!\\)\]\(http", text)
    assert "\\<img src=x onerror=alert(1)\\>" in text and "\\[x\\](http://e.vil)" in text
    assert "\n`` d`a*ta ``: test novices" in text  # a code span shows its text as written; two backticks fence it
    assert "**Table 1.**" in text and text.count("**0.") + text.count("**1.") >= 6
