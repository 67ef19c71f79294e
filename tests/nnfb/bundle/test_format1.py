"""Format 1 → 2: a format-1 bundle is refused with the command that converts it, and converting it gives the very
same model (weights, calibration, validation, advice) in format 2, checked against the table it was trained on."""

from __future__ import annotations

import hashlib
import json
import shutil
from pathlib import Path

import numpy as np
import pytest

from nnfb.bundle import ModelBundle, train_bundle
from nnfb.bundle.format1 import convert, read_format1
from nnfb.cli import main
from nnfb.constraints import FeedbackSettings
from nnfb.data import load_strokes
from nnfb.errors import BundleError, InputError
from nnfb.feedback import generate_feedback
from nnfb.model_cache import training_subset
from tests.conftest import make_table
from tests.nnfb.bad_inputs import PICKLE_MARKER, hostile_pickle, to_csv, write_format1

PARAMS = {"nn": {"hidden_size": 12, "max_epochs": 6}, "forest": {"n_estimators": 4, "max_depth": 3}}


@pytest.fixture(scope="module")
def trained(tmp_path_factory):
    """A training CSV, the format-2 bundle trained on it, and the same bundle written as format 1."""
    root = tmp_path_factory.mktemp("format1")
    csv = root / "train.csv"
    csv.write_bytes(to_csv(make_table(n=900, seed=4).frame))
    table = load_strokes(csv, require_labels=True)
    bundle = train_bundle(table, kinds=("nn", "forest"), params=PARAMS, random_state=3)
    saved = bundle.save(root / "v2")
    return csv, table, bundle, write_format1(saved, root / "v1")


def records(bundle: ModelBundle, table) -> list[dict]:
    run = generate_feedback(
        bundle, table.subset(np.arange(80)), methods=("nnfb", "sv"), settings=FeedbackSettings.create()
    )
    return [{k: v for k, v in r.items() if k != "seconds"} for r in run.to_records()]


def test_a_format1_bundle_is_refused_with_the_command_that_converts_it(trained):
    *_, v1 = trained
    with pytest.raises(
        BundleError,
        match=rf"saved by nnfb '0\.1\.0' in bundle format 1, which this nnfb no longer "
        rf"loads; convert it with 'python -m nnfb convert-model {v1} --data TRAIN\.csv "
        r"--out NEW_DIR'",
    ):
        ModelBundle.load(v1)
    files = {p.name: p.read_bytes() for p in v1.iterdir()}  # as a library that stored it before format 2 keeps it
    with pytest.raises(
        BundleError,
        match=r"the stored model was saved by nnfb '0\.1\.0' in bundle format 1.*"
        r"'python -m nnfb convert-model DIR --data TRAIN\.csv --out NEW_DIR'",
    ):
        ModelBundle.from_files(files)


def test_converting_gives_the_same_model_bit_for_bit(trained, tmp_path, capsys):
    csv, table, bundle, v1 = trained
    out = tmp_path / "v2"
    assert main(["convert-model", str(v1), "--data", str(csv), "--out", str(out)]) == 0
    said = capsys.readouterr().out
    assert f"Converted model {bundle.model_id} (nn, forest) to bundle format 2; calibration reproduced" in said
    converted = ModelBundle.load(out)
    a, b = bundle.model("nn"), converted.model("nn")
    for name in ("W1", "b1", "W2", "b2"):
        assert np.array_equal(getattr(a, name), getattr(b, name))
    assert b.temperature == a.temperature and b.get_params() == a.get_params() and b.n_epochs == a.n_epochs
    assert converted.validation == bundle.validation
    assert np.array_equal(converted.expert_quantiles, bundle.expert_quantiles)
    keep = (
        "source",
        "data_sha256",
        "data_fingerprint",
        "n_strokes",
        "participants",
        "model_id",
        "valid_from_data",
        "calibration",
    )
    assert {k: converted.training[k] for k in keep} == {k: bundle.training[k] for k in keep}
    assert converted.training["conversion"] == {
        "from_format": 1,
        "from_nnfb_version": "0.1.0",
        "validation_split": "participants",
        "calibration": "reproduced",
        "recorded_temperature": a.temperature,
    }
    assert records(converted, table) == records(bundle, table)
    assert (v1 / "nn.pt").is_file() and not (v1 / "manifest.json").exists()  # the input is left as it was


def test_an_early_format1_bundle_gets_its_calibration_re_estimated_on_its_own_split(trained, tmp_path):
    _, table, bundle, _ = trained
    early = write_format1(bundle.save(tmp_path / "src"), tmp_path / "early", vintage="early")
    converted = convert(read_format1(early), table)
    conversion = converted.training["conversion"]
    assert conversion["validation_split"] == "strokes" and conversion["calibration"] == "re-estimated"
    assert conversion["recorded_temperature"] is None
    # The early trainer held out a seeded 15% of the strokes: the same rows are held out again.
    assert converted.validation["n_strokes"] == round(0.15 * len(table)) and converted.validation["participants"] == []
    X = bundle.scale(table.X)
    assert np.array_equal(converted.model("nn").decision_margin(X), bundle.model("nn").decision_margin(X))
    assert np.array_equal(
        converted.model("nn").expert_probability(X) >= 0.5, bundle.model("nn").expert_probability(X) >= 0.5
    )
    ModelBundle.from_files(converted.files())  # consistent by every load check


