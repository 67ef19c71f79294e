"""The model kinds a bundle holds: how each is trained, written to its file and read back (checked).

One entry per kind in :data:`MODEL_KINDS`. Reading never imports torch: the network is read from ``nn.npz`` into
:class:`~nnfb.models.network.TrainedNetwork`; only ``train`` of the ``nn`` kind imports the torch trainer.
"""

from __future__ import annotations

import functools
import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np

from nnfb.bundle.strict import Checker
from nnfb.errors import BundleError, InputError
from nnfb.models import forest
from nnfb.models.network import MAX_HIDDEN_SIZE, NetworkParams, TrainedNetwork
from nnfb.models.npz import ArrayFileError

NN_FILE = "nn.npz"
REFUSED = "is not a plain data file (corrupt, or it holds Python objects); nnfb refused to load it"


Progress = Callable[[int, int], None]
Fit = Callable[[dict[str, Any], np.ndarray, np.ndarray, np.ndarray | None, Progress | None], Any]


@dataclass(frozen=True)
class ModelKind:
    """How one kind of model is trained, saved and loaded."""

    name: str
    filename: str
    train: Callable[..., Any]  # trainer(fit): (X, y, params, random_state, groups=None, progress=None) -> model
    encode: Callable[[Any], tuple[dict[str, Any], bytes]]  # model -> (its metadata entry, its file's bytes)
    decode: Callable[[bytes, dict[str, Any], int, Checker], Any]  # (bytes, entry, n_features, checker) -> model


@dataclass(frozen=True)
class Deferred:
    """A model read from a checked file whose building is left to its first use (see :class:`ModelSet`)."""

    build: Callable[[], Any]


# -- the network ----------------------------------------------------------------------------------------------


def trainer(fit: Fit) -> Callable[..., Any]:
    """A kind's ``train``, the one signature every kind is trained with: ``fit(params, X, y, groups, progress)``
    with ``random_state`` among the hyper-parameters. ``groups`` are the participant ids (a kind that needs none
    ignores them); ``progress(done, total)`` hears the training go on (the same model with or without it)."""

    def train(
        X: np.ndarray,
        y: np.ndarray,
        params: dict[str, Any],
        random_state: int,
        groups: np.ndarray | None = None,
        progress: Progress | None = None,
    ) -> Any:
        return fit({**params, "random_state": random_state}, X, y, groups, progress)

    return train


def _fit_nn(
    params: dict[str, Any], X: np.ndarray, y: np.ndarray, groups: np.ndarray | None, progress: Progress | None
) -> TrainedNetwork:
    from nnfb.models.mlp import ExpertNetwork  # torch: training only

    return ExpertNetwork(**params).fit(X, y, groups, progress=progress).network_


def _encode_nn(model: TrainedNetwork) -> tuple[dict[str, Any], bytes]:
    entry = {"params": model.get_params(), "n_epochs": model.n_epochs, "temperature": model.temperature}
    return entry, model.to_npz()


def _decode_nn(data: bytes, entry: dict[str, Any], n_features: int, check: Checker) -> TrainedNetwork:
    check.obj(entry, "models.nn", ("file", "params", "n_epochs", "temperature"))
    params = checked_params(NetworkParams, entry["params"], "models.nn.params", check)
    n_epochs = entry["n_epochs"]  # null: not recorded (a bundle converted from an early format 1)
    if n_epochs is not None:
        check.integer(n_epochs, "models.nn.n_epochs", 1, params["max_epochs"])
    temperature = check.number(entry["temperature"], "models.nn.temperature", 0.0, 1000.0, lo_open=True)
    try:
        network = TrainedNetwork.from_npz(data, temperature=temperature, params=params, n_epochs=n_epochs)
    except ArrayFileError as err:
        raise BundleError(f"{check.where}: {NN_FILE} {REFUSED} ({err}). Retrain the model.") from None
    except InputError as err:
        raise BundleError(f"{check.where}: {NN_FILE} is corrupt ({str(err).rstrip('.')}); retrain the model.") from None
    if network.hidden_size != params["hidden_size"] or network.n_features_in_ != n_features:
        raise BundleError(
            f"{check.where}: {NN_FILE} is corrupt (weights for {network.hidden_size} hidden units and "
            f"{network.n_features_in_} features; the metadata records {params['hidden_size']} and {n_features}); "
            "retrain the model."
        )
    return network


