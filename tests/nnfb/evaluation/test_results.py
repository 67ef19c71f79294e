"""Protocol results (nnfb.evaluation.results): the JSON file round trip and what is not a results file."""

from __future__ import annotations

import json

import pytest

from nnfb.errors import InputError
from nnfb.evaluation import load_results, results_to_json, table1


def test_results_round_trip_through_json(result, tmp_path):
    path = tmp_path / "results.json"
    path.write_text(results_to_json([result]), encoding="utf-8")
    (back,) = load_results(path)
    assert back.to_dict() == json.loads(results_to_json([result]))["results"][0]
    assert table1([back]).equals(table1([result]))


def test_a_file_that_is_not_results_is_an_input_error(tmp_path):
    path = tmp_path / "other.json"
    path.write_text('{"format": "something-else"}', encoding="utf-8")
    with pytest.raises(InputError, match="not an nnfb benchmark results file"):
        load_results(path)


def test_a_file_from_an_older_version_loads_and_a_damaged_one_is_an_input_error(result, tmp_path):
    document = json.loads(results_to_json([result]))
    del document["results"][0]["nnfb_version"], document["results"][0]["data_sha256"]
    path = tmp_path / "old.json"
    path.write_text(json.dumps(document), encoding="utf-8")
    (back,) = load_results(path)
    assert back.nnfb_version == "" and back.data_sha256 == ""  # unknown, not this version
    current = tmp_path / "current.json"
    current.write_text(results_to_json([result]), encoding="utf-8")
    assert back.folds == load_results(current)[0].folds and table1([back]).equals(table1([result]))
    del document["results"][0]["folds"][0]["methods"][0]["n_strokes"]
    path.write_text(json.dumps(document), encoding="utf-8")
    with pytest.raises(InputError, match="damaged benchmark results file"):
        load_results(path)
