"""Consistency checks of a bundle's records: the manifest's shape and every metadata value.

A signature says who wrote a bundle, not that what they wrote makes sense; a bundle vouched for with
``trust-model`` or stored in the session library was never signed here at all. So every value a bundle records is
checked before it is used: numbers finite and within sane limits, ranges ordered, shapes matching the schema, no
unknown keys. Each failure is one :class:`~nnfb.errors.BundleError` line naming the file and the key.

The strict JSON parser and the :class:`Checker` these checks use live in :mod:`nnfb.bundle.strict` (re-exported
here).
"""

from __future__ import annotations

import math
import re
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from nnfb import shift
from nnfb.bundle.strict import (
    FORMAT_TAG,
    MANIFEST_FILE,
    MAX_STROKES,
    METADATA_FILE,
    RETRAIN,
    Checker,
    parse_json,
)
from nnfb.errors import BundleError, InputError
from nnfb.integrity import ALGORITHM, MANIFEST_TAG, MANIFEST_VERSION, manifest_bytes
from nnfb.ranges import POLICIES, QUANTILE_LEVELS, check_expert_quantile
from nnfb.scaling import RangeScaler
from nnfb.schema import Schema
from nnfb.shift import StrokeDistribution
from nnfb.text import names_text, quote

MAX_FEATURES = 10_000
MAX_PLAUSIBILITY = 1e6  # β as NNFB accepts it: any finite weight; a chosen one lies in nnfb.plausibility's grid
_HEX64 = re.compile(r"[0-9a-f]{64}")
_HEX = re.compile(r"[0-9a-f]+")


# -- the manifest --------------------------------------------------------------------------------------------------


def parse_manifest(data: bytes, where: str, allowed_files: Sequence[str]) -> dict[str, Any]:
    """The manifest in ``data``, checked for shape: format tag and version, file names from ``allowed_files``
    with sha256 hex digests, a signature record. Says how to convert a format-1 bundle."""
    manifest = parse_json(data, MANIFEST_FILE, where)
    check = Checker(where, MANIFEST_FILE)
    if not isinstance(manifest, dict) or manifest.get("format") != MANIFEST_TAG:
        raise BundleError(f"{where} is not an nnfb model bundle ({MANIFEST_FILE} has the wrong format tag); {RETRAIN}.")
    version = manifest.get("format_version")
    if version != MANIFEST_VERSION or isinstance(version, bool):
        raise BundleError(
            f"{where}: {MANIFEST_FILE} is of format version {quote(version)}; this nnfb reads format "
            f"{MANIFEST_VERSION}. Use the nnfb that saved it, or {RETRAIN}."
        )
    check.obj(manifest, "the manifest", ("format", "format_version", "files", "signature"))
    files = check.obj(manifest["files"], "files", (), allowed_files)
    if METADATA_FILE not in files:
        check.fail("files", f"a list including {METADATA_FILE}", None, show=False)
    for name, digest in files.items():
        check.text(digest, f"files[{quote(name)}]", 64, _HEX64)
    sig = check.obj(manifest["signature"], "signature", ("algorithm", "key_id", "value"))
    if sig["algorithm"] != ALGORITHM:
        check.fail("signature.algorithm", quote(ALGORITHM), sig["algorithm"])
    check.text(sig["key_id"], "signature.key_id", 16, re.compile(r"[0-9a-f]{16}"))
    check.text(sig["value"], "signature.value", 64, _HEX64)
    if data != manifest_bytes(manifest):
        raise BundleError(
            f"{where}: {MANIFEST_FILE} is not laid out as nnfb writes it (it was edited by hand); restore the original "
            f"copy, or {RETRAIN}."
        )
    return manifest


# -- metadata ---------------------------------------------------------------------------------------------------

TOP_KEYS = (
    "format",
    "format_version",
    "nnfb_version",
    "schema",
    "scaler",
    "models",
    "training",
    "expert_quantiles",
    "advice",
    "warnings",
)
OPTIONAL_TOP_KEYS = ("stroke_distribution",)
TRAINING_KEYS = (
    "source",
    "data_sha256",
    "data_fingerprint",
    "n_strokes",
    "n_expert",
    "n_novice",
    "participants",
    "random_state",
    "subset",
    "seconds",
    "model_id",
    "valid_from_data",
)
NETWORK_TRAINING_KEYS = ("validation", "calibration")
OPTIONAL_TRAINING_KEYS = ("conversion", "integer_features")
CALIBRATION_SOURCES = ("validation", "none")


