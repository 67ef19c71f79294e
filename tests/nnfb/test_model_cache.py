"""nnfb.model_cache: bundles trained once, kept on disk, loaded at the next start; never trusted when damaged."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

import nnfb.model_cache as model_cache
from nnfb import ModelBundle, load_or_train, model_cache_dir, training_subset
from tests.conftest import make_table


@pytest.mark.parametrize(
    ("value", "expected"),
    [
        (None, Path.home() / ".cache" / "nnfb" / "models"),
        ("", Path.home() / ".cache" / "nnfb" / "models"),
        ("off", None),
        ("OFF", None),
        ("0", None),
        ("no", None),
        ("false", None),
        ("~/models", Path.home() / "models"),
    ],
)
def test_cache_folder_comes_from_the_environment(value, expected):
    environ = {} if value is None else {"NNFB_MODEL_CACHE": value}
    assert model_cache_dir(environ) == expected


def test_the_code_fingerprint_covers_the_model_code(monkeypatch, tmp_path):
    first = model_cache.code_fingerprint()
    assert first == model_cache.code_fingerprint() and len(first) == 12
    fake = tmp_path / "nnfb"
    (fake / "models").mkdir(parents=True)
    (fake / "bundle").mkdir()
    names = ("bundle/__init__.py", "bundle/checks.py", "scaling.py", "integrity.py", "models/mlp.py")
    for name in names:
        (fake / name).write_text("x = 1\n")
    monkeypatch.setattr(model_cache, "_PACKAGE", fake)
    for name in names:  # any of them changes the folder name
        before = model_cache.code_fingerprint()
        (fake / name).write_text((fake / name).read_text() + "x = 2\n")
        assert model_cache.code_fingerprint() != before, name


def test_a_subset_is_seeded_and_in_table_order():
    table = make_table(n=300)
    a, b = training_subset(table, 100, 7), training_subset(table, 100, 7)
    assert len(a) == 100 and a.fingerprint == b.fingerprint
    assert a.fingerprint != training_subset(table, 100, 8).fingerprint
    assert a.name == "synthetic.csv (100 of 300 strokes)"
    assert training_subset(table, 100, 7, name="mine").name == "mine"
    assert training_subset(table, None, 7) is table and training_subset(table, 300, 7) is table
    stroke = a.frame["stroke"].astype(int).to_numpy()
    assert (np.diff(stroke) > 0).all()


@pytest.fixture
def counted_training(monkeypatch):
    """Counts the trainings load_or_train starts (with a small network, to keep the tests quick)."""
    calls = []
    real = model_cache.train_bundle

    def train(table, **kwargs):
        calls.append(len(table))
        return real(table, params={"nn": {"hidden_size": 16, "max_epochs": 5}}, **kwargs)

    monkeypatch.setattr(model_cache, "train_bundle", train)
    return calls


def test_a_bundle_is_trained_once_then_loaded(tmp_path, counted_training):
    table = make_table(n=400)
    first = load_or_train(table, tmp_path, limit=300, random_state=1)
    saved = [p for p in tmp_path.iterdir()]
    assert counted_training == [300] and len(saved) == 1 and (saved[0] / "metadata.json").is_file()
    again = load_or_train(table, tmp_path, limit=300, random_state=1)
    assert counted_training == [300], "loaded, not trained again"
    assert again.model_id == first.model_id and again is not first
    probe = table.X[:20]
    assert np.allclose(again.expert_probability(probe), first.expert_probability(probe))
    load_or_train(table, tmp_path, limit=300, random_state=2)  # other options: another bundle
    assert counted_training == [300, 300] and len(list(tmp_path.iterdir())) == 2


def test_a_damaged_bundle_is_trained_over(tmp_path, counted_training):
    table = make_table(n=200)
    load_or_train(table, tmp_path)
    (folder,) = tmp_path.iterdir()
    (folder / "nn.npz").write_bytes(b"not a model")
    bundle = load_or_train(table, tmp_path)
    assert counted_training == [200, 200] and isinstance(bundle, ModelBundle)
    assert ModelBundle.load(folder).model_id == bundle.model_id  # the fresh one replaced it
    assert [p.name for p in tmp_path.iterdir()] == [folder.name]  # no staging folder left behind


def test_without_a_folder_or_with_an_unwritable_one_nothing_is_kept(tmp_path, counted_training):
    table = make_table(n=200)
    assert isinstance(load_or_train(table, None), ModelBundle)
    blocked = tmp_path / "file"
    blocked.write_text("a file where the cache folder should be")
    assert isinstance(load_or_train(table, blocked), ModelBundle)
    assert counted_training == [200, 200] and [p.name for p in tmp_path.iterdir()] == ["file"]


def test_a_cached_bundle_records_its_subset_and_one_from_another_installation_is_retrained(
    tmp_path, counted_training, monkeypatch
):
    table = make_table(n=400)
    first = load_or_train(table, tmp_path, limit=300, random_state=4)
    assert first.training["subset"] == {"rows": 300, "seed": 4}
    monkeypatch.setenv("NNFB_SECRET_FILE", str(tmp_path.parent / f"{tmp_path.name}-other.key"))
    load_or_train(table, tmp_path, limit=300, random_state=4)  # signed by "another installation": retrained
    assert counted_training == [300, 300]
    (folder,) = tmp_path.iterdir()
    assert ModelBundle.load(folder).model_id == first.model_id  # and now signed with this key


def test_without_a_usable_key_the_bundle_is_returned_unsaved(tmp_path, counted_training, monkeypatch):
    blocked = tmp_path / "blocked"
    blocked.write_text("a file where the key's folder should be")
    monkeypatch.setenv("NNFB_SECRET_FILE", str(blocked / "secret.key"))
    cache = tmp_path / "cache"
    assert isinstance(load_or_train(make_table(n=200), cache), ModelBundle)
    assert not cache.exists() or list(cache.iterdir()) == []


def test_the_schema_a_bundle_records_is_known_before_training(tmp_path, counted_training):
    """nnfb.model_cache.trained_schema: the schema (and data-filled bounds) of the bundle load_or_train would make,
    without training; the session library matches a stored bundle to a training table by it."""
    import json
    from dataclasses import replace

    from nnfb import FeatureSpec, Schema
    from nnfb.bundle.training import stored_schema_identity

    table = make_table(n=400)
    frozen = Schema(tuple(FeatureSpec(n, unit="cm", mutable=n != "drill_force") for n in table.feature_names))
    for source, limit in ((table, 300), (replace(table, schema=frozen), 300), (table, None)):
        folder = tmp_path / f"{limit}-{source.schema is None}"
        load_or_train(source, folder, limit=limit, random_state=1)
        (saved,) = folder.iterdir()
        metadata = json.loads((saved / "metadata.json").read_text(encoding="utf-8"))
        assert model_cache.trained_schema(source, limit, 1) == stored_schema_identity(metadata)
    assert model_cache.trained_schema(table, 300, 1) != model_cache.trained_schema(table, 300, 2)  # other strokes
    assert model_cache.trained_schema(table, 300, 1) != model_cache.trained_schema(
        replace(table, schema=frozen), 300, 1
    )


def test_the_kinds_name_one_bundle_whatever_their_order(tmp_path, counted_training):
    """The same kinds in another order (or named twice) are the same bundle: one key, one training, one folder;
    the key of kinds in the registry's order is the one it always was (folders kept today are still found)."""
    import hashlib

    table = make_table(n=200)
    key = model_cache.bundle_key(table, None, 0, ("nn", "forest"))
    assert model_cache.bundle_key(table, None, 0, ("forest", "nn")) == key
    assert model_cache.bundle_key(table, None, 0, ("forest", "nn", "forest")) == key
    assert model_cache.bundle_key(table, None, 0, ("nn",)) != key
    assert model_cache.bundle_key(table, None, 0, ("forest",)) not in (
        key,
        model_cache.bundle_key(table, None, 0, ("nn",)),
    )
    identity = f"{table.fingerprint}:{model_cache.schema_key(table)}:None:0:nn,forest:{model_cache.code_fingerprint()}"
    assert key == hashlib.sha256(identity.encode()).hexdigest()[:20]
    first = load_or_train(table, tmp_path, kinds=("forest", "nn"))
    again = load_or_train(table, tmp_path, kinds=("nn", "forest"))
    assert counted_training == [200] and again.model_id == first.model_id
    assert [p.name for p in tmp_path.iterdir()] == [key]
