"""A trained model bundle: schema, scaling, the network (and the forest), saved as plain data and signed.

Layout of a bundle directory (bundle format 2, as agreed for issues 13–16)::

    manifest.json   sha256 of every other file, signed (HMAC-SHA256) with this installation's key (nnfb.integrity)
    metadata.json   format, nnfb version, schema, scaler, per-kind records, training summary, expert quantiles, advice
    nn.npz          the network: float64 arrays W1 (H, m), b1 (H,), W2 (2, H), b2 (2,)
    forest.npz      the random forest's node arrays, if trained

Loading (:meth:`ModelBundle.load`) refuses symbolic links and anything but plain files, then checks the manifest's
signature, refuses missing or extra files, checks every file's hash, and then every metadata value for consistency
(:mod:`nnfb.bundle.checks`). Nothing is unpickled and torch is never imported: the network is numpy
(:class:`~nnfb.models.network.TrainedNetwork`). A bundle signed by another installation is refused until the user
vouches for it (``python -m nnfb trust-model DIR``); one of format 1 names ``python -m nnfb convert-model``.
:meth:`ModelBundle.files` and :meth:`ModelBundle.from_files` carry a bundle as ``{name: bytes}`` for the session
library, which keeps the hashes itself and so is the trust root for bundles it stores.
"""

from __future__ import annotations

import hashlib
import json
import time
import uuid
from collections.abc import Iterator, Mapping
from dataclasses import dataclass, field
from functools import cached_property
from pathlib import Path
from typing import Any, Protocol

import numpy as np

from nnfb.bundle.checks import FORMAT_TAG, MANIFEST_FILE, METADATA_FILE, check_metadata, parse_json, parse_manifest
from nnfb.bundle.checks import Checker as _Checker
from nnfb.bundle.kinds import MODEL_KINDS, NN_FILE, Deferred, ModelKind
from nnfb.bundle.storage import (
    check_destination,
    check_folder,
    list_plain_files,
    read_plain_file,
    refuse_unsigned,
    refuse_unsigned_metadata,
    write_folder,
)
from nnfb.bundle.storage import where_label as _where
from nnfb.constraints import Constraints, FeedbackSettings, resolve_constraints
from nnfb.data import EXPERT, StrokeTable, check_training_table
from nnfb.errors import BundleError, InputError
from nnfb.integrity import build_manifest, installation_key, sha256_hex, signature_status
from nnfb.models.network import MAX_SEED
from nnfb.ranges import DEFAULT_EXPERT_QUANTILE, DEFAULT_POLICY, QUANTILE_LEVELS, expert_quantile_table
from nnfb.scaling import RangeScaler
from nnfb.schema import Schema
from nnfb.text import quote
from nnfb.version import BUNDLE_FORMAT_VERSION, __version__

TRUST_COMMAND = "python -m nnfb trust-model"


class ExpertModel(Protocol):
    """Anything that rates scaled strokes: H(x), the expert probability, shape (n,)."""

    def expert_probability(self, X: np.ndarray) -> np.ndarray: ...


class ModelSet(Mapping[str, Any]):
    """A bundle's models by kind, as a read-only mapping; a model loaded from a file whose every value was checked
    may be built on first use (the forest's search structures: see :class:`~nnfb.bundle.kinds.Deferred`)."""

    def __init__(self, models: Mapping[str, Any]) -> None:
        self._models = dict(models)

    def __getitem__(self, kind: str) -> Any:
        model = self._models[kind]
        if isinstance(model, Deferred):
            model = self._models[kind] = model.build()
        return model

    def __iter__(self) -> Iterator[str]:
        return iter(self._models)

    def __len__(self) -> int:
        return len(self._models)

    def __repr__(self) -> str:
        return f"ModelSet({list(self._models)})"


def _default_advice() -> dict[str, Any]:
    return {"policy": DEFAULT_POLICY, "quantile": DEFAULT_EXPERT_QUANTILE}


