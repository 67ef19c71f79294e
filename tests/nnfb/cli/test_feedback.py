"""The command line contract (DESIGN §5): train, feedback, JSON/CSV records, exit status 2 on bad input."""

from __future__ import annotations

import csv
import io
import json

import pytest

from nnfb.results import RECORD_KEYS
from tests.conftest import SAMPLE, cli_files, run_cli
from tests.nnfb.cli.helpers import trained_model


@pytest.fixture(scope="module")
def files(tmp_path_factory, small_table):
    folder = tmp_path_factory.mktemp("cli")
    train, session = cli_files(folder, small_table, 60)
    return folder, train, session


@pytest.fixture(scope="module")
def model_dir(files):
    folder, train, _ = files
    return trained_model(folder, train)


def test_train_writes_a_bundle_and_says_so(model_dir, capsys):
    assert {p.name for p in model_dir.iterdir()} == {"manifest.json", "metadata.json", "nn.npz", "forest.npz"}


def test_train_prints_the_accuracy_on_participants_it_did_not_train_on(files, tmp_path, capsys):
    _, train, _ = files
    code, out, err = run_cli(capsys, "train", "--data", str(train), "--out", str(tmp_path / "m"), "--hidden-size", "8")
    assert code == 0, err
    saved = json.loads((tmp_path / "m" / "metadata.json").read_text(encoding="utf-8"))["training"]["validation"]
    line = next(line for line in out.splitlines() if line.startswith("Held-out accuracy"))
    assert f"{saved['accuracy']:.2f}" in line and f"{saved['n_strokes']} strokes" in line
    assert all(p in line for p in saved["participants"])


def test_feedback_json_matches_the_contract(model_dir, files, capsys):
    _, _, session = files
    code, out, err = run_cli(capsys, "feedback", "--model", str(model_dir), "--session", str(session))
    assert code == 0, err
    records = json.loads(out)
    assert len(records) == 60
    for record in records:
        assert set(RECORD_KEYS) <= set(record)
        assert record["method"] == "nnfb"
        assert 0 <= record["p_expert_before"] <= 1 and 0 <= record["p_expert_after"] <= 1
        assert record["p_expert_after"] >= record["p_expert_before"] - 1e-12
        assert isinstance(record["predicted_novice"], bool)
        assert record["predicted_novice"] == (record["p_expert_before"] < 0.5)
        assert len(record["changes"]) <= 1
        for change in record["changes"]:
            assert set(change) == {"feature", "from", "to", "unit"}
            assert (
                change["feature"] in record["message"].replace(" ", "_")
                or change["feature"].replace("_", " ") in record["message"]
            )
    assert any(r["changes"] for r in records), "some novice stroke should get a suggestion"


def test_feedback_options_freeze_bound_and_csv(model_dir, files, capsys, tmp_path):
    _, _, session = files
    out_file = tmp_path / "fb.csv"
    code, _, err = run_cli(
        capsys,
        "feedback",
        "--model",
        str(model_dir),
        "--session",
        str(session),
        "--method",
        "nnfb,exhaustive",
        "--max-changes",
        "2",
        "--freeze",
        "drill_force",
        "--bound",
        "drill_speed=10:30",
        "--lambda",
        "0.1",
        "--format",
        "csv",
        "--out",
        str(out_file),
    )
    assert code == 0, err
    rows = list(csv.DictReader(io.StringIO(out_file.read_text())))
    assert {r["method"] for r in rows} == {"nnfb", "exhaustive"}
    assert all("drill_force" not in r["changed_features"] for r in rows)
    assert all(int(r["n_changes"]) <= 2 for r in rows)


def test_feedback_can_train_on_the_fly(files, capsys):
    _, train, session = files
    code, out, err = run_cli(capsys, "feedback", "--train", str(train), "--session", str(session))
    assert code == 0, err
    assert len(json.loads(out)) == 60


def frozen_schema(model_dir) -> dict:
    schema = json.loads((model_dir / "metadata.json").read_text(encoding="utf-8"))["schema"]
    for spec in schema["features"].values():
        spec["mutable"] = False
    return schema


def test_a_schema_with_a_model_is_taken_when_it_is_the_models_own(model_dir, files, capsys):
    folder, _, session = files
    own = folder / "own.schema.json"
    own.write_text(json.dumps(json.loads((model_dir / "metadata.json").read_text())["schema"]), encoding="utf-8")
    code, out, err = run_cli(capsys, "feedback", "--model", str(model_dir), "--session", str(session), "--schema", own)
    assert code == 0, err
    assert len(json.loads(out)) == 60


