"""``nnfb.data`` is the loader's one import path: the names the library, the command line, the dashboard and the
tests import from it stay there, whichever part of the package defines them."""

from __future__ import annotations

import importlib

import pytest

import nnfb.data
import nnfb.limits
from nnfb.errors import InputError

# Every name imported from nnfb.data somewhere in nnfb/, ui/, pages/, tests/ or benchmarks/ (grep "from nnfb.data").
IMPORTED = (
    "DEFAULT_MAX_BYTES",
    "EXPERT",
    "ID_COLUMNS",
    "LABEL_COLUMN",
    "LABEL_SPELLINGS",
    "NOVICE",
    "Source",
    "StrokeTable",
    "check_table_path",
    "check_training_table",
    "decimal_comma_text",
    "load_strokes",
    "read_header",
    "validate_frame",
    "_bounds_warnings",
    "_canonical_column",
    "_check_unique",
    "_decode",
    "_numeric_column",
    "_parse_csv",
    "_read_bytes",
)


@pytest.mark.parametrize("name", IMPORTED)
def test_every_name_the_project_imports_is_in_nnfb_data(name):
    assert getattr(nnfb.data, name) is not None


def test_the_public_names_are_defined_once():
    for name in nnfb.data.__all__:
        value = getattr(nnfb.data, name)
        module = getattr(value, "__module__", None)
        if module is not None and module.startswith("nnfb.data."):
            assert getattr(importlib.import_module(module), name) is value


def test_the_size_limit_is_read_at_call_time_from_nnfb_limits(monkeypatch, tmp_path):
    data = b"label,f\n" + b"expert,1\n" * 100
    monkeypatch.setattr(nnfb.limits, "DEFAULT_MAX_BYTES", 500)
    with pytest.raises(InputError, match=r"'big\.csv' is 908 bytes, over the 500 bytes limit; split it"):
        nnfb.data.load_strokes(data, name="big.csv")
    path = tmp_path / "big.csv"
    path.write_bytes(data)
    with pytest.raises(InputError, match=r"'big\.csv' is 908 bytes, over the 500 bytes limit"):
        nnfb.data.check_table_path(path)
    assert len(nnfb.data.load_strokes(data, name="big.csv", max_bytes=908)) == 100
