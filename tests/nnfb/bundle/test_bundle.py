"""Model bundles: reproducible training, bit-for-bit save/load, atomic saves, a bundle as files for the library."""

from __future__ import annotations

import json

import numpy as np
import pytest

from nnfb.bundle import ModelBundle, check_bundle_destination, train_bundle
from nnfb.plausibility import PLAUSIBILITY_GRID


def test_save_load_round_trip(small_bundle, saved_bundle, small_table):
    loaded = ModelBundle.load(saved_bundle)
    assert loaded.feature_names == small_bundle.feature_names
    assert loaded.model_id == small_bundle.model_id
    X = small_bundle.scale(small_table.X[:50])
    np.testing.assert_array_equal(
        loaded.model("nn").expert_probability(X), small_bundle.model("nn").expert_probability(X)
    )
    meta = json.loads((saved_bundle / "metadata.json").read_text())
    assert meta["format"] == "nnfb-model-bundle"
    assert set(meta["schema"]["features"]) == set(small_bundle.feature_names)
    assert meta["models"]["nn"]["params"]["hidden_size"] == 32


def test_same_seed_same_model_different_seed_different_model(small_table):
    params = {"nn": {"hidden_size": 16, "max_epochs": 5}}
    a = train_bundle(small_table, kinds=("nn",), params=params, random_state=1)
    b = train_bundle(small_table, kinds=("nn",), params=params, random_state=1)
    c = train_bundle(small_table, kinds=("nn",), params=params, random_state=2)
    X = a.scale(small_table.X[:100])
    pa, pb, pc = (m.model("nn").expert_probability(X) for m in (a, b, c))
    np.testing.assert_array_equal(pa, pb)
    assert not np.allclose(pa, pc)


def test_bounds_default_to_training_range_and_schema_wins(small_bundle, small_table):
    spec = small_bundle.schema["drill_force"]
    assert spec.lower == small_table.X[:, small_bundle.feature_names.index("drill_force")].min()
    assert spec.upper == small_table.X[:, small_bundle.feature_names.index("drill_force")].max()


def test_network_learns_the_classes(small_bundle, small_table):
    p = small_bundle.expert_probability(small_table.X)
    accuracy = ((p >= 0.5) == (small_table.labels == 1)).mean()
    assert accuracy > 0.8


def test_a_forest_only_bundle_loads_back(small_table, tmp_path):
    bundle = train_bundle(small_table, kinds=("forest",), params={"forest": {"n_estimators": 5}})
    loaded = ModelBundle.load(bundle.save(tmp_path / "forest_only"))
    assert set(loaded.models) == {"forest"}
    X = bundle.scale(small_table.X[:20])
    np.testing.assert_array_equal(
        loaded.model("forest").expert_probability(X), bundle.model("forest").expert_probability(X)
    )


# -- format 2 on disk -------------------------------------------------------------------------------------------


def test_a_saved_bundle_is_its_manifest_metadata_and_plain_weight_arrays(small_bundle, saved_bundle):
    assert sorted(p.name for p in saved_bundle.iterdir()) == ["manifest.json", "metadata.json", "nn.npz"]
    with np.load(saved_bundle / "nn.npz", allow_pickle=False) as data:
        shapes = {name: (data[name].shape, data[name].dtype) for name in data.files}
    f64 = np.dtype(np.float64)
    assert shapes == {"W1": ((32, 6), f64), "b1": ((32,), f64), "W2": ((2, 32), f64), "b2": ((2,), f64)}
    meta = json.loads((saved_bundle / "metadata.json").read_text())
    assert meta["format_version"] == 2 and meta["models"]["nn"]["file"] == "nn.npz"
    assert meta["models"]["nn"]["temperature"] == small_bundle.model("nn").temperature > 0
    assert meta["expert_quantiles"]["levels"][:3] == [0.0, 0.01, 0.02]
    assert np.array(meta["expert_quantiles"]["values"]).shape == (101, 6)
    advice = meta["advice"]
    assert (advice["policy"], advice["quantile"]) == ("experts", 0.05)
    # β chosen on the training table (nnfb.plausibility): one of the grid, with the shares it was chosen by
    assert advice["plausibility"] in PLAUSIBILITY_GRID
    assert [beta for beta, _ in advice["plausibility_trials"]["on_edge"]] == list(
        PLAUSIBILITY_GRID[: len(advice["plausibility_trials"]["on_edge"])]
    )
    training = meta["training"]
    assert training["calibration"] == {
        "method": "temperature",
        "fitted_on": "validation",
        "temperature": meta["models"]["nn"]["temperature"],
    }
    assert training["validation"]["n_strokes"] > 0 and training["subset"] is None
    manifest = json.loads((saved_bundle / "manifest.json").read_text())
    assert set(manifest["files"]) == {"metadata.json", "nn.npz"}
    assert manifest["signature"]["algorithm"] == "hmac-sha256" and len(manifest["signature"]["key_id"]) == 16