@dataclass(eq=False)
class ModelBundle:
    """Everything needed to rate strokes and generate feedback, for one training table.

    ``expert_quantiles`` is the experts' quantile table of the training strokes ((101, m), original units: advice
    ranges and the typicality of a target are read off it); ``advice`` the default advice policy recorded at
    training.
    """

    schema: Schema
    scaler: RangeScaler
    models: Mapping[str, Any]
    training: dict[str, Any] = field(default_factory=dict)
    warnings: tuple[str, ...] = ()
    version: str = __version__
    expert_quantiles: np.ndarray | None = None
    advice: dict[str, Any] = field(default_factory=_default_advice)

    @property
    def feature_names(self) -> tuple[str, ...]:
        return self.schema.names

    @property
    def model_id(self) -> str:
        """Short stable id of this trained bundle (data hash + hyper-parameters), shown in reports."""
        return str(self.training.get("model_id", "unsaved"))

    @cached_property
    def cache_key(self) -> str:
        """The one key caches use for this bundle object: its model id plus a token unique to this instance.

        Two bundles trained from the same data share a ``model_id`` but are different objects (one may be loaded
        from disk, the other retrained), so a cache must not hand one's results to the other.
        """
        return f"{self.model_id}:{uuid.uuid4().hex[:12]}"

    def model(self, kind: str) -> ExpertModel:
        if kind not in self.models:
            raise InputError(
                f"This model bundle has no {quote(kind)} model (it has {sorted(self.models)}); retrain it "
                f"with that model kind."
            )
        return self.models[kind]

    def scale(self, X: np.ndarray) -> np.ndarray:
        return self.scaler.transform(X)

    @property
    def validation(self) -> dict[str, Any] | None:
        """The network's held-out validation summary (accuracy on participants it never saw), if recorded."""
        return self.training.get("validation")

    def constraints(self, settings: FeedbackSettings, *, advice_range: str | None = None) -> Constraints:
        recorded = self.training.get("valid_from_data")
        valid_from_data = None if recorded is None else np.asarray(recorded, dtype=bool)
        return resolve_constraints(
            self.schema,
            self.scaler,
            settings,
            self.expert_quantiles,
            advice_range=advice_range,
            valid_from_data=valid_from_data,
        )

    def expert_probability(self, X_original: np.ndarray, kind: str = "nn") -> np.ndarray:
        return self.model(kind).expert_probability(self.scale(X_original))

    # -- the bundle as files ----------------------------------------------------------------------------------
    def content_files(self) -> dict[str, bytes]:
        """Every file of the bundle but the manifest: ``metadata.json`` and each model's file (computed once, and
        checked by the same code that loads them, so what is saved is what loads)."""
        cached = self.__dict__.get("_content_files")
        if cached is None:
            cached = self._encode()
            _build(cached, "this model", None)  # a bundle that would not load back is a bug: never write it
            self.__dict__["_content_files"] = cached
        return dict(cached)

    def files(self) -> dict[str, bytes]:
        """The bundle's files as bytes, ``manifest.json`` included (signed with this installation's key, which is
        created if there is none yet): what :meth:`save` writes and what the session library stores."""
        content = self.content_files()
        key = installation_key(create=True)
        assert key is not None
        return {**content, MANIFEST_FILE: build_manifest(content, key)}

    def _encode(self) -> dict[str, bytes]:
        if self.expert_quantiles is None:
            raise BundleError("This model has no expert quantile table, so it cannot be saved; retrain it.")
        files: dict[str, bytes] = {}
        models_meta: dict[str, Any] = {}
        for kind, model in self.models.items():
            entry, data = MODEL_KINDS[kind].encode(model)
            models_meta[kind] = {"file": MODEL_KINDS[kind].filename, **entry}
            files[MODEL_KINDS[kind].filename] = data
        metadata = {
            "format": FORMAT_TAG,
            "format_version": BUNDLE_FORMAT_VERSION,
            "nnfb_version": self.version,
            "schema": self.schema.to_dict(),
            "scaler": self.scaler.to_dict(),
            "models": models_meta,
            "training": self.training,
            "expert_quantiles": {
                "levels": QUANTILE_LEVELS.tolist(),
                "values": np.asarray(self.expert_quantiles, dtype=np.float64).tolist(),
            },
            "advice": self.advice,
            "warnings": list(self.warnings),
        }
        try:
            text = json.dumps(metadata, indent=2, allow_nan=False)
        except ValueError as err:  # NaN or infinity somewhere in the records
            raise BundleError(f"This model cannot be saved: its records hold a non-finite number ({err}).") from err
        return {METADATA_FILE: (text + "\n").encode("utf-8"), **files}

    # -- persistence ------------------------------------------------------------------------------------------
    def save(self, directory: str | Path) -> Path:
        """Write the bundle to ``directory`` atomically (a temporary folder next to it, renamed into place).

        ``directory`` may be new, an empty folder or an old bundle's folder (replaced); anything else is refused
        with a :class:`BundleError` before anything is written (see :func:`check_bundle_destination`).
        """
        directory = check_destination(directory)
        files = self.files()
        try:
            return write_folder(files, directory)
        except OSError as err:
            raise BundleError(
                f"Cannot save the model to {_where(directory)} ({err.strerror or err}); choose another folder."
            ) from err

    @classmethod
    def load(cls, directory: str | Path) -> ModelBundle:
        """The bundle saved in ``directory``: plain files only, signed by this installation, every file matching
        its hash, every value consistent; one-line :class:`BundleError` naming the fix otherwise."""
        directory = Path(directory)
        where = _where(directory)
        check_folder(directory, where)
        names, manifest = read_manifest(directory, where)
        status = signature_status(manifest, installation_key())
        if status == "other_key":
            raise BundleError(
                f"{where} was saved by another nnfb installation (key {manifest['signature']['key_id']}); if you trust "
                f"it, run '{TRUST_COMMAND} {_shell(directory)}' to check it and sign it with this installation's key."
            )
        if status != "valid":
            raise BundleError(
                f"{where}: {MANIFEST_FILE} does not match its signature (the bundle was edited after it was saved, or "
                "forged); restore the original copy or retrain the model."
            )
        files = read_listed_files(directory, names, manifest, where)
        check_listed_files(files, manifest, where)
        return _build(files, where, manifest)

    @classmethod
    def from_files(cls, files: Mapping[str, bytes], *, where: str = "the stored model") -> ModelBundle:
        """The bundle held by ``files`` ({name: bytes}, ``manifest.json`` included, as :meth:`files` returns), whose
        bytes the caller has verified against hashes it keeps itself (the session library).

        The signature is not checked — the caller is the trust root — but the manifest must list exactly these
        files with these hashes, and every value is checked as :meth:`load` checks it.
        """
        files = dict(files)
        if MANIFEST_FILE not in files:
            if METADATA_FILE in files:  # format 1, or a manifest lost: say which, and what to do
                refuse_unsigned_metadata(files[METADATA_FILE], where)
            raise BundleError(f"{where} has no {MANIFEST_FILE}; store the files ModelBundle.files() returns.")
        allowed = [k.filename for k in MODEL_KINDS.values()] + [METADATA_FILE]
        manifest = parse_manifest(files.pop(MANIFEST_FILE), where, allowed)
        check_listed_files(files, manifest, where)
        return _build(files, where, manifest)