@pytest.mark.parametrize(
    ("argv", "match"),
    [
        (["feedback", "--model", "MISSING", "--session", "x.csv"], "does not exist"),
        (["feedback", "--session", "x.csv"], "one of the arguments --model --train is required"),
        (["feedback", "--model", "{model}", "--session", "{session}", "--method", "nope"], "Unknown method 'nope'"),
        (["feedback", "--model", "{model}", "--session", "{session}", "--bound", "drill_force=a:b"], "must be numbers"),
        (["feedback", "--model", "{model}", "--session", "{session}", "--bound", "drill_force"], "FEATURE=LO:HI"),
        (["feedback", "--model", "{model}", "--session", "{session}", "--freeze", "nose"], "Unknown feature 'nose'"),
        (["feedback", "--model", "{model}", "--session", "{session}", "--max-changes", "0"], "at least 1"),
        (["feedback", "--model", "{model}", "--session", "{train_dir}"], "is a folder"),
        # --schema is the --train table's: with --model it was ignored, the run kept the bundle's schema unsaid
        (["feedback", "--model", "{model}", "--session", "{session}", "--schema", "{schema}"], "--schema goes with"),
        (["stream", "--model", "{model}", "--schema", "{schema}"], "--schema goes with --train"),
        (
            ["report", "--model", "{model}", "--session", "{session}", "--schema", "{schema}", "--out", "r.json"],
            "the model keeps",
        ),
        (["train", "--data", "nowhere.csv", "--out", "x"], "does not exist"),
        (["frobnicate"], "invalid choice"),
    ],
)
def test_bad_input_exits_2_with_one_line(model_dir, files, capsys, argv, match):
    folder, _, session = files
    schema = folder / "frozen.schema.json"  # the model's schema with every metric frozen
    schema.write_text(json.dumps(frozen_schema(model_dir)), encoding="utf-8")
    argv = [a.format(model=model_dir, session=session, train_dir=folder, schema=schema) for a in argv]
    code, out, err = run_cli(capsys, *argv)
    assert code == 2
    assert err.count("\n") == 1 and err.startswith("error: ")
    assert match in err
    assert "Traceback" not in err


def test_train_refuses_a_schema_whose_valid_range_is_one_value(tmp_path, capsys):
    """train, feedback --train and report --train read the schema alike: one line, exit 2, before training."""
    schema = json.loads((SAMPLE / "schema.json").read_text())
    schema["features"]["drill_force"].update(lower=0.5, upper=0.5)
    (tmp_path / "eq.schema.json").write_text(json.dumps(schema))
    train = tmp_path / "train.csv"
    lines = (SAMPLE / "mastoidectomy.csv").read_text().splitlines(keepends=True)
    train.write_text("".join(lines[:300] + lines[-300:]))  # experts first, novices last
    code, stdout, err = run_cli(
        capsys,
        "train",
        "--data",
        str(train),
        "--schema",
        str(tmp_path / "eq.schema.json"),
        "--out",
        str(tmp_path / "m"),
    )
    assert code == 2 and stdout == "" and err.count("\n") == 1
    assert "feature 'drill_force': lower and upper are both 0.5" in err
    assert not (tmp_path / "m").exists()


def test_train_takes_the_dashboards_subset_with_train_rows(files, tmp_path, capsys):
    """'train --train-rows N' trains on the seeded N strokes that the dashboard and 'report --train T --train-rows N'
    train on (the same model id for the same --seed), so the dashboard's model can be saved; train refused it
    ('unrecognized arguments: --train-rows')."""
    from nnfb.bundle import MODEL_KINDS, train_bundle
    from nnfb.data import load_strokes
    from nnfb.model_cache import training_subset

    _, train, _ = files
    out = tmp_path / "m"
    code, stdout, err = run_cli(
        capsys,
        "train",
        "--data",
        str(train),
        "--out",
        str(out),
        "--train-rows",
        "300",
        "--seed",
        "3",
        "--hidden-size",
        "8",
    )
    assert code == 0, err
    expected = train_bundle(
        training_subset(load_strokes(train, require_labels=True), 300, 3),
        kinds=tuple(MODEL_KINDS),
        params={"nn": {"hidden_size": 8}},
        random_state=3,
    )
    assert stdout.startswith(f"Trained model {expected.model_id} (nn, forest) on 300 strokes")