@dataclass(frozen=True, eq=False)
class Contents:
    """The checked contents of ``metadata.json`` (the model files are checked by their kinds)."""

    version: str
    schema: Schema
    scaler: RangeScaler
    models: dict[str, dict[str, Any]]
    training: dict[str, Any]
    expert_quantiles: np.ndarray
    advice: dict[str, Any]
    warnings: tuple[str, ...]
    stroke_distribution: StrokeDistribution | None = None


def check_metadata(metadata: Any, where: str, kinds: Mapping[str, Any]) -> Contents:
    """Every value of a format-2 ``metadata.json``; ``kinds`` maps model kinds to their file names."""
    from nnfb.version import BUNDLE_FORMAT_VERSION

    check = Checker(where)
    if not isinstance(metadata, dict) or metadata.get("format") != FORMAT_TAG:
        raise BundleError(f"{where} is not an nnfb model bundle ({METADATA_FILE} has the wrong format tag); {RETRAIN}.")
    said = metadata.get("format_version")
    if said != BUNDLE_FORMAT_VERSION or isinstance(said, bool):
        # "2" or true is an edit, not another format: say what is written there.
        kind = {bool: "as true/false", str: f"as text ({quote(said)})"}.get(type(said))
        told = (
            f"writes its bundle format {kind}; it must be the number"
            if kind
            else f"says bundle format {quote(said)}, but its manifest is of format"
        )
        raise BundleError(f"{where}: {METADATA_FILE} {told} {BUNDLE_FORMAT_VERSION}; {RETRAIN}.")
    check.obj(metadata, "the metadata", TOP_KEYS, OPTIONAL_TOP_KEYS)
    version = check.text(metadata["nnfb_version"], "nnfb_version", 64)
    schema = _check_schema(metadata["schema"], check)
    m = len(schema)
    scaler = _check_scaler(metadata["scaler"], schema, check)
    models = check.obj(metadata["models"], "models", (), tuple(kinds))
    if not models:
        raise BundleError(f"{where} holds no trained model; retrain it with 'python -m nnfb train'.")
    for kind, entry in models.items():
        # Each kind checks the rest of its entry when it reads its file (nnfb.bundle.kinds).
        if not isinstance(entry, dict) or entry.get("file") != kinds[kind]:
            check.fail(
                f"models.{kind}.file", quote(kinds[kind]), entry.get("file") if isinstance(entry, dict) else entry
            )
    training = _check_training(metadata["training"], m, "nn" in models, check)
    quantiles = _check_quantiles(metadata["expert_quantiles"], scaler, check)
    advice = check.obj(
        metadata["advice"],
        "advice",
        ("policy", "quantile"),
        ("plausibility", "plausibility_trials", "plausibility_chosen_by"),
    )
    if advice["policy"] not in POLICIES:
        check.fail("advice.policy", f"one of {names_text(POLICIES, last='or')}", advice["policy"])
    try:
        check_expert_quantile(check.number(advice["quantile"], "advice.quantile"))
    except InputError:
        check.fail("advice.quantile", "in [0, 0.5)", advice["quantile"])
    if "plausibility" in advice:  # chosen at training since nnfb.plausibility; older bundles use the default
        check.number(advice["plausibility"], "advice.plausibility", 0.0, MAX_PLAUSIBILITY)
    if "plausibility_trials" in advice:
        _check_plausibility_trials(advice["plausibility_trials"], check)
    if "plausibility_chosen_by" in advice and advice["plausibility_chosen_by"] != "user":  # fixed at training
        check.fail("advice.plausibility_chosen_by", quote("user"), advice["plausibility_chosen_by"])
    notes = tuple(check.texts(metadata["warnings"], "warnings", max_len=10_000))
    distribution = None
    if "stroke_distribution" in metadata:
        distribution = _check_distribution(metadata["stroke_distribution"], m, check)
    return Contents(version, schema, scaler, dict(models), dict(training), quantiles, dict(advice), notes, distribution)