def test_the_training_record_names_the_strokes_it_learned_from(small_bundle, small_table):
    t = small_bundle.training
    assert t["data_fingerprint"] == small_table.fingerprint and t["data_sha256"] == small_table.content_hash
    assert (t["n_strokes"], t["n_expert"] + t["n_novice"]) == (len(small_table), len(small_table))
    assert small_bundle.expert_quantiles.shape == (101, 6)
    subset = train_bundle(
        small_table.subset(np.arange(400)),
        params={"nn": {"hidden_size": 8, "max_epochs": 2}},
        subset={"rows": 400, "seed": 3},
    )
    assert subset.training["subset"] == {"rows": 400, "seed": 3}


def test_the_same_bundle_saves_to_the_same_bytes(small_bundle, saved_bundle, tmp_path):
    again = small_bundle.save(tmp_path / "again")
    for name in ("manifest.json", "metadata.json", "nn.npz"):
        assert (again / name).read_bytes() == (saved_bundle / name).read_bytes(), name
    loaded = ModelBundle.load(saved_bundle)
    assert loaded.files() == small_bundle.files()


def test_loaded_and_trained_bundles_give_identical_margins_probabilities_and_targets(
    small_bundle, saved_bundle, small_table
):
    from nnfb.constraints import FeedbackSettings
    from nnfb.feedback import generate_feedback

    loaded = ModelBundle.load(saved_bundle)
    X = small_bundle.scale(small_table.X[:200])
    a, b = small_bundle.model("nn"), loaded.model("nn")
    assert np.array_equal(a.decision_margin(X), b.decision_margin(X))
    assert np.array_equal(a.predict_proba(X), b.predict_proba(X))
    assert np.array_equal(a.expert_loss_and_gradient(X)[1], b.expert_loss_and_gradient(X)[1])
    session = small_table.subset(np.arange(60))
    runs = [
        generate_feedback(bundle, session, methods=("nnfb",), settings=FeedbackSettings.create())
        for bundle in (small_bundle, loaded)
    ]
    records = [[{k: v for k, v in r.items() if k != "seconds"} for r in run.to_records()] for run in runs]
    assert records[0] == records[1] and len(records[0]) > 0


# -- saving: atomic, never over something that is not a bundle ---------------------------------------------------


def test_save_refuses_a_destination_that_is_not_a_bundle_before_writing(small_bundle, tmp_path):
    from nnfb.errors import BundleError

    a_file = tmp_path / "notes.txt"
    a_file.write_text("keep me")
    busy = tmp_path / "busy"
    busy.mkdir()
    (busy / "thesis.tex").write_text("keep me too")
    link = tmp_path / "link"
    link.symlink_to(busy)
    for target, message in (
        (a_file, "exists and is not a folder"),
        ("/dev/null", "exists and is not a folder"),
        (busy, r"folder holding other files \('thesis\.tex'\)"),
        (link, "is a symbolic link"),
    ):
        with pytest.raises(BundleError, match=message):
            small_bundle.save(target)
    assert a_file.read_text() == "keep me" and sorted(p.name for p in busy.iterdir()) == ["thesis.tex"]
    assert check_bundle_destination(tmp_path / "new") == tmp_path / "new"


def test_save_replaces_an_old_bundle_atomically_and_leaves_nothing_behind(small_bundle, tmp_path):
    target = tmp_path / "model"
    target.mkdir()
    (target / "nn.pt").write_bytes(b"an old format-1 file")
    (target / "metadata.json").write_text("{}")
    small_bundle.save(target)
    assert sorted(p.name for p in target.iterdir()) == ["manifest.json", "metadata.json", "nn.npz"]
    assert [p.name for p in tmp_path.iterdir()] == ["model"]
    empty = tmp_path / "empty"
    empty.mkdir()
    assert ModelBundle.load(small_bundle.save(empty)).model_id == small_bundle.model_id


def test_a_failed_save_leaves_the_destination_as_it_was(small_bundle, tmp_path, monkeypatch):
    import nnfb.bundle.storage as storage
    from nnfb.errors import BundleError

    target = small_bundle.save(tmp_path / "model")
    before = {p.name: p.read_bytes() for p in target.iterdir()}
    real_open = storage.os.open

    def failing_open(path, flags, *args, **kwargs):
        if str(path).endswith("nn.npz") and flags & storage.os.O_CREAT:
            raise OSError(28, "No space left on device")
        return real_open(path, flags, *args, **kwargs)

    monkeypatch.setattr(storage.os, "open", failing_open)
    with pytest.raises(BundleError, match=r"Cannot save the model to .*No space left on device"):
        small_bundle.save(target)
    monkeypatch.undo()
    assert {p.name: p.read_bytes() for p in target.iterdir()} == before
    assert [p.name for p in tmp_path.iterdir()] == ["model"]


