"""benchmarks/make_wide_table.py: the wide table BENCHMARKS.md's "Wide tables" rows are measured on."""

from __future__ import annotations

from benchmarks.make_wide_table import wide_table
from nnfb import load_strokes
from nnfb.schema import unit_from_name


def test_fewer_metrics_are_the_first_columns_of_more_and_the_same_seed_gives_the_same_table():
    narrow, wide = wide_table(8, strokes=300), wide_table(20, strokes=300)
    assert narrow.equals(wide[narrow.columns])
    assert wide_table(20, strokes=300).equals(wide)
    assert not wide_table(20, strokes=300, seed=4).equals(wide)


def test_the_table_loads_as_a_labelled_training_table_with_units_from_the_names(tmp_path):
    path = tmp_path / "wide.csv"
    wide_table(10, strokes=400).to_csv(path, index=False)
    table = load_strokes(path, require_labels=True)
    assert len(table.feature_names) == 10 and set(table.labels) == {0, 1}
    assert [unit_from_name(name)[1] for name in table.feature_names[:5]] == ["mm", "s", "N", "°", "mm/s"]
