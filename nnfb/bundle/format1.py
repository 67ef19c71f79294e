"""Bundles of format 1 (``nn.pt``, hashes kept in ``metadata.json``), read only to convert them to format 2.

Format 1 stored the network with ``torch.save`` and recorded each model file's sha256 in the editable
``metadata.json``: its hashes catch accidents, not edits. So conversion trusts nothing it can recompute from the
training table, which the user must give (``--data``) and which must be the very table the bundle records
(its sha256, or the seeded subset of it the dashboard's model cache trained on):

* recomputed from the table and compared with the record: the scaler (a bundle whose recorded scaling differs is
  refused), the stroke and class counts and the participants;
* computed from the table (format 1 lacked them, or kept them in the editable file): the experts' quantile table,
  the network's held-out validation split — reproduced from the recorded seed with the split rule the bundle's
  vintage used (whole participants for bundles that record a temperature, random strokes before) — and on it the
  calibration temperature and the held-out accuracy;
* kept from the record, after checking: the schema, hyper-parameters, seed, epochs, model id and training time,
  and the weights (``torch.load(weights_only=True)``: tensors only, never a pickled object).

``training.conversion`` records the conversion: the format and nnfb version converted from, which split rule was
used, and whether the recorded temperature was ``reproduced`` exactly or ``re-estimated``.
"""

from __future__ import annotations

import io
import pickle
import re
import warnings
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from nnfb.bundle.core import ModelBundle
from nnfb.bundle.kinds import checked_params
from nnfb.bundle.storage import check_folder, list_plain_files, read_plain_file, where_label
from nnfb.bundle.strict import MANIFEST_FILE, METADATA_FILE, Checker, parse_json
from nnfb.bundle.training import (
    bundle_of,
    integer_features,
    network_records,
    participant_groups,
    table_record,
    valid_bounds_from_data,
)
from nnfb.data import StrokeTable
from nnfb.errors import BundleError, InputError
from nnfb.integrity import sha256_hex
from nnfb.models import forest
from nnfb.models.network import NetworkParams, TrainedNetwork, held_out_summary, validation_split
from nnfb.models.npz import ArrayFileError, read_npz
from nnfb.scaling import RangeScaler
from nnfb.schema import Schema
from nnfb.text import names_text, quote

FORMAT1_FILES = {"nn": "nn.pt", "forest": forest.FOREST_FILE}
_STATE_KEYS = {"0.weight": "W1", "0.bias": "b1", "2.weight": "W2", "2.bias": "b2"}
FIX = "give the bundle's own files, or retrain the model"


@dataclass(frozen=True, eq=False)
class Format1Bundle:
    """What a format-1 folder holds, read and hash-checked: its metadata, the network's weights, the forest."""

    directory: Path
    metadata: dict[str, Any]
    weights: dict[str, np.ndarray] | None  # W1, b1, W2, b2 as float64
    forest_arrays: dict[str, np.ndarray] | None

    @property
    def where(self) -> str:
        return where_label(self.directory)


def read_format1(directory: str | Path) -> Format1Bundle:
    """Read a format-1 bundle folder: plain files only, each model file matching the hash its metadata records."""
    directory = Path(directory)
    where = where_label(directory)
    check_folder(directory, where)
    names = list_plain_files(directory, where)
    if MANIFEST_FILE in names:
        raise BundleError(f"{where} is already in bundle format 2: it loads as it is, there is nothing to convert.")
    if METADATA_FILE not in names:
        raise BundleError(
            f"{where} is not an nnfb model bundle (no {METADATA_FILE}); give a folder 'nnfb train' wrote."
        )
    check = Checker(where, fix=FIX)
    metadata = parse_json(read_plain_file(directory / METADATA_FILE, where), METADATA_FILE, where, FIX)
    if not isinstance(metadata, dict) or metadata.get("format") != "nnfb-model-bundle":
        raise BundleError(f"{where} is not an nnfb model bundle (wrong format tag); {FIX}.")
    if metadata.get("format_version") != 1 or isinstance(metadata.get("format_version"), bool):
        raise BundleError(
            f"{where} is in bundle format {quote(metadata.get('format_version'))}; convert-model reads format 1 only."
        )
    models = check.obj(metadata.get("models"), "models", (), tuple(FORMAT1_FILES))
    if not models:
        raise BundleError(f"{where} holds no trained model; retrain it with 'python -m nnfb train'.")
    blobs = {}
    for kind, entry in models.items():
        entry = check.obj(entry, f"models.{kind}", ("sha256",), tuple(entry) if isinstance(entry, dict) else ())
        name = FORMAT1_FILES[kind]
        if name not in names:
            raise BundleError(f"{where}: {name} is missing; {FIX}.")
        data = read_plain_file(directory / name, where)
        if sha256_hex(data) != entry["sha256"]:
            raise BundleError(
                f"{where}: {name} does not match the hash recorded when it was saved (corrupt or modified); {FIX}."
            )
        blobs[kind] = data
    weights = _read_weights(blobs["nn"], where) if "nn" in blobs else None
    arrays = None
    if "forest" in blobs:
        try:
            arrays = read_npz(blobs["forest"], forest._ARRAY_NAMES, kinds="iuf")
        except ArrayFileError as err:
            raise BundleError(
                f"{where}: {forest.FOREST_FILE} is not a plain data file ({err}); nnfb refused to load it."
            ) from None
    return Format1Bundle(directory, metadata, weights, arrays)


