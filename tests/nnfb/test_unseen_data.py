"""The library on stroke tables unlike the sample (``tests/nnfb/unseen_tables.py``): other metrics, units, label
spellings, integer metrics, extra text columns, few participants, a metric every expert records alike."""

from __future__ import annotations

import numpy as np
import pytest

from nnfb import load_strokes
from nnfb.errors import InputError
from tests.nnfb import unseen_tables


@pytest.fixture(scope="module")
def folder(tmp_path_factory):
    return tmp_path_factory.mktemp("unseen")


def test_text_columns_of_a_table_without_schema_are_ignored_not_refused(folder):
    """An id such as 'trial_id' or a notes column holds no number: without a schema it is not a feature (the
    design: features are the numeric columns that are not ids), so the table loads with a warning naming them."""
    table = unseen_tables.wide()
    path = folder / "notes.csv"
    table.frame.to_csv(path, index=False)  # no schema next to it
    loaded = load_strokes(path, require_labels=True)
    assert "trial_id" not in loaded.feature_names and "notes" not in loaded.feature_names
    assert set(loaded.feature_names) == set(table.features)
    assert any("trial_id" in w and "notes" in w and "not features" in w for w in loaded.warnings)
    np.testing.assert_array_equal(loaded.frame["tremor_um"].to_numpy(), table.frame["tremor_um"].to_numpy())


def test_a_numeric_column_with_some_text_is_still_refused(folder):
    frame = unseen_tables.three().frame.astype({"grip_kpa": object})
    frame.loc[5, "grip_kpa"] = "strong"
    path = folder / "typo.csv"
    frame.to_csv(path, index=False)
    with pytest.raises(InputError, match=r"column 'grip_kpa' has text 'strong' on line 7"):
        load_strokes(path)


def test_a_table_of_text_columns_only_says_it_has_no_numbers(folder):
    path = folder / "words.csv"
    path.write_text("participant,notes,comment\nP1,steady,ok\nP2,fast,\n", encoding="utf-8")
    with pytest.raises(InputError, match=r"no numeric feature columns.*'notes', 'comment'"):
        load_strokes(path)
