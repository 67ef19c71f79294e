"""ui.uploads: one path per session upload — read once against the model, and that table is what is stored."""

from __future__ import annotations

import os
from pathlib import Path

import pytest

from nnfb import InputError, SessionStore
from ui.uploads import keep_in_library, read_session

ROOT = Path(__file__).resolve().parents[2]
SAMPLES = sorted((ROOT / "sample_data" / "sessions").glob("*.csv"))


class Upload:
    """What the dashboard needs of Streamlit's UploadedFile."""

    def __init__(self, name: str, data: bytes) -> None:
        self.name, self._data = name, data

    def getvalue(self) -> bytes:
        return self._data


def test_a_session_is_read_against_the_model_features_and_schema(small_bundle):
    data = SAMPLES[0].read_bytes().replace(b"drill_force", b"drill_force,extra", 1)
    data = b"\n".join(line + b",1" if i else line for i, line in enumerate(data.splitlines()))
    table = read_session(Upload("mine.csv", data), small_bundle)
    assert table.feature_names == small_bundle.feature_names
    assert table.schema.names == small_bundle.schema.names
    assert table.name == "mine.csv" and "extra" not in table.frame.columns
    assert any("Ignored column 'extra':" in w for w in table.warnings)


def test_a_session_without_a_model_metric_is_refused_with_the_file_name(small_bundle):
    data = b"participant,stroke,drill_force\nN1,1,0.3\n"
    with pytest.raises(InputError, match=r"'short\.csv': column 'stroke_length' is missing"):
        read_session(Upload("short.csv", data), small_bundle)


def test_keep_in_library_keeps_an_upload_once_and_never_raises(tmp_path, small_bundle, monkeypatch):
    monkeypatch.setenv("NNFB_DB", str(tmp_path / "uploads.db"))
    raw = SAMPLES[0].read_bytes()
    table = read_session(Upload(SAMPLES[0].name, raw), small_bundle)
    first = keep_in_library(table, SAMPLES[0].name)
    again = keep_in_library(read_session(Upload("same content.csv", raw), small_bundle), "same content.csv")
    assert first.created and not again.created and again.session_ids == first.session_ids
    stored = SessionStore(os.environ["NNFB_DB"]).session_table(first.session_ids[0])
    assert stored.feature_names == table.feature_names and len(stored) == len(table)  # the table read, stored
    monkeypatch.setenv("NNFB_DB", str(tmp_path))  # a folder: the library is unusable, the upload still goes on
    assert keep_in_library(table, SAMPLES[0].name) is None