# -- the forest -----------------------------------------------------------------------------------------------


def _fit_forest(
    params: dict[str, Any], X: np.ndarray, y: np.ndarray, groups: np.ndarray | None, progress: Progress | None
) -> forest.RandomForestModel:
    return forest.RandomForestModel(**params).fit(X, y, progress=progress)  # the forest needs no groups


def _decode_forest(data: bytes, entry: dict[str, Any], n_features: int, check: Checker) -> Deferred:
    check.obj(entry, "models.forest", ("file", "params", "n_trees", "n_leaves"))
    params = checked_params(forest.RandomForestModel, entry["params"], "models.forest.params", check)
    check.integer(params["n_estimators"], "models.forest.params.n_estimators", 1, forest.MAX_TREES)
    if params["max_depth"] is not None:
        check.integer(params["max_depth"], "models.forest.params.max_depth", 1, 1000)
    check.integer(params["min_samples_leaf"], "models.forest.params.min_samples_leaf", 1, 10**9)
    check.integer(params["random_state"], "models.forest.params.random_state", 0, 2**63 - 1)
    feats = params["max_features"]
    if not (
        feats is None
        or feats in ("sqrt", "log2")
        or (isinstance(feats, float) and 0 < feats <= 1)
        or (isinstance(feats, int) and 1 <= feats <= n_features)
    ):
        check.fail(
            "models.forest.params.max_features", "'sqrt', 'log2', a fraction in (0, 1], a feature count or null", feats
        )
    n_trees = check.integer(entry["n_trees"], "models.forest.n_trees", 1, forest.MAX_TREES)
    n_leaves = check.integer(entry["n_leaves"], "models.forest.n_leaves", 1, forest.MAX_NODES)
    if n_trees != params["n_estimators"]:
        check.fail("models.forest.n_trees", f"params.n_estimators ({params['n_estimators']})", n_trees)
    try:
        arrays = forest.read_forest_file(data, n_features)
    except ArrayFileError as err:
        raise BundleError(f"{check.where}: {forest.FOREST_FILE} {REFUSED} ({err}). Retrain the model.") from None
    except (ValueError, IndexError) as err:
        detail = (str(err).splitlines() or [type(err).__name__])[0][:160]
        raise BundleError(f"{check.where}: {forest.FOREST_FILE} is corrupt ({detail}); retrain the model.") from None
    found_trees, found_leaves = len(arrays["node_offsets"]) - 1, int((arrays["children_left"] < 0).sum())
    if found_trees != n_trees or found_leaves != n_leaves:
        raise BundleError(
            f"{check.where}: {forest.FOREST_FILE} is corrupt ({found_trees} trees with {found_leaves} leaves; "
            f"the metadata records {n_trees} and {n_leaves}); retrain the model."
        )
    # Every array is checked; the search structures (leaf boxes, ancestors) are built when the forest is first
    # used, so a command that only uses the network does not pay for them.
    return Deferred(functools.partial(forest.RandomForestModel.from_state, params, arrays, n_features))


def checked_params(cls: Any, raw: Any, key: str, check: Checker) -> dict[str, Any]:
    """``raw`` as the hyper-parameters of ``cls``: exactly its parameter names, each of its type and range."""
    names = cls.param_names()
    params = check.obj(raw, key, names)
    for name in names:
        value = params[name]
        if isinstance(value, float) and not math.isfinite(value):
            check.fail(f"{key}.{name}", "a finite number", value)
    try:
        cls(**params).validate_params()
    except InputError as err:
        raise BundleError(
            f"{check.where}: {check.name} is not consistent ({key}: {str(err).rstrip('.')}); retrain the model."
        ) from None
    return dict(params)


MODEL_KINDS: dict[str, ModelKind] = {
    "nn": ModelKind("nn", NN_FILE, trainer(_fit_nn), _encode_nn, _decode_nn),
    "forest": ModelKind("forest", forest.FOREST_FILE, trainer(_fit_forest), forest.forest_to_file, _decode_forest),
}

__all__ = ["MAX_HIDDEN_SIZE", "MODEL_KINDS", "NN_FILE", "Deferred", "ModelKind"]
