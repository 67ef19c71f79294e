"""The baselines' random forest: trained with scikit-learn, stored and evaluated as plain numpy arrays.

:class:`RandomForestModel` follows the estimator contract (the constructor stores hyper-parameters, ``fit`` learns
attributes ending in ``_``). After ``fit`` the scikit-learn estimator is discarded: the trees live in flat node
arrays, which is what the bundle saves (``forest.npz``, loaded with ``allow_pickle=False``) and what a fast,
vectorised evaluator walks (one ``np.where`` per depth level over every stroke × tree at once).

Exactness. scikit-learn casts X to float32 and sends a sample left when ``x32 <= threshold`` (a float64). Every
threshold is stored here rounded *down* to the largest float32 not above it, so ``x32 <= t32`` decides exactly as
scikit-learn does, and trees' probabilities are summed in tree order and divided by T as scikit-learn does:
:meth:`RandomForestModel.expert_probability` equals ``predict_proba(X)[:, 1]`` bit for bit.

Structure for the search methods (:mod:`nnfb.methods.forest_search`). Leaves are numbered depth-first (left
before right) so that every node's subtree is a contiguous leaf range; each leaf has a box (``leaf_lower_ < x32 <=
leaf_upper_`` per feature, ±inf where the path never splits on it) and a list of ancestors (node, went left).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from functools import cached_property
from typing import Any

import numpy as np

from nnfb.data import EXPERT as EXPERT_CLASS  # the one definition of "expert = 1"
from nnfb.errors import InputError, NotFittedError
from nnfb.models.base import check_strokes, check_training_data
from nnfb.models.npz import npz_bytes, read_npz
from nnfb.params import HasParams, check_param

FOREST_FILE = "forest.npz"
_CHUNK_CELLS = 1_000_000  # strokes × trees walked at once by the evaluator (bounds its memory)
MAX_TREES = 10_000  # a saved forest with more trees is refused (the dashboard trains 120)
MAX_NODES = 20_000_000
MAX_TREE_DEPTH = 500
_ARRAY_NAMES = ("node_offsets", "children_left", "children_right", "feature", "threshold", "value", "classes")


def float32_floor(values: np.ndarray) -> np.ndarray:
    """The largest float32 ≤ each value (as float32): ``x32 <= v`` ⟺ ``x32 <= float32_floor(v)`` for float32 x."""
    values = np.asarray(values, dtype=np.float64)
    out = values.astype(np.float32)
    above = out.astype(np.float64) > values
    out[above] = np.nextafter(out[above], np.float32(-np.inf))
    return out


def float32_ceil(values: np.ndarray) -> np.ndarray:
    """The smallest float32 ≥ each value (as float32)."""
    values = np.asarray(values, dtype=np.float64)
    out = values.astype(np.float32)
    below = out.astype(np.float64) < values
    out[below] = np.nextafter(out[below], np.float32(np.inf))
    return out


@dataclass(kw_only=True, eq=False)
class RandomForestModel(HasParams):
    """Random forest for expert (1) vs novice (0) on scaled features, evaluated in pure numpy.

    Trained by scikit-learn's ``RandomForestClassifier`` (bootstrap, ``n_jobs=1`` so the same seed gives the same
    forest on any machine), then converted to arrays; no scikit-learn object is kept or ever unpickled.
    Hyper-parameter defaults were chosen by measurement on the sample data (BENCHMARKS.md, issue 3).
    """

    n_estimators: int = 120
    max_depth: int | None = 8
    min_samples_leaf: int = 20
    max_features: str | float | int | None = "sqrt"
    random_state: int = 0

    def validate_params(self) -> None:
        super().validate_params()
        check_param(self.n_estimators >= 1, "n_estimators", "at least 1", self.n_estimators)
        check_param(self.min_samples_leaf >= 1, "min_samples_leaf", "at least 1", self.min_samples_leaf)
        check_param(self.max_depth is None or self.max_depth >= 1, "max_depth", "at least 1 (or None)", self.max_depth)

    def fit(
        self, X: np.ndarray, y: np.ndarray, progress: Callable[[int, int], None] | None = None
    ) -> RandomForestModel:
        """Grow the forest; ``progress(trees, n_estimators)`` hears it grow, in about twenty steps.

        With ``progress`` the trees are added in steps (scikit-learn's ``warm_start``), which gives the same forest
        as one call: each new tree's seed is drawn from the same generator, in the same order (a test compares them).
        """
        from sklearn.ensemble import RandomForestClassifier

        X, y = check_training_data(X, y)
        self.validate_params()
        # The hyper-parameters are RandomForestClassifier's own, by name: they pass through as they are.
        estimator = RandomForestClassifier(**self.get_params(), n_jobs=1, warm_start=progress is not None)
        if progress is None:
            estimator.fit(X, y)
        else:
            step = max(1, self.n_estimators // 20)
            progress(0, self.n_estimators)
            for trees in (*range(step, self.n_estimators, step), self.n_estimators):
                estimator.set_params(n_estimators=trees).fit(X, y)
                progress(trees, self.n_estimators)
        self._set_state(arrays_from_sklearn(estimator), X.shape[1])
        return self

    @classmethod
    def from_sklearn(cls, estimator: Any) -> RandomForestModel:
        """Wrap a fitted scikit-learn ``RandomForestClassifier`` (classes 0/1) in the array form."""
        params = {
            k: estimator.get_params()[k] for k in ("n_estimators", "max_depth", "min_samples_leaf", "max_features")
        }
        model = cls(**params, random_state=estimator.get_params()["random_state"] or 0)
        model._set_state(arrays_from_sklearn(estimator), int(estimator.n_features_in_))
        return model

    # -- persistence ------------------------------------------------------------------------------------------
    def state(self) -> dict[str, np.ndarray]:
        """The raw node arrays (what ``forest.npz`` holds)."""
        self._check_fitted()
        return {name: self.arrays_[name].copy() for name in _ARRAY_NAMES}

    @classmethod
    def from_state(cls, params: dict[str, Any], arrays: dict[str, np.ndarray], n_features: int) -> RandomForestModel:
        """Rebuild from :meth:`state` arrays, validating every index so a corrupt file cannot misbehave."""
        model = cls(**params)
        model._set_state(validate_arrays(arrays, n_features), n_features)
        return model

    def _set_state(self, arrays: dict[str, np.ndarray], n_features: int) -> None:
        offsets = arrays["node_offsets"]
        n_nodes = int(offsets[-1])
        tree_of_node = np.repeat(np.arange(len(offsets) - 1), np.diff(offsets))
        is_leaf = arrays["children_left"] < 0
        base = offsets[tree_of_node]
        self.arrays_ = arrays
        self.n_features_in_ = int(n_features)
        self.n_trees_ = len(offsets) - 1
        self.is_leaf_ = is_leaf
        # Leaves point to themselves, so walking ``max_depth_`` levels lands every sample on its leaf.
        node_ids = np.arange(n_nodes)
        self.left_ = np.where(is_leaf, node_ids, arrays["children_left"] + base).astype(np.intp)
        self.right_ = np.where(is_leaf, node_ids, arrays["children_right"] + base).astype(np.intp)
        self.feature_ = np.where(is_leaf, 0, arrays["feature"]).astype(np.intp)
        self.threshold_ = np.where(is_leaf, np.float32(np.inf), float32_floor(arrays["threshold"]))
        self.roots_ = offsets[:-1].astype(np.intp)
        self.tree_of_node_ = tree_of_node
        expert_col = int(np.flatnonzero(arrays["classes"] == EXPERT_CLASS)[0])
        novice_col = 1 - expert_col
        self.node_value_ = arrays["value"][:, expert_col].astype(np.float64)
        self.node_votes_expert_ = arrays["value"][:, expert_col] > arrays["value"][:, novice_col]
        self._build_leaves()

    def _build_leaves(self) -> None:
        """Depth-first leaf numbering, per-node leaf ranges, depth, and each leaf's ancestors (node, went left)."""
        n_nodes = len(self.left_)
        leaf_start = np.zeros(n_nodes, dtype=np.intp)
        leaf_end = np.zeros(n_nodes, dtype=np.intp)
        leaf_of_node = np.full(n_nodes, -1, dtype=np.intp)
        depth = np.zeros(n_nodes, dtype=np.intp)
        leaf_nodes: list[int] = []
        anc_leaf: list[int] = []
        anc_node: list[int] = []
        anc_left: list[bool] = []
        left, right, is_leaf = self.left_.tolist(), self.right_.tolist(), self.is_leaf_.tolist()
        path: list[tuple[int, bool]] = []

        def visit(node: int, d: int) -> None:
            leaf_start[node] = len(leaf_nodes)
            depth[node] = d
            if is_leaf[node]:
                leaf_of_node[node] = len(leaf_nodes)
                for ancestor, went_left in path:
                    anc_leaf.append(len(leaf_nodes))
                    anc_node.append(ancestor)
                    anc_left.append(went_left)
                leaf_nodes.append(node)
            else:
                path.append((node, True))
                visit(left[node], d + 1)
                path[-1] = (node, False)
                visit(right[node], d + 1)
                path.pop()
            leaf_end[node] = len(leaf_nodes)

        for root in self.roots_.tolist():
            visit(root, 0)
        self.leaf_node_ = np.asarray(leaf_nodes, dtype=np.intp)
        self.leaf_of_node_ = leaf_of_node
        self.node_leaf_start_ = leaf_start
        self.node_leaf_end_ = leaf_end
        self.max_depth_ = int(depth.max()) if n_nodes else 0
        self.leaf_tree_ = self.tree_of_node_[self.leaf_node_]
        self.leaf_value_ = self.node_value_[self.leaf_node_]
        self.leaf_votes_expert_ = self.node_votes_expert_[self.leaf_node_]
        anc_leaf_a = np.asarray(anc_leaf, dtype=np.intp)
        anc_node_a = np.asarray(anc_node, dtype=np.intp)
        anc_left_a = np.asarray(anc_left, dtype=bool)
        self.ancestor_leaf_, self.ancestor_node_, self.ancestor_left_ = anc_leaf_a, anc_node_a, anc_left_a
        n_leaves, m = len(leaf_nodes), self.n_features_in_
        lower = np.full((n_leaves, m), -np.inf, dtype=np.float32)
        upper = np.full((n_leaves, m), np.inf, dtype=np.float32)
        feats = self.feature_[anc_node_a]
        thr = self.threshold_[anc_node_a]
        np.minimum.at(upper, (anc_leaf_a[anc_left_a], feats[anc_left_a]), thr[anc_left_a])
        np.maximum.at(lower, (anc_leaf_a[~anc_left_a], feats[~anc_left_a]), thr[~anc_left_a])
        self.leaf_lower_, self.leaf_upper_ = lower, upper

    def _check_fitted(self) -> None:
        if not hasattr(self, "arrays_"):
            raise NotFittedError("This RandomForestModel is not fitted yet; call fit(X, y) or load a model bundle.")

    # -- prediction -------------------------------------------------------------------------------------------
    def _as_float32(self, X: np.ndarray) -> np.ndarray:
        self._check_fitted()
        return check_strokes(X, self.n_features_in_).astype(np.float32)

    def apply(self, X: np.ndarray) -> np.ndarray:
        """The leaf (global leaf number, depth-first order) each stroke reaches in each tree, shape (n, T)."""
        X32 = self._as_float32(X)
        out = np.empty((len(X32), self.n_trees_), dtype=np.intp)
        chunk = max(1, _CHUNK_CELLS // max(self.n_trees_, 1))
        for start in range(0, len(X32), chunk):
            out[start : start + chunk] = self.leaf_of_node_[self._walk(X32[start : start + chunk])]
        return out

    def _walk(self, X32: np.ndarray) -> np.ndarray:
        node = np.broadcast_to(self.roots_, (len(X32), self.n_trees_))
        flat = X32.ravel()
        row_start = (np.arange(len(X32)) * X32.shape[1])[:, None]
        for _ in range(self.max_depth_):
            values = flat[row_start + self.feature_[node]]
            node = np.where(values <= self.threshold_[node], self.left_[node], self.right_[node])
        return node

    def expert_probability(self, X: np.ndarray) -> np.ndarray:
        """H(x), shape (n,): identical to scikit-learn's ``predict_proba(X)[:, 1]`` for the same forest."""
        X32 = self._as_float32(X)
        out = np.empty(len(X32))
        chunk = max(1, _CHUNK_CELLS // max(self.n_trees_, 1))
        for start in range(0, len(X32), chunk):
            out[start : start + chunk] = self.mean_of_trees(self.node_value_[self._walk(X32[start : start + chunk])])
        return out

    def mean_of_trees(self, per_tree: np.ndarray) -> np.ndarray:
        """Average (n, T) per-tree values the way scikit-learn does: summed in tree order from 0, then / T."""
        total = np.zeros(per_tree.shape[0])
        for t in range(per_tree.shape[1]):
            total += per_tree[:, t]
        return total / self.n_trees_

    def predict_proba(self, X: np.ndarray) -> np.ndarray:
        """(n, 2) class probabilities (novice, expert), identical to scikit-learn's ``predict_proba``."""
        X32 = self._as_float32(X)
        out = np.empty((len(X32), 2))
        chunk = max(1, _CHUNK_CELLS // max(self.n_trees_, 1))
        for start in range(0, len(X32), chunk):
            nodes = self._walk(X32[start : start + chunk])
            for column in (0, 1):
                out[start : start + chunk, column] = self.mean_of_trees(self.arrays_["value"][nodes, column])
        return out

    # -- structure the search methods read (nnfb.methods.forest_search) ---------------------------------------
    @cached_property
    def feature_thresholds_(self) -> tuple[np.ndarray, ...]:
        """Per feature, the sorted unique float32 thresholds of every split on it (the forest's value cells)."""
        split = ~self.is_leaf_
        return tuple(np.unique(self.threshold_[split & (self.feature_ == f)]) for f in range(self.n_features_in_))

    @cached_property
    def split_nodes_(self) -> np.ndarray:
        return np.flatnonzero(~self.is_leaf_)

    @cached_property
    def leaf_lower_next_(self) -> np.ndarray:
        """The smallest float32 inside each leaf box (the float32 just above ``leaf_lower_``)."""
        return np.nextafter(self.leaf_lower_, np.float32(np.inf))

    def n_leaves(self) -> int:
        return len(self.leaf_node_)


def arrays_from_sklearn(estimator: Any) -> dict[str, np.ndarray]:
    """Flat node arrays of a fitted scikit-learn forest (trees concatenated; child indices local to each tree)."""
    classes = np.asarray(estimator.classes_)
    if classes.tolist() != [0, 1]:
        raise InputError(f"The forest must be trained on classes 0 (novice) and 1 (expert), got {classes.tolist()}.")
    trees = [e.tree_ for e in estimator.estimators_]
    counts = [t.node_count for t in trees]
    return {
        "node_offsets": np.concatenate([[0], np.cumsum(counts)]).astype(np.int64),
        "children_left": np.concatenate([t.children_left for t in trees]).astype(np.int64),
        "children_right": np.concatenate([t.children_right for t in trees]).astype(np.int64),
        "feature": np.concatenate([t.feature for t in trees]).astype(np.int64),
        "threshold": np.concatenate([t.threshold for t in trees]).astype(np.float64),
        "value": np.concatenate([t.value[:, 0, :] for t in trees]).astype(np.float64),
        "classes": classes.astype(np.int64),
    }


def validate_arrays(arrays: dict[str, np.ndarray], n_features: int) -> dict[str, np.ndarray]:
    """Check shapes, dtypes and every index of loaded node arrays; raise ValueError naming the first problem."""
    missing = [name for name in _ARRAY_NAMES if name not in arrays]
    if missing:
        raise ValueError(f"forest arrays lack {missing}")
    out = {}
    for name in _ARRAY_NAMES:
        a = np.asarray(arrays[name])
        kind = "f" if name in ("threshold", "value") else "i"
        if a.dtype.kind != kind:
            raise ValueError(f"forest array {name!r} has dtype {a.dtype}")
        out[name] = a.astype(np.float64 if kind == "f" else np.int64)
    offsets = out["node_offsets"]
    if offsets.ndim != 1 or len(offsets) < 2 or offsets[0] != 0 or (np.diff(offsets) < 1).any():
        raise ValueError("forest node offsets are not increasing from 0")
    n = int(offsets[-1])
    for name in ("children_left", "children_right", "feature", "threshold"):
        if out[name].shape != (n,):
            raise ValueError(f"forest array {name!r} has shape {out[name].shape}, expected ({n},)")
    if out["classes"].tolist() != [0, 1] or out["value"].shape != (n, 2):
        raise ValueError("forest class values are not for classes [0, 1]")
    local = np.arange(n) - np.repeat(offsets[:-1], np.diff(offsets))
    size = np.repeat(np.diff(offsets), np.diff(offsets))
    left, right, feature = out["children_left"], out["children_right"], out["feature"]
    leaf = left < 0
    if ((right < 0) != leaf).any() or (leaf & ((left != -1) | (right != -1))).any():
        raise ValueError("forest nodes have a single child")
    split = ~leaf
    # Children after their parent and inside their own tree: no cycles, no jumps into another tree.
    for child in (left, right):
        if ((child[split] <= local[split]) | (child[split] >= size[split])).any():
            raise ValueError("forest child index out of range")
    if ((feature[split] < 0) | (feature[split] >= n_features)).any():
        raise ValueError("forest split on an unknown feature")
    # Leaves are found by recursion (_build_leaves): a chain of nodes deeper than any real tree is refused here.
    base = np.repeat(offsets[:-1], np.diff(offsets))
    children = np.stack([left + base, right + base])  # global indices (only read at split nodes)
    frontier = offsets[:-1]
    for _level in range(MAX_TREE_DEPTH + 1):
        frontier = np.unique(children[:, frontier[split[frontier]]])
        if not len(frontier):
            break
    else:
        raise ValueError(f"forest has a tree deeper than {MAX_TREE_DEPTH} levels")
    if not np.isfinite(out["threshold"][split]).all() or not np.isfinite(out["value"]).all():
        raise ValueError("forest holds non-finite thresholds or values")
    return out


# -- bundle integration (registered in nnfb.bundle.kinds.MODEL_KINDS) -----------------------------------------------
def forest_to_file(model: RandomForestModel) -> tuple[dict[str, Any], bytes]:
    """The bundle's record of a trained forest and its ``forest.npz`` (plain arrays, deterministic bytes)."""
    entry = {"params": model.get_params(), "n_trees": model.n_trees_, "n_leaves": model.n_leaves()}
    return entry, npz_bytes(model.state())


def read_forest_file(data: bytes, n_features: int) -> dict[str, np.ndarray]:
    """The checked node arrays a ``forest.npz`` holds (every index, shape and value, as :func:`validate_arrays`);
    ValueError (an :class:`~nnfb.models.npz.ArrayFileError` for a file that is not plain arrays) naming the first
    problem otherwise. Never unpickles. :meth:`RandomForestModel.from_state` builds the forest from them."""
    arrays = read_npz(data, _ARRAY_NAMES, kinds="iuf")
    offsets = arrays["node_offsets"]
    if offsets.ndim != 1 or len(offsets) - 1 > MAX_TREES or (len(offsets) and int(offsets[-1]) > MAX_NODES):
        raise ValueError(f"forest has more than {MAX_TREES:,} trees or {MAX_NODES:,} nodes")
    return validate_arrays(arrays, n_features)
