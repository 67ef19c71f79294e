"""Training a bundle: :func:`train_bundle` fits the scaler on a training table and trains each model kind on the
scaled strokes, and records how (data hash, schema, effective hyper-parameters, seed, validation) under a stable
model id.
"""

from __future__ import annotations

import functools
import hashlib
import json
import time
from collections.abc import Callable, Iterable, Mapping, Sequence
from typing import Any

import numpy as np

from nnfb.bundle.core import ModelBundle, default_advice
from nnfb.bundle.kinds import MODEL_KINDS
from nnfb.data import EXPERT, StrokeTable, check_training_table
from nnfb.errors import InputError
from nnfb.models.network import MAX_SEED
from nnfb.plausibility import choose_plausibility, user_choice
from nnfb.ranges import expert_quantile_table
from nnfb.scaling import RangeScaler
from nnfb.schema import Schema
from nnfb.shift import StrokeDistribution, fit_stroke_distribution
from nnfb.text import names_text, quote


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
    progress: Callable[[str, int, int], None] | None = None,
    plausibility: float | None = None,
) -> ModelBundle:
    """Fit the scaler on ``table`` and train each model kind on the scaled strokes.

    A constant feature cannot be scaled or changed: it is frozen, with a warning in ``bundle.warnings``.
    ``subset`` ({"rows": N, "seed": S}) records that ``table`` is a seeded subset of a larger one.
    ``progress(kind, done, total)`` hears how each kind's training goes (the network: epochs of at most
    ``max_epochs``; the forest: its start and end); it never changes what is trained. ``plausibility`` fixes NNFB's
    β instead of choosing it on ``table`` (:func:`nnfb.plausibility.user_choice`; part of the model id).
    """
    random_state = check_seed(random_state)
    fixed = None if plausibility is None else user_choice(plausibility)  # a bad β fails before any training
    check_training_table(table)
    unknown = [k for k in kinds if k not in MODEL_KINDS]
    if unknown:
        raise InputError(
            f"Unknown model kind {quote(unknown[0])}; available: {names_text(sorted(MODEL_KINDS), last='or')}."
        )
    # Each kind once, in the registry's order: the same kinds named in another order are the same model (same id).
    kinds = tuple(kind for kind in MODEL_KINDS if kind in kinds)
    X = table.X
    scaler = RangeScaler.fit(X, table.feature_names)
    schema, valid_from_data = effective_schema(table, schema, scaler=scaler)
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
        hear = None if progress is None else functools.partial(progress, kind)
        models[kind] = MODEL_KINDS[kind].train(
            X_scaled, table.labels, dict(params.get(kind, {})), random_state, groups=groups, progress=hear
        )
    # The effective hyper-parameters (defaults included), so that a library release with other defaults never
    # shares a model id with this one.
    effective = {kind: _params_of(model) for kind, model in models.items()}
    # The schema is part of the model (units, what may change, advice ranges): the same strokes under another
    # schema are another model, with another id.
    identity = json.dumps(
        {
            "data": table.content_hash,
            "params": params,
            "effective": effective,
            "kinds": kinds,
            "seed": random_state,
            **schema_identity(schema, valid_from_data),
            # Only when fixed: other bundles keep their ids (a chosen β follows from what the id already holds).
            **({} if fixed is None else {"plausibility": fixed["plausibility"]}),
        },
        sort_keys=True,
        default=str,
    )
    training: dict[str, Any] = {
        "source": table.name,
        "data_sha256": table.content_hash,
        **table_record(table),
        "random_state": random_state,
        "subset": None if subset is None else {"rows": int(subset["rows"]), "seed": int(subset["seed"])},
        "seconds": round(time.perf_counter() - started, 3),
        "model_id": hashlib.sha256(identity.encode()).hexdigest()[:12],
        "valid_from_data": valid_from_data,
    }
    integers = integer_features(table)
    if integers:  # written only when there are some, so that other bundles' metadata stays as it was
        training["integer_features"] = integers
    if "nn" in models:
        training.update(network_records(models["nn"]))
    bundle = bundle_of(table, schema, scaler, models, training, warnings)
    # How strongly NNFB keeps its suggestions where experts are, measured on this table (nnfb.plausibility).
    if fixed is not None:
        bundle.advice.update(fixed)
    elif (choice := choose_plausibility(bundle, table, random_state)) is not None:
        bundle.advice.update(choice.to_dict())
    return bundle


def effective_schema(
    table: StrokeTable, schema: Schema | None = None, *, scaler: RangeScaler | None = None
) -> tuple[Schema, list[list[bool]]]:
    """The schema a bundle trained on ``table`` records, and which of its valid bounds come from the data.

    The schema is ``schema``, else the table's, else the one its column names say (:meth:`Schema.infer`),
    restricted to the table's features, with the valid bounds it leaves open filled with the table's minimum and
    maximum (``scaler``: the table's, fitted here when not given); the flags are per feature, [lower, upper]: True
    where the bound was filled from the data (``training.valid_from_data``, :func:`valid_bounds_from_data`).
    """
    declared = (schema or table.schema or Schema.infer(table.feature_names)).restricted_to(table.feature_names)
    scaler = scaler or RangeScaler.fit(table.X, table.feature_names)
    return declared.with_data_bounds(scaler.minimum, scaler.maximum), valid_bounds_from_data(declared)


