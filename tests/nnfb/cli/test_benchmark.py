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


def _tiny_run(csv_path, tmp_path, capsys, *extra):
    """A one-fold, 40-stroke protocol of NNFB and NNFB (paper): the JSON document and the Markdown."""
    out, md = tmp_path / "results.json", tmp_path / "tables.md"
    sizes = ["--test-novices", "1", "--max-test-strokes", "40", "--svm-train-size", "200"]
    argv = ["benchmark", "--data", str(csv_path), "--methods", "nnfb,nnfb-paper", *sizes, *extra]
    code = main([*argv, "--out", str(out), "--markdown", str(md), "--no-progress"])
    assert code == 0, capsys.readouterr().err
    return json.loads(out.read_text(encoding="utf-8"))["results"][0], md.read_text(encoding="utf-8")


def test_typicality_sets_nnfbs_beta_on_every_fold_and_is_recorded(csv_path, tmp_path, capsys):
    """--typicality B: NNFB's and NNFB (paper)'s β on every fold instead of the fold model's own; the JSON's
    configuration and every fold's record say so, the Markdown too, and another β gives other targets."""
    own, own_md = _tiny_run(csv_path, tmp_path, capsys)
    assert own["config"]["method_params"]["nnfb"]["plausibility"] is None
    (fold,) = own["folds"]
    chosen = fold["methods"][0]["params"]["plausibility"]  # the fold's model's own, chosen at training
    novice = fold["novice"]
    assert (
        f"typicality weight of nnfb and nnfb-paper: β chosen at training on each fold ({novice} {chosen:g})" in own_md
    )
    runs = {}
    for beta in ("0", "40"):
        run, md = _tiny_run(csv_path, tmp_path, capsys, "--typicality", beta)
        for method in ("nnfb", "nnfb-paper"):
            assert run["config"]["method_params"][method]["plausibility"] == float(beta)
        (fold,) = run["folds"]
        assert {m["method"]: m["params"]["plausibility"] for m in fold["methods"]} == {
            "nnfb": float(beta),
            "nnfb-paper": float(beta),
        }
        assert f"typicality weight of nnfb and nnfb-paper: β = {beta} on every fold (set for the run)" in md
        runs[beta] = fold["methods"][0]
    assert chosen not in (0.0, 40.0)  # so each given β is not the fold's own
    # NNFB's targets move with β (the paper's selection rates confidence alone).
    assert runs["0"]["mean_l1"] != runs["40"]["mean_l1"]