@dataclass(frozen=True)
class TrustResult:
    """What :func:`trust_bundle` did: the bundle it checked, the key that had signed it, whether it re-signed."""

    bundle: ModelBundle
    previous_key_id: str
    key_id: str
    signed: bool


def trust_bundle(directory: str | Path) -> TrustResult:
    """Vouch for the bundle in ``directory`` as this installation: check it as :meth:`ModelBundle.load` does except
    for the signature (its files must match its manifest, every value must be consistent), then sign its manifest
    with this installation's key (``manifest.json`` replaced atomically; no other file is touched).

    Refused: a bundle whose files do not match its own manifest, and one this installation signed whose manifest
    was changed since (that is tampering, not another installation). A bundle already signed here is left as is.
    """
    from nnfb.files import write_bytes_atomic
    from nnfb.integrity import key_id

    directory = Path(directory)
    where = _where(directory)
    check_folder(directory, where)
    names, manifest = read_manifest(directory, where)
    previous = str(manifest["signature"]["key_id"])
    status = signature_status(manifest, installation_key())
    if status == "invalid":
        raise BundleError(
            f"{where} was signed by this installation and changed since ({MANIFEST_FILE} does not match its "
            "signature); nnfb will not sign it again. Restore the original copy or retrain the model."
        )
    files = read_listed_files(directory, names, manifest, where)
    check_listed_files(files, manifest, where)
    bundle = _build(files, where, manifest)
    if status == "valid":
        return TrustResult(bundle, previous, previous, signed=False)
    key = installation_key(create=True)
    assert key is not None
    try:
        write_bytes_atomic(directory / MANIFEST_FILE, build_manifest(files, key))
    except OSError as err:
        raise BundleError(f"Cannot sign {where} ({err.strerror or err}); make its folder writable.") from err
    return TrustResult(bundle, previous, key_id(key), signed=True)


