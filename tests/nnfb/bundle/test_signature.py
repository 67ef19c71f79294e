"""Tamper evidence: any change to any file of a saved bundle is refused; trust-model vouches for another's bundle.

The catalogue (tests/nnfb/bad_inputs, BUNDLES) names each attack once for every entry point; here are the properties
behind it: every byte of every file counts, files cannot be swapped between bundles, added or removed, and a
bundle from another installation loads only after ``trust-model`` checked and re-signed it.
"""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from nnfb.bundle import ModelBundle, train_bundle, trust_bundle
from nnfb.cli import main
from nnfb.errors import BundleError
from nnfb.integrity import installation_key, key_id
from tests.conftest import make_table
from tests.nnfb.bad_inputs import resign

FILES = ("manifest.json", "metadata.json", "nn.npz", "forest.npz")


@pytest.fixture(scope="module")
def pair(tmp_path_factory) -> tuple[Path, Path]:
    """Two saved bundles with the same features (different seeds), each with a network and a forest."""
    table = make_table(n=400, seed=5)
    params = {"nn": {"hidden_size": 8, "max_epochs": 3}, "forest": {"n_estimators": 4, "max_depth": 3}}
    root = tmp_path_factory.mktemp("pair")
    return tuple(  # type: ignore[return-value]
        train_bundle(table, kinds=("nn", "forest"), params=params, random_state=seed).save(root / f"b{seed}")
        for seed in (0, 1)
    )


def copy(source: Path, tmp_path: Path, name: str = "copy") -> Path:
    target = tmp_path / name
    shutil.copytree(source, target)
    return target


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(name=st.sampled_from(FILES), where=st.floats(0, 1, exclude_max=True), mask=st.integers(1, 255))
def test_flipping_any_bits_of_any_byte_of_any_file_is_refused(pair, tmp_path_factory, name, where, mask):
    target = copy(pair[0], tmp_path_factory.mktemp("flip"))
    data = bytearray((target / name).read_bytes())
    data[int(where * len(data))] ^= mask
    (target / name).write_bytes(bytes(data))
    with pytest.raises(BundleError):
        ModelBundle.load(target)


@pytest.mark.parametrize("name", FILES)
def test_a_file_swapped_in_from_another_bundle_is_refused(pair, tmp_path, name):
    target = copy(pair[0], tmp_path)
    shutil.copyfile(pair[1] / name, target / name)
    with pytest.raises(BundleError, match=r"does not match its hash in manifest\.json|does not match its signature"):
        ModelBundle.load(target)


def test_the_manifest_and_metadata_of_another_bundle_do_not_fit_these_weights(pair, tmp_path):
    target = copy(pair[0], tmp_path)
    for name in ("manifest.json", "metadata.json"):
        shutil.copyfile(pair[1] / name, target / name)
    with pytest.raises(BundleError, match=r"(forest|nn)\.npz does not match its hash"):
        ModelBundle.load(target)


@pytest.mark.parametrize("name", ("metadata.json", "nn.npz", "forest.npz"))
def test_a_removed_file_is_refused_and_so_is_an_added_one(pair, tmp_path, name):
    target = copy(pair[0], tmp_path)
    (target / name).unlink()
    with pytest.raises(BundleError, match=rf"{name.replace('.', '[.]')} is missing"):
        ModelBundle.load(target)
    target = copy(pair[0], tmp_path, "added")
    (target / "density.npz").write_bytes((target / "nn.npz").read_bytes())
    with pytest.raises(BundleError, match=r"holds 'density\.npz', which is not one of its files"):
        ModelBundle.load(target)


def test_a_file_managers_litter_is_passed_over_and_nothing_else(pair, tmp_path):
    """A bundle folder opened in macOS Finder gets a .DS_Store, copied by a Mac onto a USB stick it gets '._' twins,
    shown by Windows Explorer a Thumbs.db or desktop.ini: the bundle was refused ("holds '.DS_Store', which is not
    one of its files"). None of them is ever read; anything else extra is still refused, and so is litter that is
    not a plain file."""
    target = copy(pair[0], tmp_path)
    for name in (".DS_Store", "._nn.npz", "._metadata.json", "Thumbs.db", "desktop.ini"):
        (target / name).write_bytes(b"\x00\x05\x16\x07 Finder's or Explorer's own data")
    assert ModelBundle.load(target).model_id == ModelBundle.load(pair[0]).model_id
    (target / "ds_store").write_bytes(b"")
    with pytest.raises(BundleError, match=r"holds 'ds_store', which is not one of its files"):
        ModelBundle.load(target)
    (target / "ds_store").unlink()
    (target / "._link").symlink_to(target / "nn.npz")
    with pytest.raises(BundleError, match=r"'\._link' is a symbolic link"):
        ModelBundle.load(target)


def test_a_bundle_folder_with_a_file_managers_litter_may_be_replaced(pair, tmp_path):
    target = copy(pair[0], tmp_path)
    (target / ".DS_Store").write_bytes(b"\x00")
    bundle = ModelBundle.load(pair[1])
    assert ModelBundle.load(bundle.save(target)).model_id == bundle.model_id