def _check_plausibility_trials(raw: Any, check: Checker) -> None:
    """``advice.plausibility_trials``: how many strokes β was chosen on, and [β, share on an edge] per β tried."""
    key = "advice.plausibility_trials"
    trials = check.obj(raw, key, ("strokes", "on_edge"))
    check.integer(trials["strokes"], f"{key}.strokes", 1, MAX_STROKES)
    rows = check.array(trials["on_edge"], f"{key}.on_edge", max_len=100)
    for i, row in enumerate(rows):
        numbers = isinstance(row, list) and len(row) == 2
        numbers = numbers and all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in row)
        if not (numbers and 0 <= row[0] <= MAX_PLAUSIBILITY and 0 <= row[1] <= 1):  # NaN fails every comparison
            check.fail(f"{key}.on_edge[{i}]", "[β ≥ 0, a share in [0, 1]]", row)


def _check_distribution(raw: Any, m: int, check: Checker) -> StrokeDistribution:
    """``stroke_distribution`` (:mod:`nnfb.shift`): finite arrays of the right shapes, quantiles non-decreasing,
    covariances symmetric and positive semi-definite, a positive threshold, a calibration record."""
    key = "stroke_distribution"
    d = check.obj(raw, key, ("method", "quantiles", "mean", "between", "within", "threshold", "calibration"))
    if d["method"] != shift.METHOD:
        check.fail(f"{key}.method", quote(shift.METHOD), d["method"])
    if m > shift.MAX_FEATURES:
        check.fail(key, f"absent for more than {shift.MAX_FEATURES} features", None, show=False)
    rows = check.array(d["quantiles"], f"{key}.quantiles", max_len=len(shift.LEVELS))
    if len(rows) != len(shift.LEVELS):
        check.fail(f"{key}.quantiles", f"{len(shift.LEVELS)} rows (one per level)", f"{len(rows)} rows")
    quantiles = np.stack([check.numbers(r, f"{key}.quantiles[{i}]", m) for i, r in enumerate(rows)])
    if (np.diff(quantiles, axis=0) < 0).any():
        check.fail(f"{key}.quantiles", "non-decreasing from level 0 to 1", None, show=False)
    mean = check.numbers(d["mean"], f"{key}.mean", 2 * m)
    matrices = []
    for name in ("between", "within"):
        rows = check.array(d[name], f"{key}.{name}", 2 * m)
        matrix = np.stack([check.numbers(r, f"{key}.{name}[{i}]", 2 * m) for i, r in enumerate(rows)])
        scale = max(1.0, float(np.abs(matrix).max()))
        if np.abs(matrix - matrix.T).max() > 1e-9 * scale:
            check.fail(f"{key}.{name}", "a symmetric matrix", None, show=False)
        if np.linalg.eigvalsh(matrix).min() < -1e-9 * scale:
            check.fail(f"{key}.{name}", "a covariance (positive semi-definite)", None, show=False)
        matrices.append(matrix)
    threshold = check.number(d["threshold"], f"{key}.threshold", 0.0, 1e12, lo_open=True)
    c = check.obj(
        d["calibration"],
        f"{key}.calibration",
        ("split", "participants", "sessions", "quantile", "median", "floor", "min_strokes", "session_strokes"),
    )
    if c["split"] != "participants":
        check.fail(f"{key}.calibration.split", "'participants'", c["split"])
    check.integer(c["participants"], f"{key}.calibration.participants", shift.MIN_PARTICIPANTS, MAX_STROKES)
    check.integer(c["sessions"], f"{key}.calibration.sessions", c["participants"], MAX_STROKES)
    check.number(c["quantile"], f"{key}.calibration.quantile", 0.0, 1.0)
    check.number(c["median"], f"{key}.calibration.median", 0.0)
    if check.number(c["floor"], f"{key}.calibration.floor", 0.0) > threshold:
        check.fail(f"{key}.threshold", f"at least calibration.floor ({c['floor']!r})", threshold)
    check.integer(c["min_strokes"], f"{key}.calibration.min_strokes", 1, MAX_STROKES)
    check.integer(c["session_strokes"], f"{key}.calibration.session_strokes", c["min_strokes"], MAX_STROKES)
    return shift.StrokeDistribution(quantiles, mean, matrices[0], matrices[1], threshold, dict(c))