def schema_identity(schema: Schema, valid_from_data: list[list[bool]]) -> dict[str, Any]:
    """What a bundle's identity holds of its schema (its effective schema and which bounds came from the data),
    normalised: :func:`train_bundle` hashes it into the model id, and a stored model trained on the same strokes
    is the one asked for only when its metadata gives the same (:func:`stored_schema_identity`)."""
    return json.loads(json.dumps({"schema": schema.to_dict(), "valid_from_data": valid_from_data}, sort_keys=True))


def stored_schema_identity(metadata: Mapping[str, Any]) -> dict[str, Any]:
    """:func:`schema_identity` of a saved bundle, read from its ``metadata.json`` (as parsed)."""
    training = metadata.get("training") or {}
    return {"schema": metadata.get("schema"), "valid_from_data": training.get("valid_from_data")}


def bundle_of(
    table: StrokeTable,
    schema: Schema,
    scaler: RangeScaler,
    models: dict[str, Any],
    training: dict[str, Any],
    warnings: Iterable[str],
) -> ModelBundle:
    """The bundle of ``models`` trained on ``table``, with its ``training`` record and ``warnings`` and the parts
    computed from the table (:func:`table_parts`): what training makes, and the conversion of a format-1 bundle."""
    return ModelBundle(schema, scaler, models, training, tuple(warnings), **table_parts(table))


def table_record(table: StrokeTable) -> dict[str, Any]:
    """What a bundle's ``training`` record says of the table it was trained on (after its source and hash)."""
    return {
        "data_fingerprint": table.fingerprint,
        "n_strokes": len(table),
        "n_expert": int(np.count_nonzero(table.labels == EXPERT)),
        "n_novice": int(np.count_nonzero(table.labels != EXPERT)),
        "participants": sorted({str(p) for p in table.column_or_none("participant") if p is not None}),
    }


def integer_features(table: StrokeTable) -> list[str]:
    """The features every stroke of ``table`` records as a whole number, with more than one value (a count such as
    ``n_corrections``, a zoom step): advice on them must be a whole number too."""
    X = table.X
    whole = np.all(X == np.round(X), axis=0) & (X.max(axis=0) > X.min(axis=0))
    return [name for name, flag in zip(table.feature_names, whole.tolist(), strict=True) if flag]


def table_parts(table: StrokeTable) -> dict[str, Any]:
    """The parts of a bundle computed from its training table: the experts' quantile table, the default advice
    policy and the distribution of its sessions (:func:`training_distribution`)."""
    return {
        "expert_quantiles": expert_quantile_table(
            table.X[table.labels == EXPERT], whole=np.isin(table.feature_names, integer_features(table))
        ),
        "advice": default_advice(),
        "stroke_distribution": training_distribution(table),
    }


def training_distribution(table: StrokeTable) -> StrokeDistribution | None:
    """The distribution of ``table``'s sessions that warns about a session from another procedure
    (:func:`nnfb.shift.fit_stroke_distribution`; ``None`` without participant ids)."""
    participants = participant_groups(table)
    sessions = table.column_or_none("session")
    has_sessions = any(s is not None for s in sessions)
    return fit_stroke_distribution(table.X, participants, list(sessions) if has_sessions else None)


def _params_of(model: Any) -> dict[str, Any]:
    get = getattr(model, "get_params", None)
    return dict(get()) if callable(get) else {}


# Above this share of one class, an accuracy says little by itself: naming that class every time scores as much.
IMBALANCED = 0.6


def majority_words(training: StrokeTable, participants: Sequence[str]) -> str:
    """`` Of them, 86% are novice strokes: saying "novice" every time would be right as often.`` — what a held-out
    accuracy is to be compared with when one class has most of the held-out strokes (those of ``participants``
    in the training table; all its strokes when the split named none), else ``""``."""
    if training.labels is None or not len(training):
        return ""
    labels = np.asarray(training.labels)
    ids = training.column_or_none("participant")
    held_out = np.isin(np.asarray(ids, dtype=object), list(participants)) if participants else None
    if held_out is not None and held_out.any():
        labels = labels[held_out]
    expert_share = float(np.mean(labels == EXPERT))
    share, word = (expert_share, "expert") if expert_share >= 0.5 else (1 - expert_share, "novice")
    if share <= IMBALANCED:
        return ""
    whose = "Of them" if held_out is not None and held_out.any() else "Of the training strokes"
    return (
        f' {whose}, {share:.0%} are {word} strokes: saying "{word}" every time would be right {share:.0%} of the time.'
    )