def check_bundle_destination(directory: str | Path) -> Path:
    """Refuse, before any work, a destination :meth:`ModelBundle.save` would refuse (a file, ``/dev/null``, a
    link, a folder with other files); returns it as a :class:`~pathlib.Path`."""
    return check_destination(directory)


def read_manifest(directory: Path, where: str) -> tuple[list[str], dict[str, Any]]:
    """The names in a bundle folder (plain files only) and its manifest, checked for shape, not signature."""
    names = list_plain_files(directory, where)
    if MANIFEST_FILE not in names:
        refuse_unsigned(directory, names, where)
    allowed = [k.filename for k in MODEL_KINDS.values()] + [METADATA_FILE]
    return names, parse_manifest(read_plain_file(directory / MANIFEST_FILE, where), where, allowed)


def read_listed_files(directory: Path, names: list[str], manifest: Mapping[str, Any], where: str) -> dict[str, bytes]:
    """The files the manifest lists (none missing, no other file in the folder), each read once."""
    listed = set(manifest["files"])
    extra = sorted(set(names) - listed - {MANIFEST_FILE})
    if extra:
        raise BundleError(
            f"{where} holds {quote(extra[0])}, which is not one of its files ({MANIFEST_FILE} lists "
            f"{sorted(listed)}); remove it, or retrain the model."
        )
    missing = sorted(listed - set(names))
    if missing:
        raise BundleError(
            f"{where}: {missing[0]} is missing ({MANIFEST_FILE} lists it); restore it or retrain the model."
        )
    return {name: read_plain_file(directory / name, where) for name in sorted(listed)}


def check_listed_files(files: Mapping[str, bytes], manifest: Mapping[str, Any], where: str) -> None:
    """Exactly the files the manifest lists, each with the hash it lists."""
    listed = manifest["files"]
    for name in sorted(set(files) | set(listed)):
        if name not in files:
            raise BundleError(
                f"{where}: {name} is missing ({MANIFEST_FILE} lists it); restore it or retrain the model."
            )
        if name not in listed:
            raise BundleError(f"{where} holds {quote(name)}, which {MANIFEST_FILE} does not list; retrain the model.")
        if sha256_hex(files[name]) != listed[name]:
            raise BundleError(
                f"{where}: {name} does not match its hash in {MANIFEST_FILE} (corrupt or modified after it was "
                "saved); restore the original copy or retrain the model."
            )


