"""ui.raw: reading a raw log against the current model."""

from __future__ import annotations

from types import SimpleNamespace

import pytest

from nnfb import InputError
from tests.app.apptest import ROOT
from ui.raw import read_log


def test_a_model_of_other_metrics_says_so_instead_of_asking_to_rename_a_log_s_columns():
    # with a model of another table the page said "column 'path_length_mm' is missing (and 5 more) ... Rename or add
    # the column": a raw log has no such column to rename, its strokes always have the six log metrics
    names = ("path_length_mm", "jerk_mm_s3", "magnification")
    labels = {"path_length_mm": "path length (mm)", "jerk_mm_s3": "jerk (mm/s³)", "magnification": "magnification"}
    bundle = SimpleNamespace(feature_names=names, schema={n: SimpleNamespace(label=labels[n]) for n in names})
    raw = (ROOT / "sample_data" / "raw" / "novice_N05_15hz.csv").read_bytes()
    with pytest.raises(InputError, match=r"trained on other metrics \(path length \(mm\), jerk") as err:
        read_log(raw, "novice_N05_15hz.csv", bundle)
    assert "stroke length" in str(err.value) and "Rename" not in str(err.value)
