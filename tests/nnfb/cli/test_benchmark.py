"""``python -m nnfb benchmark`` (nnfb.cli.benchmark): JSON and Markdown out, bad input exits 2 with one line."""

from __future__ import annotations

import json

import pytest

from nnfb.cli import main
from nnfb.evaluation import CLASSIFIERS
from tests.conftest import make_table


@pytest.fixture(scope="module")
def csv_path(tmp_path_factory):
    path = tmp_path_factory.mktemp("bench") / "tiny.csv"
    make_table(n=900, seed=3).frame.to_csv(path, index=False)
    return path


def test_cli_writes_json_and_markdown(csv_path, tmp_path, capsys):
    out, md = tmp_path / "results.json", tmp_path / "tables.md"
    sizes = ["--test-novices", "1", "--max-test-strokes", "40", "--svm-train-size", "200"]
    run = ["--methods", "rr", "--seed", "2", *sizes]
    code = main(["benchmark", "--data", str(csv_path), *run, "--out", str(out), "--markdown", str(md), "--no-progress"])
    assert code == 0, capsys.readouterr().err
    document = json.loads(out.read_text(encoding="utf-8"))
    assert document["format"] == "nnfb-benchmark" and len(document["results"]) == 1
    (run,) = document["results"]
    assert run["dataset"] == "tiny" and run["config"]["methods"] == ["rr"]
    assert run["config"]["random_state"] == 2 and len(run["folds"]) == 1
    fold = run["folds"][0]
    assert fold["novice"] not in fold["train_participants"] and fold["n_evaluated"] == 40
    assert set(fold["methods"][0]["effectiveness"]) == set(CLASSIFIERS)
    assert "**Table 1.**" in md.read_text(encoding="utf-8")


@pytest.mark.parametrize(
    ("extra", "expected"),
    [
        (["--test-novices", "4"], "4 test novice"),
        (["--test-novices", "0"], "at least 1"),
        (["--methods", "nope"], "Unknown method"),
        (["--jobs", "0"], "--jobs"),
        (["--max-test-strokes", "0"], "--max-test-strokes must be at least 1"),
    ],
)
def test_cli_bad_input_exits_2_with_one_line(csv_path, capsys, extra, expected):
    code = main(["benchmark", "--data", str(csv_path), "--no-progress", *extra])
    err = capsys.readouterr().err
    assert code == 2
    assert expected in err and err.count("\n") == 1 and "Traceback" not in err


def test_cli_missing_file_exits_2(tmp_path, capsys):
    assert main(["benchmark", "--data", str(tmp_path / "missing.csv")]) == 2
    assert "does not exist" in capsys.readouterr().err