def _check_schema(raw: Any, check: Checker) -> Schema:
    check.obj(raw, "schema", ("version", "features"))
    features = raw["features"]
    if not isinstance(features, dict):
        check.fail("schema.features", "an object", features)
    if not 1 <= len(features) <= MAX_FEATURES:
        check.fail("schema.features", f"1 to {MAX_FEATURES:,} features", f"{len(features)} features")
    try:
        schema = Schema.from_dict(raw, source=f"{check.where}: {METADATA_FILE}'s schema", stored=True)
    except BundleError:
        raise
    except InputError as err:
        raise BundleError(f"{err} ({RETRAIN})") from None
    for spec in schema.features:
        check.text(spec.name, "a schema feature name", 1000)
        for side, value in (("lower", spec.lower), ("upper", spec.upper)):
            if value is None or not math.isfinite(value):
                check.fail(f"schema.features[{quote(spec.name)}].{side}", "a finite number (the valid range)", value)
    return schema


def _check_scaler(raw: Any, schema: Schema, check: Checker) -> RangeScaler:
    check.obj(raw, "scaler", ("feature_names", "minimum", "maximum"))
    names = check.texts(raw["feature_names"], "scaler.feature_names", MAX_FEATURES)
    if tuple(names) != schema.names:
        check.fail("scaler.feature_names", "the schema's features in the schema's order", names)
    m = len(schema)
    minimum = check.numbers(raw["minimum"], "scaler.minimum", m)
    maximum = check.numbers(raw["maximum"], "scaler.maximum", m)
    for j, name in enumerate(names):
        if not minimum[j] <= maximum[j]:
            check.fail(f"scaler.minimum[{quote(name)}]", f"at most its maximum {maximum[j]!r}", minimum[j])
        if not math.isfinite(maximum[j] - minimum[j]):
            check.fail(f"scaler range of {quote(name)}", "a span a float can hold", f"{minimum[j]!r}..{maximum[j]!r}")
    if not (minimum < maximum).any():
        check.fail(
            "scaler",
            "a range with minimum < maximum for at least one feature (every one is constant)",
            None,
            show=False,
        )
    return RangeScaler(minimum, maximum, tuple(names))