def test_a_bad_seed_is_refused_before_training(small_table):
    from nnfb.errors import InputError

    for seed in (-5, 2**64, 1.5, True):
        with pytest.raises(InputError, match="random seed must be a whole number from 0 to 2\\*\\*63 - 1"):
            train_bundle(small_table, random_state=seed)


# -- a bundle as files (the session library) ------------------------------------------------------------------


def test_files_and_from_files_round_trip(small_bundle, small_table):
    files = small_bundle.files()
    assert set(files) == {"manifest.json", "metadata.json", "nn.npz"}
    back = ModelBundle.from_files(files)
    X = small_bundle.scale(small_table.X[:30])
    assert np.array_equal(
        back.expert_probability(small_table.X[:30]), small_bundle.expert_probability(small_table.X[:30])
    )
    assert np.array_equal(back.model("nn").decision_margin(X), small_bundle.model("nn").decision_margin(X))
    assert back.files() == files


def test_from_files_needs_no_signature_but_every_hash_and_value(small_bundle):
    from nnfb.errors import BundleError
    from nnfb.integrity import build_manifest

    content = small_bundle.content_files()
    foreign = {**content, "manifest.json": build_manifest(content, b"x" * 32)}
    assert ModelBundle.from_files(foreign).model_id == small_bundle.model_id  # the library is the trust root
    files = small_bundle.files()
    tampered = {**files, "nn.npz": files["nn.npz"][:-1] + bytes([files["nn.npz"][-1] ^ 1])}
    with pytest.raises(BundleError, match=r"the stored model: nn\.npz does not match its hash"):
        ModelBundle.from_files(tampered)
    with pytest.raises(BundleError, match="manifest.json is missing; restore the bundle's copy of it"):
        ModelBundle.from_files({k: v for k, v in files.items() if k != "manifest.json"})
    with pytest.raises(BundleError, match=r"holds 'forest\.npz', which manifest\.json does not list"):
        ModelBundle.from_files({**files, "forest.npz": b"x"}, where="model abc")
    metadata = json.loads(files["metadata.json"])
    metadata["scaler"]["maximum"][0] = metadata["scaler"]["minimum"][0] + 1e-6
    edited = {**content, "metadata.json": json.dumps(metadata).encode()}
    with pytest.raises(BundleError, match="expert_quantiles of 'stroke_length' must be inside the training range"):
        ModelBundle.from_files({**edited, "manifest.json": build_manifest(edited, b"x" * 32)})


def test_asking_whether_a_bundle_has_a_model_kind_does_not_build_it():
    from nnfb.bundle.core import ModelSet
    from nnfb.bundle.kinds import Deferred

    built = []
    models = ModelSet({"forest": Deferred(lambda: built.append("forest") or "a forest")})
    assert "forest" in models and "nn" not in models and not built
    assert models["forest"] == "a forest" and built == ["forest"]


def test_the_model_id_names_the_schema_the_bundle_was_trained_with(small_table):
    """The same strokes trained without a schema file and with one (or with two different ones) made bundles of one
    model id, which reports print as the model's identity: the id is of the bundle's effective schema too."""
    from dataclasses import replace

    from nnfb import FeatureSpec, Schema

    params = {"nn": {"hidden_size": 8, "max_epochs": 2}}
    table = small_table.subset(list(range(300)), name="ids.csv")

    def trained(schema):
        return train_bundle(replace(table, schema=schema), kinds=("nn",), params=params, random_state=0)

    def under(**changes):
        return Schema(tuple(FeatureSpec(n, **changes.get(n, {})) for n in table.feature_names))

    plain = trained(None)
    cm = trained(under(stroke_length={"unit": "cm"}))
    frozen = trained(under(drill_force={"mutable": False}))
    advice = trained(under(drill_force={"advice_lower": 0.3, "advice_upper": 0.6}))
    closed = trained(under(drill_force={"lower": float(table.X[:, -1].min())}))  # the data's minimum, given
    assert len({b.model_id for b in (plain, cm, frozen, advice, closed)}) == 5
    assert trained(under(stroke_length={"unit": "cm"})).model_id == cm.model_id  # the same schema: the same id
    # A schema file saying what the column names say is the bundle trained without one: the same bundle, one id.
    assert trained(Schema.infer(table.feature_names)).model_id == plain.model_id