def _read_weights(data: bytes, where: str) -> dict[str, np.ndarray]:
    import torch  # format 1's nn.pt is a torch file: convert-model is the one command that reads it

    try:
        with warnings.catch_warnings():  # torch warns about odd pickles before refusing them
            warnings.simplefilter("ignore")
            state = torch.load(io.BytesIO(data), weights_only=True, map_location="cpu")
    except (pickle.UnpicklingError, RuntimeError, ValueError, EOFError, OSError, TypeError, AttributeError) as err:
        raise BundleError(
            f"{where}: nn.pt is not a plain data file (corrupt, or it holds Python objects); nnfb refused to load it "
            f"({type(err).__name__})."
        ) from None
    if not isinstance(state, dict) or set(state) != set(_STATE_KEYS):
        raise BundleError(f"{where}: nn.pt does not hold the network's four weight tensors; {FIX}.")
    out = {}
    for key, name in _STATE_KEYS.items():
        tensor = state[key]
        if not isinstance(tensor, torch.Tensor) or not tensor.dtype.is_floating_point:
            raise BundleError(f"{where}: nn.pt's {key} is not a tensor of numbers; {FIX}.")
        out[name] = tensor.detach().cpu().numpy().astype(np.float64)
    return out


def match_training_table(old: Format1Bundle, table: StrokeTable) -> tuple[StrokeTable, dict[str, int] | None]:
    """The strokes the bundle was trained on: ``table`` itself when its bytes hash to the recorded sha256, or the
    seeded subset the dashboard's model cache takes ("name (N of M strokes)"); refused otherwise."""
    from nnfb.model_cache import training_subset

    training = old.metadata.get("training")
    if not isinstance(training, dict) or not isinstance(training.get("data_sha256"), str):
        raise BundleError(f"{old.where}: {METADATA_FILE} records no training data hash, so --data cannot be checked.")
    recorded = training["data_sha256"]
    if table.content_hash == recorded:
        return table, None
    source = str(training.get("source", ""))
    match = re.search(r"\((\d[\d,]*) of (\d[\d,]*) strokes\)$", source)
    seed = training.get("random_state")
    if match and isinstance(seed, int) and not isinstance(seed, bool) and seed >= 0:
        rows, total = (int(g.replace(",", "")) for g in match.groups())
        if total == len(table) and 2 <= rows < total:
            subset = training_subset(table, rows, seed)
            if subset.content_hash == recorded:
                return subset, {"rows": rows, "seed": seed}
    raise InputError(
        f"--data {quote(table.name)} is not the table {old.where} was trained on (its content does not match the "
        f"recorded sha256 {recorded[:12]}…; the bundle was trained on {quote(source)}); give that file."
    )


