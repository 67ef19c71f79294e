"""The :class:`ModelBundle`: a trained model's schema, scaling and models, with its files — encoded for saving,
and checked and decoded when loaded (:meth:`ModelBundle.load` from a signed folder, :meth:`ModelBundle.from_files`
from the session library). Every way in ends in :func:`build_bundle`, which checks every value before a bundle exists.
"""

from __future__ import annotations

import json
import uuid
from collections.abc import Iterator, Mapping
from dataclasses import dataclass, field
from functools import cached_property
from pathlib import Path
from typing import Any, Protocol

import numpy as np

from nnfb.bundle.checks import check_metadata, parse_manifest
from nnfb.bundle.kinds import MODEL_KINDS, Deferred
from nnfb.bundle.storage import (
    check_destination,
    check_folder,
    check_listed_files,
    read_listed_files,
    read_manifest,
    refuse_unsigned_metadata,
    write_folder,
)
from nnfb.bundle.storage import where_label as _where
from nnfb.bundle.strict import FORMAT_TAG, MANIFEST_FILE, METADATA_FILE, parse_json
from nnfb.bundle.strict import Checker as _Checker
from nnfb.constraints import Constraints, FeedbackSettings, resolve_constraints
from nnfb.errors import BundleError, InputError
from nnfb.integrity import build_manifest, installation_key, signature_status
from nnfb.ranges import DEFAULT_EXPERT_QUANTILE, DEFAULT_POLICY, QUANTILE_LEVELS
from nnfb.scaling import RangeScaler
from nnfb.schema import Schema
from nnfb.shift import StrokeDistribution
from nnfb.text import names_text, quote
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

    def __contains__(self, kind: object) -> bool:
        return kind in self._models  # without building a deferred model (Mapping's own test would build it)

    def __iter__(self) -> Iterator[str]:
        return iter(self._models)

    def __len__(self) -> int:
        return len(self._models)

    def __repr__(self) -> str:
        return f"ModelSet({list(self._models)})"


def default_advice() -> dict[str, Any]:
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
    advice: dict[str, Any] = field(default_factory=default_advice)
    stroke_distribution: StrokeDistribution | None = None

    @property
    def feature_names(self) -> tuple[str, ...]:
        return self.schema.names

    @property
    def model_id(self) -> str:
        """Short stable id of this trained bundle (data hash + schema + hyper-parameters), shown in reports."""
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
                f"This model bundle has no {quote(kind)} model (it has {names_text(sorted(self.models))}); retrain it "
                f"with that model kind."
            )
        return self.models[kind]

    def scale(self, X: np.ndarray) -> np.ndarray:
        return self.scaler.transform(X)

    @property
    def validation(self) -> dict[str, Any] | None:
        """The network's held-out validation summary (accuracy on participants it never saw), if recorded."""
        return self.training.get("validation")

    @property
    def integer_features(self) -> frozenset[str]:
        """Features every training stroke records as a whole number (a count, a zoom step): advice sets them to
        whole numbers and sentences write them without decimals. Bundles saved before this was recorded have none."""
        return frozenset(self.training.get("integer_features", ())) & set(self.feature_names)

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
            whole=np.isin(self.feature_names, sorted(self.integer_features)),
            plausibility=self.advice.get("plausibility"),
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
            build_bundle(cached, "this model", None)  # a bundle that would not load back is a bug: never write it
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
        if self.stroke_distribution is not None:
            metadata["stroke_distribution"] = self.stroke_distribution.to_dict()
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
        return build_bundle(files, where, manifest)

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
        return build_bundle(files, where, manifest)


def check_bundle_destination(directory: str | Path) -> Path:
    """Refuse, before any work, a destination :meth:`ModelBundle.save` would refuse (a file, ``/dev/null``, a
    link, a folder with other files); returns it as a :class:`~pathlib.Path`."""
    return check_destination(directory)


def build_bundle(files: Mapping[str, bytes], where: str, manifest: Mapping[str, Any] | None) -> ModelBundle:
    """The bundle the (verified) content files describe, after checking every value (shared by every way in)."""
    if METADATA_FILE not in files:
        raise BundleError(f"{where}: {METADATA_FILE} is missing; retrain the model.")
    metadata = parse_json(files[METADATA_FILE], METADATA_FILE, where)
    contents = check_metadata(metadata, where, {name: kind.filename for name, kind in MODEL_KINDS.items()})
    expected = {METADATA_FILE} | {MODEL_KINDS[k].filename for k in contents.models}
    if set(files) != expected:
        odd = sorted(set(files) ^ expected)[0]
        raise BundleError(
            f"{where}: the files ({names_text(sorted(files))}) are not those its metadata describes "
            f"({names_text(sorted(expected))}; "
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
        stroke_distribution=contents.stroke_distribution,
    )
    bundle.__dict__["_content_files"] = dict(files)
    return bundle


def _with_validation(network: Any, validation: Mapping[str, Any]) -> Any:
    from dataclasses import replace

    return replace(network, validation=dict(validation))


def _shell(directory: Path) -> str:
    import shlex

    return shlex.quote(str(directory))