def _check_training(raw: Any, m: int, has_network: bool, check: Checker) -> dict[str, Any]:
    from nnfb.models.network import MAX_SEED

    required = TRAINING_KEYS + (NETWORK_TRAINING_KEYS if has_network else ())
    t = check.obj(raw, "training", required, OPTIONAL_TRAINING_KEYS)
    check.text(t["source"], "training.source", 1000)
    check.text(t["data_sha256"], "training.data_sha256", 200)
    check.text(t["data_fingerprint"], "training.data_fingerprint", 64, _HEX64)
    n = check.integer(t["n_strokes"], "training.n_strokes", 2, MAX_STROKES)
    n_expert = check.integer(t["n_expert"], "training.n_expert", 1, n)
    n_novice = check.integer(t["n_novice"], "training.n_novice", 1, n)
    if n_expert + n_novice != n:
        check.fail("training.n_expert + n_novice", f"n_strokes ({n})", n_expert + n_novice)
    check.texts(t["participants"], "training.participants", n)
    check.integer(t["random_state"], "training.random_state", 0, MAX_SEED)
    if t["subset"] is not None:
        subset = check.obj(t["subset"], "training.subset", ("rows", "seed"))
        check.integer(subset["rows"], "training.subset.rows", 2, MAX_STROKES)
        check.integer(subset["seed"], "training.subset.seed", 0, MAX_SEED)
        if subset["rows"] != n:
            check.fail("training.subset.rows", f"n_strokes ({n})", subset["rows"])
    check.number(t["seconds"], "training.seconds", 0.0, 1e8)
    check.text(t["model_id"], "training.model_id", 12, re.compile(r"[0-9a-f]{12}"))
    if "integer_features" in t:
        check.texts(t["integer_features"], "training.integer_features", m)
    flags = check.array(t["valid_from_data"], "training.valid_from_data", m)
    for j, pair in enumerate(flags):
        if not (isinstance(pair, list) and len(pair) == 2 and all(isinstance(b, bool) for b in pair)):
            check.fail(f"training.valid_from_data[{j}]", "a pair [true/false, true/false]", pair)
    if has_network:
        v = check.obj(t["validation"], "training.validation", ("accuracy", "n_strokes", "participants", "temperature"))
        n_val = check.integer(v["n_strokes"], "training.validation.n_strokes", 0, n)
        if v["accuracy"] is not None or n_val:
            check.number(v["accuracy"], "training.validation.accuracy", 0.0, 1.0)
        check.texts(v["participants"], "training.validation.participants", n)
        check.number(v["temperature"], "training.validation.temperature", 0.0, 1000.0, lo_open=True)
        c = check.obj(t["calibration"], "training.calibration", ("method", "fitted_on", "temperature"))
        if c["method"] != "temperature":
            check.fail("training.calibration.method", "'temperature'", c["method"])
        if c["fitted_on"] not in CALIBRATION_SOURCES:
            check.fail(
                "training.calibration.fitted_on", f"one of {names_text(CALIBRATION_SOURCES, last='or')}", c["fitted_on"]
            )
        if (c["fitted_on"] == "validation") != (n_val > 0):
            check.fail(
                "training.calibration.fitted_on",
                "'validation' exactly when there is a validation split",
                c["fitted_on"],
            )
        if check.number(c["temperature"], "training.calibration.temperature") != v["temperature"]:
            check.fail("training.calibration.temperature", "the validation's temperature", c["temperature"])
    if "conversion" in t:
        conv = check.obj(
            t["conversion"],
            "training.conversion",
            ("from_format", "from_nnfb_version", "validation_split", "calibration", "recorded_temperature"),
        )
        check.integer(conv["from_format"], "training.conversion.from_format", 1, 1)
        check.text(conv["from_nnfb_version"], "training.conversion.from_nnfb_version", 64)
        if conv["validation_split"] not in ("participants", "strokes", "none"):
            check.fail(
                "training.conversion.validation_split", "'participants', 'strokes' or 'none'", conv["validation_split"]
            )
        if conv["calibration"] not in ("reproduced", "re-estimated", "none"):
            check.fail("training.conversion.calibration", "'reproduced', 're-estimated' or 'none'", conv["calibration"])
        if conv["recorded_temperature"] is not None:
            check.number(conv["recorded_temperature"], "training.conversion.recorded_temperature", 0.0, lo_open=True)
    return t


def _check_quantiles(raw: Any, scaler: RangeScaler, check: Checker) -> np.ndarray:
    q = check.obj(raw, "expert_quantiles", ("levels", "values"))
    levels = check.numbers(q["levels"], "expert_quantiles.levels", len(QUANTILE_LEVELS))
    if not np.array_equal(levels, QUANTILE_LEVELS):
        check.fail("expert_quantiles.levels", "0.00, 0.01, …, 1.00", None, show=False)
    m = len(scaler.feature_names)
    rows = check.array(q["values"], "expert_quantiles.values", max_len=len(QUANTILE_LEVELS))
    if len(rows) != len(QUANTILE_LEVELS):
        check.fail("expert_quantiles.values", f"{len(QUANTILE_LEVELS)} rows (one per level)", f"{len(rows)} rows")
    table = np.stack([check.numbers(row, f"expert_quantiles.values[{i}]", m) for i, row in enumerate(rows)])
    if (np.diff(table, axis=0) < 0).any():
        j = int(np.flatnonzero((np.diff(table, axis=0) < 0).any(axis=0))[0])
        check.fail(
            f"expert_quantiles of {quote(scaler.feature_names[j])}",
            "non-decreasing from level 0 to 1",
            None,
            show=False,
        )
    slack = 1e-9 * np.maximum(scaler.maximum - scaler.minimum, np.abs(scaler.maximum) + 1.0)
    outside = (table < scaler.minimum - slack) | (table > scaler.maximum + slack)
    if outside.any():
        j = int(np.flatnonzero(outside.any(axis=0))[0])
        check.fail(
            f"expert_quantiles of {quote(scaler.feature_names[j])}",
            f"inside the training range [{scaler.minimum[j]!r}, {scaler.maximum[j]!r}]",
            None,
            show=False,
        )
    return table


__all__ = [
    "FORMAT_TAG",
    "MANIFEST_FILE",
    "METADATA_FILE",
    "Checker",
    "Contents",
    "check_metadata",
    "parse_json",
    "parse_manifest",
]
