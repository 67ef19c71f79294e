"""The forest model: exact agreement with scikit-learn, leaf geometry, safe save/load in the bundle."""

from __future__ import annotations

import json

import numpy as np
import pytest
from sklearn.ensemble import RandomForestClassifier

from nnfb.bundle import MODEL_KINDS, ModelBundle, train_bundle
from nnfb.errors import BundleError, InputError, NotFittedError
from nnfb.models.forest import (
    FOREST_FILE,
    RandomForestModel,
    float32_ceil,
    float32_floor,
    forest_to_file,
    validate_arrays,
)
from tests.conftest import make_table
from tests.nnfb.bad_inputs import resign


def _data(n: int = 1500, m: int = 5, seed: int = 0) -> tuple[np.ndarray, np.ndarray]:
    rng = np.random.default_rng(seed)
    X = rng.random((n, m))
    y = ((X[:, 0] + 0.6 * X[:, 1] - 0.5 * X[:, 2] + rng.normal(0, 0.3, n)) > 0.5).astype(int)
    return X, y


@pytest.fixture(scope="module")
def sk_and_model() -> tuple[RandomForestClassifier, RandomForestModel]:
    X, y = _data()
    sk = RandomForestClassifier(n_estimators=20, max_depth=5, min_samples_leaf=5, random_state=0, n_jobs=1).fit(X, y)
    return sk, RandomForestModel.from_sklearn(sk)