def test_a_subset_trained_by_the_model_cache_is_found_in_its_full_table(trained, tmp_path):
    _, table, *_ = trained
    subset = training_subset(table, 500, 9)
    bundle = train_bundle(subset, kinds=("nn",), params=PARAMS, random_state=9, subset={"rows": 500, "seed": 9})
    v1 = write_format1(bundle.save(tmp_path / "v2"), tmp_path / "v1")
    converted = convert(read_format1(v1), table)
    assert converted.training["subset"] == {"rows": 500, "seed": 9}
    assert converted.training["data_fingerprint"] == subset.fingerprint
    assert converted.training["conversion"]["calibration"] == "reproduced"


def test_another_table_is_refused(trained, tmp_path, capsys):
    *_, v1 = trained
    other = tmp_path / "other.csv"
    other.write_bytes(to_csv(make_table(n=900, seed=5).frame))
    assert main(["convert-model", str(v1), "--data", str(other), "--out", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err
    assert "--data 'other.csv' is not the table" in err and "the bundle was trained on 'train.csv'" in err
    assert not (tmp_path / "out").exists()


def test_an_edited_format1_scaler_is_refused(trained, tmp_path):
    _, table, _, v1 = trained
    edited = tmp_path / "edited"
    shutil.copytree(v1, edited)
    meta = json.loads((edited / "metadata.json").read_text())
    meta["scaler"]["maximum"][5] *= 2  # the edit issue 15 found accepted: verdicts flip
    (edited / "metadata.json").write_text(json.dumps(meta))
    with pytest.raises(BundleError, match="metadata.json's scaler is not the training table's range"):
        convert(read_format1(edited), table)


def test_format1_files_are_hash_checked_and_never_unpickled(trained, tmp_path):
    *_, v1 = trained
    tampered = tmp_path / "tampered"
    shutil.copytree(v1, tampered)
    (tampered / "nn.pt").write_bytes((tampered / "nn.pt").read_bytes() + b"x")
    with pytest.raises(BundleError, match="nn.pt does not match the hash recorded when it was saved"):
        read_format1(tampered)
    hostile = tmp_path / "hostile"
    shutil.copytree(v1, hostile)
    (hostile / "nn.pt").write_bytes(hostile_pickle())
    meta = json.loads((hostile / "metadata.json").read_text())
    meta["models"]["nn"]["sha256"] = hashlib.sha256(hostile_pickle()).hexdigest()
    (hostile / "metadata.json").write_text(json.dumps(meta))
    PICKLE_MARKER.unlink(missing_ok=True)
    with pytest.raises(BundleError, match="nn.pt is not a plain data file .*nnfb refused to load it"):
        read_format1(hostile)
    assert not PICKLE_MARKER.exists()
    linked = tmp_path / "linked"
    shutil.copytree(v1, linked)
    (linked / "nn.pt").unlink()
    (linked / "nn.pt").symlink_to("/etc/passwd")
    with pytest.raises(BundleError, match="'nn.pt' is a symbolic link"):
        read_format1(linked)


@pytest.mark.parametrize("out", ["{v1}", "{v1}/inside", "{csv}", "{file}"])
def test_convert_model_never_writes_over_or_into_an_input(trained, tmp_path, capsys, out):
    csv, _, _, v1 = trained
    a_file = tmp_path / "notes.txt"
    a_file.write_text("keep")
    before = sorted(p.name for p in Path(v1).iterdir())
    target = out.format(v1=v1, csv=csv, file=a_file)
    assert main(["convert-model", str(v1), "--data", str(csv), "--out", target]) == 2
    assert len(capsys.readouterr().err.splitlines()) == 1
    assert sorted(p.name for p in Path(v1).iterdir()) == before and a_file.read_text() == "keep"


def test_a_format2_bundle_needs_no_conversion(trained, tmp_path):
    *_, v1 = trained
    v2 = Path(v1).parent / "v2"
    with pytest.raises(BundleError, match="already in bundle format 2"):
        read_format1(v2)
    with pytest.raises(InputError):
        read_format1(tmp_path / "missing")


def test_convert_model_refuses_a_schema_that_is_not_the_models(trained, tmp_path, capsys):
    """The converted bundle keeps the schema the model was trained with; a --schema that says otherwise (here: a
    frozen metric) read the table with it and was then silently not the model's."""
    csv, table, bundle, v1 = trained
    own = tmp_path / "own.schema.json"
    own.write_text(json.dumps(bundle.schema.to_dict()))
    assert main(["convert-model", str(v1), "--data", str(csv), "--schema", str(own), "--out", str(tmp_path / "a")]) == 0
    capsys.readouterr()
    other = bundle.schema.to_dict()
    other["features"][bundle.feature_names[0]]["mutable"] = False
    edited = tmp_path / "frozen.schema.json"
    edited.write_text(json.dumps(other))
    out = tmp_path / "b"
    assert main(["convert-model", str(v1), "--data", str(csv), "--schema", str(edited), "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert "differs from the schema the model was trained with" in err and len(err.splitlines()) == 1
    assert not out.exists()