def convert(old: Format1Bundle, table: StrokeTable) -> ModelBundle:
    """The format-2 bundle of ``old``, with what format 1 lacks computed from ``table`` (see the module)."""
    where, meta = old.where, old.metadata
    check = Checker(where, fix=FIX)
    trained_on, subset = match_training_table(old, table)
    training = meta.get("training")
    if not isinstance(training, dict):
        check.fail("training", "an object", training)
    for key in ("source", "data_sha256", "random_state", "seconds", "model_id"):
        if key not in training:
            check.fail("training", f"an object with {key!r}", None, show=False)
    try:
        schema = Schema.from_dict(meta.get("schema"), source=f"{where}: {METADATA_FILE}'s schema", stored=True)
    except InputError as err:
        raise BundleError(f"{err} ({FIX})") from None
    if schema.names != trained_on.feature_names:
        raise BundleError(
            f"{where}: its features {names_text(schema.names)} are not the columns of --data {quote(table.name)} "
            f"{names_text(trained_on.feature_names)}; give the table it was trained on."
        )
    scaler = RangeScaler.fit(trained_on.X, trained_on.feature_names)
    recorded = check.obj(meta.get("scaler"), "scaler", ("feature_names", "minimum", "maximum"))
    m = len(schema)
    if recorded["feature_names"] != list(schema.names) or not (
        np.array_equal(check.numbers(recorded["minimum"], "scaler.minimum", m), scaler.minimum)
        and np.array_equal(check.numbers(recorded["maximum"], "scaler.maximum", m), scaler.maximum)
    ):
        raise BundleError(
            f"{where}: {METADATA_FILE}'s scaler is not the training table's range (it was edited, or the table "
            f"differs); {FIX}."
        )
    X_scaled = scaler.transform(trained_on.X)
    y = trained_on.labels
    assert y is not None  # read with require_labels: a training table
    models: dict[str, Any] = {}
    conversion: dict[str, Any] = {
        "from_format": 1,
        "from_nnfb_version": str(meta.get("nnfb_version"))[:64],
        "validation_split": "none",
        "calibration": "none",
        "recorded_temperature": None,
    }
    if old.weights is not None:
        models["nn"] = _convert_network(old, check, X_scaled, y, participant_groups(trained_on), conversion)
    if old.forest_arrays is not None:
        entry = meta["models"]["forest"]
        params = checked_params(forest.RandomForestModel, entry.get("params"), "models.forest.params", check)
        try:
            models["forest"] = forest.RandomForestModel.from_state(params, old.forest_arrays, m)
        except (ValueError, RuntimeError, IndexError) as err:
            raise BundleError(f"{where}: {forest.FOREST_FILE} is corrupt ({err}); {FIX}.") from None
    valid_from_data = training.get("valid_from_data")
    if not (
        isinstance(valid_from_data, list)
        and len(valid_from_data) == m
        and all(isinstance(p, list) and len(p) == 2 and all(isinstance(b, bool) for b in p) for p in valid_from_data)
    ):
        valid_from_data = valid_bounds_from_data(
            (table.schema or Schema.infer(table.feature_names)).restricted_to(table.feature_names)
        )
    new_training: dict[str, Any] = {
        "source": check.text(training["source"], "training.source", 1000),
        "data_sha256": training["data_sha256"],
        **table_record(trained_on),
        "random_state": check.integer(training["random_state"], "training.random_state", 0, 2**63 - 1),
        "subset": subset,
        "seconds": check.number(training["seconds"], "training.seconds", 0.0, 1e8),
        "model_id": check.text(training["model_id"], "training.model_id", 12, re.compile(r"[0-9a-f]{12}")),
        "valid_from_data": valid_from_data,
    }
    if "nn" in models:
        new_training.update(network_records(models["nn"]))
    new_training["conversion"] = conversion
    integers = integer_features(trained_on)
    if integers:  # as train_bundle records them: the whole-number metrics of the training table
        new_training["integer_features"] = integers
    notes = meta.get("warnings", [])
    notes = tuple(str(n) for n in notes) if isinstance(notes, list) else ()
    return bundle_of(trained_on, schema, scaler, models, new_training, notes)


def _convert_network(
    old: Format1Bundle,
    check: Checker,
    X_scaled: np.ndarray,
    y: np.ndarray,
    groups: np.ndarray | None,
    conversion: dict[str, Any],
) -> TrainedNetwork:
    entry = check.obj(
        old.metadata["models"]["nn"], "models.nn", ("params", "sha256"), ("n_epochs", "temperature", "validation")
    )
    params = checked_params(NetworkParams, entry["params"], "models.nn.params", check)
    n_epochs = entry.get("n_epochs")
    if n_epochs is not None:
        check.integer(n_epochs, "models.nn.n_epochs", 1, params["max_epochs"])
    assert old.weights is not None
    try:
        w = old.weights
        untempered = TrainedNetwork(w["W1"], w["b1"], w["W2"], w["b2"], params=params, n_epochs=n_epochs)
    except InputError as err:
        raise BundleError(f"{old.where}: nn.pt is corrupt ({err}); {FIX}.") from None
    if untempered.hidden_size != params["hidden_size"] or untempered.n_features_in_ != X_scaled.shape[1]:
        raise BundleError(f"{old.where}: nn.pt's weights do not fit the recorded network; {FIX}.")
    # The split the network was trained with: drawn first from a generator seeded with its random_state, by the
    # rule of its vintage (bundles that record a temperature come from the participant-held-out trainer).
    rng = np.random.default_rng(params["random_state"])
    recorded_T = entry.get("temperature")
    if recorded_T is not None:
        val, _, held = validation_split(y, groups, params["validation_fraction"], rng)
        conversion["recorded_temperature"] = check.number(
            recorded_T, "models.nn.temperature", 0.0, 1000.0, lo_open=True
        )
    else:
        order = rng.permutation(len(y))
        n_val = int(round(len(y) * params["validation_fraction"])) if len(y) >= 50 else 0
        val, held = order[:n_val], []
    conversion["validation_split"] = "participants" if held else ("strokes" if len(val) else "none")
    # Training computed the held-out margins on float32 strokes: so does this, to reproduce its numbers exactly.
    summary = held_out_summary(untempered.decision_margin(X_scaled.astype(np.float32)[val]), y[val], held)
    if not len(val):
        conversion["calibration"] = "none"
    elif recorded_T is not None and summary["temperature"] == recorded_T:
        conversion["calibration"] = "reproduced"
    else:
        conversion["calibration"] = "re-estimated"
    return TrainedNetwork(
        **old.weights, temperature=summary["temperature"], params=params, n_epochs=n_epochs, validation=summary
    )


__all__ = ["Format1Bundle", "convert", "match_training_table", "read_format1"]
