"""``nnfb.data`` is the loader's one import path: the names the library, the command line, the dashboard and the
tests import from it stay there, whichever part of the package defines them."""

from __future__ import annotations

import ast
import importlib
import re

import pytest

import nnfb.data
import nnfb.limits
from nnfb.errors import InputError
from tests.conftest import ROOT


def imported_from_nnfb_data() -> list[str]:
    """Every name imported with ``from nnfb.data import …`` somewhere in nnfb/, ui/, pages/, tests/, benchmarks/
    or app.py (the statements found as text, each then parsed: parsing whole files would slow collection)."""
    files = [ROOT / "app.py", *(p for folder in FOLDERS for p in sorted((ROOT / folder).rglob("*.py")))]
    names: set[str] = set()
    for path in files:
        for statement in IMPORT_STATEMENT.finditer(path.read_text(encoding="utf-8")):
            (node,) = ast.parse(statement.group(0).strip()).body
            assert isinstance(node, ast.ImportFrom), statement.group(0)
            names.update(alias.name for alias in node.names)
    return sorted(names)


IMPORT_STATEMENT = re.compile(r"^[ \t]*from nnfb\.data import (?:\([^)]*\)|[^\n]*)", re.MULTILINE)
FOLDERS = ("nnfb", "ui", "pages", "tests", "benchmarks")
IMPORTED = imported_from_nnfb_data()


def test_the_scan_finds_the_loaders_names_and_its_building_blocks():
    """The scan above sees what it is meant to (else the test below would pass on nothing)."""
    assert {"load_strokes", "StrokeTable", "DEFAULT_MAX_BYTES", "parse_csv", "read_bytes"} <= set(IMPORTED)


@pytest.mark.parametrize("name", IMPORTED)
def test_every_name_the_project_imports_is_in_nnfb_data(name):
    assert getattr(nnfb.data, name) is not None
    assert name in nnfb.data.__all__, f"{name} is imported from nnfb.data but is not one of its public names"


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