def test_a_folder_that_is_no_bundle_is_said_to_be_none_before_its_sub_folders(pair, tmp_path):
    """`--model ~/Documents` said "'Photos' is not a plain file (a folder or a device); a model bundle holds plain
    files only. Remove it, or retrain the model": advice to remove the user's own folder. A folder without a
    manifest.json or a metadata.json is not a bundle, whatever it holds; a bundle's sub-folder is still refused."""
    documents = tmp_path / "Documents"
    (documents / "Photos").mkdir(parents=True)
    (documents / "notes.txt").write_text("mine")
    for load in (ModelBundle.load, trust_bundle):
        with pytest.raises(BundleError, match=r"Documents' is not an nnfb model bundle \(no manifest\.json\)") as no:
            load(documents)
        assert "Remove" not in str(no.value) and "Photos" not in str(no.value)
    target = copy(pair[0], tmp_path)
    (target / "Photos").mkdir()
    with pytest.raises(BundleError, match=r"'Photos' is not a plain file \(a folder or a device\)"):
        ModelBundle.load(target)


def test_dropping_the_forest_everywhere_without_the_key_is_refused(pair, tmp_path):
    target = copy(pair[0], tmp_path)
    meta = json.loads((target / "metadata.json").read_text())
    del meta["models"]["forest"]
    (target / "metadata.json").write_text(json.dumps(meta))
    (target / "forest.npz").unlink()
    manifest = json.loads((target / "manifest.json").read_text())
    del manifest["files"]["forest.npz"]
    from nnfb.integrity import manifest_bytes

    (target / "manifest.json").write_bytes(manifest_bytes(manifest))
    with pytest.raises(BundleError, match="does not match its signature"):
        ModelBundle.load(target)


def test_a_link_inside_the_bundle_is_never_followed(pair, tmp_path):
    target = copy(pair[0], tmp_path)
    outside = tmp_path / "weights.npz"
    shutil.move(target / "nn.npz", outside)
    (target / "nn.npz").symlink_to(outside)  # the very same bytes, through a link: still refused
    with pytest.raises(BundleError, match=r"'nn\.npz' is a symbolic link; a model bundle holds plain files only"):
        ModelBundle.load(target)


# -- another installation, and trust-model ------------------------------------------------------------------------


def test_a_bundle_of_another_installation_loads_only_after_trust_model(pair, tmp_path, capsys):
    target = copy(pair[0], tmp_path)
    resign(target, key=b"o" * 32)
    with pytest.raises(
        BundleError,
        match=rf"saved by another nnfb installation \(key {key_id(b'o' * 32)}\); if you "
        r"trust it, run 'python -m nnfb trust-model .*copy'",
    ):
        ModelBundle.load(target)
    before = {n: (target / n).read_bytes() for n in ("metadata.json", "nn.npz", "forest.npz")}
    assert main(["trust-model", str(target)]) == 0
    out = capsys.readouterr().out
    own = key_id(installation_key())
    assert f"signed with this installation's key {own} (it was signed with {key_id(b'o' * 32)})" in out
    assert installation_key().hex() not in out  # the key itself is never printed
    loaded = ModelBundle.load(target)
    assert {n: (target / n).read_bytes() for n in before} == before  # only the manifest was rewritten
    X = np.full((3, 6), 0.4)
    assert np.array_equal(
        loaded.model("nn").decision_margin(X), ModelBundle.load(pair[0]).model("nn").decision_margin(X)
    )
    assert main(["trust-model", str(target)]) == 0
    assert "Already trusted" in capsys.readouterr().out


def test_trust_model_checks_everything_before_signing(pair, tmp_path, capsys):
    target = copy(pair[0], tmp_path)
    resign(target, key=b"o" * 32)
    data = bytearray((target / "nn.npz").read_bytes())
    data[100] ^= 1
    (target / "nn.npz").write_bytes(bytes(data))
    assert main(["trust-model", str(target)]) == 2
    assert "nn.npz does not match its hash in manifest.json" in capsys.readouterr().err
    inconsistent = copy(pair[0], tmp_path, "inconsistent")
    meta = json.loads((inconsistent / "metadata.json").read_text())
    meta["scaler"]["minimum"][0] = meta["scaler"]["maximum"][0] + 1
    (inconsistent / "metadata.json").write_text(json.dumps(meta))
    resign(inconsistent, key=b"o" * 32)
    with pytest.raises(BundleError, match=r"scaler\.minimum\['stroke_length'\] must be at most its maximum"):
        trust_bundle(inconsistent)
    assert key_id(b"o" * 32) in (inconsistent / "manifest.json").read_text()  # not signed


def test_trust_model_will_not_sign_a_bundle_of_this_installation_that_was_changed(pair, tmp_path):
    target = copy(pair[0], tmp_path)
    manifest = json.loads((target / "manifest.json").read_text())
    manifest["files"]["nn.npz"] = "0" * 64
    from nnfb.integrity import manifest_bytes

    (target / "manifest.json").write_bytes(manifest_bytes(manifest))
    with pytest.raises(BundleError, match="signed by this installation and changed since"):
        trust_bundle(target)


def test_without_a_key_every_bundle_is_another_installations(pair, tmp_path, monkeypatch):
    monkeypatch.setenv("NNFB_SECRET_FILE", str(tmp_path / "fresh" / "secret.key"))
    with pytest.raises(BundleError, match="saved by another nnfb installation"):
        ModelBundle.load(pair[0])
    assert not (tmp_path / "fresh").exists()  # loading never makes a key