def _build(files: Mapping[str, bytes], where: str, manifest: Mapping[str, Any] | None) -> ModelBundle:
    """The bundle the (verified) content files describe, after checking every value (shared by every way in)."""
    if METADATA_FILE not in files:
        raise BundleError(f"{where}: {METADATA_FILE} is missing; retrain the model.")
    metadata = parse_json(files[METADATA_FILE], METADATA_FILE, where)
    contents = check_metadata(metadata, where, {name: kind.filename for name, kind in MODEL_KINDS.items()})
    expected = {METADATA_FILE} | {MODEL_KINDS[k].filename for k in contents.models}
    if set(files) != expected:
        odd = sorted(set(files) ^ expected)[0]
        raise BundleError(
            f"{where}: the files ({sorted(files)}) are not those its metadata describes ({sorted(expected)}; "
            f"first difference {quote(odd)}); retrain the model."
        )
    check = _Checker(where)
    m = len(contents.schema)
    models: dict[str, Any] = {}
    for kind, entry in contents.models.items():
        spec = MODEL_KINDS[kind]
        models[kind] = spec.decode(files[spec.filename], entry, m, check)
    if "nn" in models:
        validation = contents.training["validation"]
        if validation["temperature"] != models["nn"].temperature:
            check.fail(
                "training.validation.temperature",
                f"the network's temperature ({models['nn'].temperature!r})",
                validation["temperature"],
            )
        models["nn"] = _with_validation(models["nn"], validation)
    # Weights that are well-formed but overflow on a stroke would only surface later, as garbage feedback.
    probe = np.full((1, m), 0.5)
    for kind, model in models.items():
        if isinstance(model, Deferred):
            continue  # a forest's values were checked finite; its probabilities are averages of them
        with np.errstate(all="ignore"):
            finite = np.isfinite(model.expert_probability(probe)).all()
        if not finite:
            raise BundleError(f"{where}: its {kind} model rates strokes as NaN (corrupt weights); retrain the model.")
    bundle = ModelBundle(
        schema=contents.schema,
        scaler=contents.scaler,
        models=ModelSet(models),
        training=contents.training,
        warnings=contents.warnings,
        version=contents.version,
        expert_quantiles=contents.expert_quantiles,
        advice=contents.advice,
    )
    bundle.__dict__["_content_files"] = dict(files)
    return bundle


def _with_validation(network: Any, validation: Mapping[str, Any]) -> Any:
    from dataclasses import replace

    return replace(network, validation=dict(validation))


def _shell(directory: Path) -> str:
    import shlex

    return shlex.quote(str(directory))


# -- training -----------------------------------------------------------------------------------------------------


def participant_groups(table: StrokeTable) -> np.ndarray | None:
    """The participant id of every stroke (what the network's validation split holds out), or None without ids."""
    participants = table.column_or_none("participant")
    return np.asarray(participants, dtype=object) if any(p is not None for p in participants) else None


def valid_bounds_from_data(schema: Schema) -> list[list[bool]]:
    """Per feature, [lower, upper]: True where the schema leaves the valid bound open and the data fills it."""
    return [[spec.lower is None, spec.upper is None] for spec in schema.features]


def network_records(network: Any) -> dict[str, Any]:
    """The ``training`` blocks of a trained network: its held-out validation summary and its calibration."""
    validation = dict(
        network.validation or {"accuracy": None, "n_strokes": 0, "participants": [], "temperature": network.temperature}
    )
    calibration = {
        "method": "temperature",
        "fitted_on": "validation" if validation["n_strokes"] else "none",
        "temperature": validation["temperature"],
    }
    return {"validation": validation, "calibration": calibration}


def check_seed(random_state: Any) -> int:
    """``random_state`` as a seed every model accepts: a whole number from 0 to 2**63 − 1."""
    if (
        isinstance(random_state, (bool, np.bool_))
        or not isinstance(random_state, (int, np.integer))
        or not (0 <= random_state <= MAX_SEED)
    ):
        raise InputError(f"The random seed must be a whole number from 0 to 2**63 - 1, got {quote(random_state)}.")
    return int(random_state)