def _inputs_on_thresholds(sk: RandomForestClassifier, n: int, seed: int) -> np.ndarray:
    """Random strokes, many with a value exactly on, or one float64/float32 step around, a split threshold."""
    rng = np.random.default_rng(seed)
    X = rng.random((n, sk.n_features_in_)) * 1.4 - 0.2
    for e in sk.estimators_:
        tree = e.tree_
        split = tree.feature >= 0
        pick = rng.integers(0, split.sum(), n // 4)
        rows = rng.integers(0, n, n // 4)
        t = tree.threshold[split][pick]
        nudge = rng.integers(0, 5, n // 4)
        t = np.select(
            [nudge == 1, nudge == 2, nudge == 3, nudge == 4],
            [
                np.nextafter(t, np.inf),
                np.nextafter(t, -np.inf),
                float32_ceil(t).astype(float),
                float32_floor(t).astype(float),
            ],
            t,
        )
        X[rows, tree.feature[split][pick]] = t
    return X


def test_evaluator_equals_sklearn_bit_for_bit(sk_and_model) -> None:
    sk, model = sk_and_model
    X = _inputs_on_thresholds(sk, 4000, seed=1)
    assert np.array_equal(model.expert_probability(X), sk.predict_proba(X)[:, 1])
    assert np.array_equal(model.predict_proba(X), sk.predict_proba(X))
    assert model.expert_probability(X[0]).shape == (1,)


def test_trained_model_equals_its_sklearn_forest() -> None:
    X, y = _data(seed=3)
    model = RandomForestModel(n_estimators=7, max_depth=4, min_samples_leaf=3, random_state=5).fit(X, y)
    sk = RandomForestClassifier(n_estimators=7, max_depth=4, min_samples_leaf=3, random_state=5, n_jobs=1).fit(X, y)
    X_test = _inputs_on_thresholds(sk, 1000, seed=4)
    assert np.array_equal(model.expert_probability(X_test), sk.predict_proba(X_test)[:, 1])
    again = RandomForestModel(n_estimators=7, max_depth=4, min_samples_leaf=3, random_state=5).fit(X, y)
    assert all(np.array_equal(a, b) for a, b in zip(model.state().values(), again.state().values(), strict=True))


def test_apply_matches_sklearn_leaves_and_boxes_hold_the_stroke(sk_and_model) -> None:
    sk, model = sk_and_model
    X = _inputs_on_thresholds(sk, 300, seed=2)
    leaves = model.apply(X)
    offsets = model.state()["node_offsets"]
    assert np.array_equal(model.leaf_node_[leaves] - offsets[:-1], sk.apply(X))
    X32 = X.astype(np.float32)
    for i in range(len(X)):
        inside = (model.leaf_lower_ < X32[i]) & (X32[i] <= model.leaf_upper_)
        assert inside[leaves[i]].all()
        # Exactly one leaf per tree holds the stroke: the boxes of a tree partition the space.
        assert np.array_equal(np.flatnonzero(inside.all(axis=1)), np.sort(leaves[i]))


def test_leaf_ranges_are_contiguous_subtrees(sk_and_model) -> None:
    _, model = sk_and_model
    roots = model.roots_
    assert (model.node_leaf_start_[roots] == np.r_[0, model.node_leaf_end_[roots][:-1]]).all()
    split = model.split_nodes_
    left, right = model.left_[split], model.right_[split]
    assert (model.node_leaf_start_[left] == model.node_leaf_start_[split]).all()
    assert (model.node_leaf_end_[left] == model.node_leaf_start_[right]).all()
    assert (model.node_leaf_end_[right] == model.node_leaf_end_[split]).all()
    assert model.leaf_tree_.tolist() == sorted(model.leaf_tree_.tolist())


def test_fit_checks_input() -> None:
    X, y = _data(n=50)
    with pytest.raises(InputError, match="both classes"):
        RandomForestModel().fit(X, np.zeros(50, dtype=int))
    with pytest.raises(InputError, match="at least 1"):
        RandomForestModel(n_estimators=0).fit(X, y)
    with pytest.raises(NotFittedError, match="not fitted"):
        RandomForestModel().expert_probability(X)
    model = RandomForestModel(n_estimators=2, max_depth=2).fit(X, y)
    with pytest.raises(InputError, match="X has 4 features, but the model expects 5"):
        model.expert_probability(np.zeros((2, 4)))


def test_validate_arrays_rejects_corruption(sk_and_model) -> None:
    _, model = sk_and_model
    m = model.n_features_in_
    state = model.state()
    assert validate_arrays(state, m)["feature"].dtype == np.int64
    split = np.flatnonzero(state["children_left"] >= 0)[0]
    for name, change, message in [
        ("children_left", lambda a: a.__setitem__(split, split), "child index"),
        ("children_right", lambda a: a.__setitem__(split, 10**9), "child index"),
        ("feature", lambda a: a.__setitem__(split, m), "unknown feature"),
        ("threshold", lambda a: a.__setitem__(split, np.nan), "non-finite"),
    ]:
        broken = {k: v.copy() for k, v in state.items()}
        change(broken[name])
        with pytest.raises(ValueError, match=message):
            validate_arrays(broken, m)
    with pytest.raises(ValueError, match="lack"):
        validate_arrays({k: v for k, v in state.items() if k != "value"}, m)
    with pytest.raises(ValueError, match="dtype"):
        validate_arrays({**state, "feature": state["feature"].astype(float)}, m)


# -- bundle ---------------------------------------------------------------------------------------------------
@pytest.fixture(scope="module")
def forest_bundle_dir(tmp_path_factory):
    table = make_table(n=600, seed=2)
    bundle = train_bundle(
        table,
        kinds=("nn", "forest"),
        params={"nn": {"hidden_size": 8, "max_epochs": 3}, "forest": {"n_estimators": 10, "max_depth": 4}},
        random_state=0,
    )
    return table, bundle, bundle.save(tmp_path_factory.mktemp("forest") / "model")


def test_forest_is_a_registered_model_kind() -> None:
    assert MODEL_KINDS["forest"].filename == FOREST_FILE


def test_bundle_round_trip_keeps_the_forest(forest_bundle_dir) -> None:
    table, bundle, directory = forest_bundle_dir
    meta = json.loads((directory / "metadata.json").read_text())
    manifest = json.loads((directory / "manifest.json").read_text())
    assert len(manifest["files"][FOREST_FILE]) == 64
    assert meta["models"]["forest"]["params"]["n_estimators"] == 10
    assert meta["models"]["forest"]["n_trees"] == 10 and meta["models"]["forest"]["file"] == FOREST_FILE
    loaded = ModelBundle.load(directory)
    X = bundle.scale(table.X)
    assert np.array_equal(loaded.model("forest").expert_probability(X), bundle.model("forest").expert_probability(X))
    assert loaded.model("forest").n_leaves() == bundle.model("forest").n_leaves()
    with np.load(directory / FOREST_FILE, allow_pickle=False) as data:
        assert all(data[name].dtype != object for name in data.files)


def test_the_forest_file_is_the_same_bytes_for_the_same_forest(forest_bundle_dir) -> None:
    _, bundle, directory = forest_bundle_dir
    _, data = forest_to_file(bundle.model("forest"))
    assert data == (directory / FOREST_FILE).read_bytes()
    assert data == forest_to_file(ModelBundle.load(directory).model("forest"))[1]


def test_tampered_forest_is_refused(forest_bundle_dir, tmp_path) -> None:
    _, bundle, _ = forest_bundle_dir
    directory = bundle.save(tmp_path / "model")
    path = directory / FOREST_FILE
    blob = bytearray(path.read_bytes())
    blob[len(blob) // 2] ^= 0xFF
    path.write_bytes(bytes(blob))
    with pytest.raises(BundleError, match="forest.npz does not match its hash"):
        ModelBundle.load(directory)


def test_pickled_forest_file_is_refused_even_when_signed(forest_bundle_dir, tmp_path) -> None:
    _, bundle, _ = forest_bundle_dir
    directory = bundle.save(tmp_path / "model")
    state = bundle.model("forest").state()
    state["classes"] = np.array([0, 1], dtype=object)  # an object array can only be stored by pickling it
    with open(directory / FOREST_FILE, "wb") as handle:
        np.savez(handle, **state)
    resign(directory)
    with pytest.raises(BundleError, match="forest.npz is not a plain data file"):
        ModelBundle.load(directory)


def _chain(n_split: int) -> dict[str, np.ndarray]:
    """One tree that is a chain of ``n_split`` splits, each left child a leaf: valid indices, depth ``n_split``."""
    n = 2 * n_split + 1
    left, right = np.full(n, -1), np.full(n, -1)
    for i in range(n_split):
        left[2 * i], right[2 * i] = 2 * i + 1, 2 * i + 2
    return {
        "node_offsets": np.array([0, n]),
        "children_left": left,
        "children_right": right,
        "feature": np.where(left >= 0, 0, -2),
        "threshold": np.where(left >= 0, 0.5, -2.0),
        "value": np.ones((n, 2)),
        "classes": np.array([0, 1]),
    }


def test_a_forest_deeper_than_any_tree_is_refused() -> None:
    validate_arrays(_chain(400), 1)
    with pytest.raises(ValueError, match="deeper than 500 levels"):
        validate_arrays(_chain(600), 1)