def train_bundle(
    table: StrokeTable,
    *,
    schema: Schema | None = None,
    kinds: tuple[str, ...] = ("nn",),
    params: dict[str, dict[str, Any]] | None = None,
    random_state: int = 0,
    subset: Mapping[str, int] | None = None,
) -> ModelBundle:
    """Fit the scaler on ``table`` and train each model kind on the scaled strokes.

    A constant feature cannot be scaled or changed: it is frozen, with a warning in ``bundle.warnings``.
    ``subset`` ({"rows": N, "seed": S}) records that ``table`` is a seeded subset of a larger one.
    """
    random_state = check_seed(random_state)
    check_training_table(table)
    unknown = [k for k in kinds if k not in MODEL_KINDS]
    if unknown:
        raise InputError(f"Unknown model kind {quote(unknown[0])}; available: {sorted(MODEL_KINDS)}.")
    schema = (schema or table.schema or Schema.infer(table.feature_names)).restricted_to(table.feature_names)
    X = table.X
    scaler = RangeScaler.fit(X, table.feature_names)
    # Which valid bounds the schema leaves open and the training data fills (see nnfb.ranges).
    valid_from_data = valid_bounds_from_data(schema)
    schema = schema.with_data_bounds(scaler.minimum, scaler.maximum)
    warnings = list(table.warnings)
    for name in (n for n, constant in zip(table.feature_names, scaler.constant, strict=True) if constant):
        warnings.append(
            f"Feature {quote(name)} has the same value in every training stroke; it cannot be scaled or learned, "
            "so it is frozen."
        )
    if scaler.constant.all():
        raise InputError(f"{quote(table.name)}: every feature is constant; no model can be learned from it.")
    X_scaled = scaler.transform(X)
    params = params or {}
    models = {}
    started = time.perf_counter()
    groups = participant_groups(table)
    for kind in kinds:
        models[kind] = MODEL_KINDS[kind].train(
            X_scaled, table.labels, dict(params.get(kind, {})), random_state, groups=groups
        )
    # The effective hyper-parameters (defaults included), so that a library release with other defaults never
    # shares a model id with this one.
    effective = {kind: _params_of(model) for kind, model in models.items()}
    identity = json.dumps(
        {"data": table.content_hash, "params": params, "effective": effective, "kinds": kinds, "seed": random_state},
        sort_keys=True, default=str,
    )
    training: dict[str, Any] = {
        "source": table.name,
        "data_sha256": table.content_hash,
        "data_fingerprint": table.fingerprint,
        "n_strokes": len(table),
        "n_expert": int(np.count_nonzero(table.labels == EXPERT)),
        "n_novice": int(np.count_nonzero(table.labels != EXPERT)),
        "participants": sorted({str(p) for p in table.column_or_none("participant") if p is not None}),
        "random_state": random_state,
        "subset": None if subset is None else {"rows": int(subset["rows"]), "seed": int(subset["seed"])},
        "seconds": round(time.perf_counter() - started, 3),
        "model_id": hashlib.sha256(identity.encode()).hexdigest()[:12],
        "valid_from_data": valid_from_data,
    }
    if "nn" in models:
        training.update(network_records(models["nn"]))
    return ModelBundle(
        schema,
        scaler,
        models,
        training,
        tuple(warnings),
        expert_quantiles=expert_quantile_table(X[table.labels == EXPERT]),
        advice=_default_advice(),
    )


__all__ = [
    "FORMAT_TAG",
    "MANIFEST_FILE",
    "METADATA_FILE",
    "MODEL_KINDS",
    "NN_FILE",
    "ExpertModel",
    "ModelBundle",
    "ModelKind",
    "TrustResult",
    "check_bundle_destination",
    "check_seed",
    "train_bundle",
    "trust_bundle",
]


def _params_of(model: Any) -> dict[str, Any]:
    get = getattr(model, "get_params", None)
    return dict(get()) if callable(get) else {}
