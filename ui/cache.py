"""The dashboard's caches: every ``st.cache_resource`` / ``st.cache_data`` wrapper around the library, in one place.

One key per thing: a bundle is keyed by :attr:`ModelBundle.cache_key`, a table by
:attr:`StrokeTable.fingerprint`, the model trained on a table as the disk cache keys it
(:func:`nnfb.model_cache.bundle_key`: strokes, schema, options, code); settings and method options by their canonical JSON. Arguments whose names start
with ``_`` are not hashed (Streamlit's rule): each one is named by a key argument beside it.
Fitted models and tables are ``cache_resource`` (shared, never mutated); results are ``cache_data``.
"""

from __future__ import annotations

import hashlib
import json
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
import pandas as pd
import streamlit as st

from nnfb import (
    NOVICE_THRESHOLD,
    FeedbackRun,
    FeedbackSettings,
    ModelBundle,
    Report,
    Schema,
    StrokeTable,
    advice_curve,
    generate_feedback,
    lambda_sweep,
    load_or_train,
    load_strokes,
    model_cache_dir,
    render_report,
)
from nnfb.model_cache import bundle_key
from ui.config import MODEL_LABELS, SAMPLE_DIR, model_kinds

if TYPE_CHECKING:
    import plotly.graph_objects as go

    from ui.context import AppContext, ReviewContext

Band = tuple[Sequence[float], Sequence[float]]  # a chart's shaded band: (lower, upper) per feature, original units


def settings_key(settings: FeedbackSettings) -> str:
    return json.dumps(settings.to_dict(), sort_keys=True)


def params_key(params: Any) -> str:
    return json.dumps(params, sort_keys=True, default=str)


# -- data and models ----------------------------------------------------------------------------------------------


@st.cache_resource(show_spinner=False, max_entries=8)
def sample_table(filename: str) -> StrokeTable:
    """A labelled sample table of ``sample_data/`` with its schema (loaded once per server, shared, never mutated)."""
    return load_strokes(SAMPLE_DIR / filename, require_labels=True)


@st.cache_resource(show_spinner=False, max_entries=32)
def _table_for_model(digest: str, name: str, model_key: str, _raw: bytes, _bundle: ModelBundle) -> StrokeTable:
    return load_strokes(_raw, name=name, features=list(_bundle.feature_names), schema=_bundle.schema)


def sample_session(path: Path, bundle: ModelBundle) -> StrokeTable:
    """The session file at ``path`` validated against the model's features and schema (cached by content);
    raises :class:`InputError`."""
    raw = path.read_bytes()
    return _table_for_model(hashlib.sha256(raw).hexdigest(), path.name, bundle.cache_key, raw, bundle)


@st.cache_resource(show_spinner=False, max_entries=4)
def _trained(
    key: str, folder: str | None, _table: StrokeTable, _limit: int | None, _seed: int, _kinds: tuple[str, ...]
) -> ModelBundle:
    return load_or_train(
        _table, None if folder is None else Path(folder), limit=_limit, random_state=_seed, kinds=_kinds
    )


def trained_bundle(training: StrokeTable, limit: int | None, seed: int, persist: bool) -> ModelBundle:
    """The models trained on ``training`` (a seeded ``limit`` subset of it), shared by every session of the server.

    With ``persist`` the bundle is also kept on disk (:func:`nnfb.model_cache_dir`) and loaded at the next start:
    only for the sample data; an uploaded training table (trainee data) never leaves memory.
    """
    kinds = model_kinds()
    folder = model_cache_dir() if persist else None
    n = len(training) if limit is None else min(limit, len(training))
    names = " and the ".join(MODEL_LABELS.get(k, k) for k in kinds)
    # Keyed as the disk cache names the bundle's folder: the strokes, the schema (the same strokes under another
    # schema file — other units, a metric marked not changeable — make another model), the options and the code.
    key = bundle_key(training, limit, seed, kinds)
    with st.spinner(f"Training the {names} on {n:,} strokes (only when the training data changes)…", show_time=True):
        return _trained(key, None if folder is None else str(folder), training, limit, seed, kinds)


# -- results ------------------------------------------------------------------------------------------------------


@st.cache_data(show_spinner=False, max_entries=512)
def _feedback_one(
    model_key: str,
    session_key: str,
    method: str,
    rows: tuple[int, ...] | None,
    settings_json: str,
    params_json: str,
    seed: int,
    _bundle: ModelBundle,
    _session: StrokeTable,
    _settings: FeedbackSettings,
    _params: dict[str, Any],
) -> FeedbackRun:
    return generate_feedback(
        _bundle,
        _session,
        methods=[method],
        settings=_settings,
        method_params={method: _params},
        rows=None if rows is None else list(rows),
        random_state=seed,
    )


def feedback_for(ctx: ReviewContext, methods: str | Sequence[str], rows: Sequence[int] | None = None) -> FeedbackRun:
    """Verified feedback of ``methods`` for the session's ``rows`` (all rows if ``None``), cached per method.

    Each method's results are cached on (model, session, rows, settings, that method's options, seed), so
    changing λ recomputes NNFB only. The merged run lists the methods in the order given.
    """
    names = [methods] if isinstance(methods, str) else list(methods)
    row_key = None if rows is None else tuple(int(r) for r in rows)
    runs = []
    for name in names:
        params = dict(ctx.method_params.get(name, {}))
        runs.append(
            _feedback_one(
                ctx.bundle.cache_key,
                ctx.session_key,
                name,
                row_key,
                settings_key(ctx.settings),
                params_key(params),
                ctx.seed,
                ctx.bundle,
                ctx.session,
                ctx.settings,
                params,
            )
        )
    results = tuple(r for run in runs for r in run.results)
    record = dict(runs[0].settings) if runs else {}
    record["methods"] = names
    record["method_params"] = {k: v for run in runs for k, v in run.settings.get("method_params", {}).items()}
    warnings = tuple(dict.fromkeys(w for run in runs for w in run.warnings))
    return FeedbackRun(results, record, warnings)


@st.cache_data(show_spinner=False, max_entries=64)
def _probabilities(
    model_key: str, session_key: str, kind: str, _bundle: ModelBundle, _session: StrokeTable
) -> np.ndarray:
    return _bundle.expert_probability(_session.X, kind)


def session_probabilities(ctx: ReviewContext, kind: str = "nn") -> np.ndarray:
    """H(x) of every stroke of the session by model ``kind`` (cached)."""
    return _probabilities(ctx.bundle.cache_key, ctx.session_key, kind, ctx.bundle, ctx.session)


def novice_rows(ctx: ReviewContext) -> np.ndarray:
    """Rows of the session the network rates novice (expert probability below the threshold), in session order."""
    return np.flatnonzero(session_probabilities(ctx) < NOVICE_THRESHOLD)


@st.cache_data(show_spinner=False, max_entries=32)
def _sweep(
    model_key: str,
    session_key: str,
    rows: tuple[int, ...],
    settings_json: str,
    params_json: str,
    _bundle: ModelBundle,
    _X: np.ndarray,
    _settings: FeedbackSettings,
    _params: dict[str, Any],
) -> pd.DataFrame:
    return lambda_sweep(_bundle, _X, _settings, method_params=_params)  # the paper's λ grid (Figure 3)


def lambda_curve_data(ctx: ReviewContext, rows: Sequence[int]) -> pd.DataFrame:
    """The paper's Figure 3 (:func:`nnfb.lambda_sweep`: λ in NNFB's update, over the paper's λ grid) on the
    session's ``rows``, with the context's settings and NNFB's other options (the sidebar's λ is not used: λ is
    what the sweep varies)."""
    params = {k: v for k, v in ctx.method_params.get("nnfb", {}).items() if k != "lam"}
    rows = tuple(int(r) for r in rows)
    return _sweep(
        ctx.bundle.cache_key,
        ctx.session_key,
        rows,
        settings_key(ctx.settings),
        params_key(params),
        ctx.bundle,
        ctx.session.X[list(rows)],
        ctx.settings,
        params,
    )


@st.cache_data(show_spinner=False, max_entries=32)
def _advice_curve(
    model_key: str,
    session_key: str,
    settings_json: str,
    params_json: str,
    _bundle: ModelBundle,
    _session: StrokeTable,
    _settings: FeedbackSettings,
    _params: dict[str, Any],
) -> pd.DataFrame:
    return advice_curve(_bundle, _session, _settings, method_params=_params)


def advice_curve_data(ctx: ReviewContext) -> pd.DataFrame:
    """What λ does to NNFB's advice on the session's novice strokes (:func:`nnfb.advice_curve` over
    :data:`~nnfb.LAMBDA_GRID`), with the context's C, ranges and frozen metrics and NNFB's other options."""
    params = {k: v for k, v in ctx.method_params.get("nnfb", {}).items() if k != "lam"}
    return _advice_curve(
        ctx.bundle.cache_key,
        ctx.session_key,
        settings_key(ctx.settings),
        params_key(params),
        ctx.bundle,
        ctx.session,
        ctx.settings,
        params,
    )


@st.cache_data(show_spinner=False, max_entries=16)
def _rendered(key: str, fmt: str, _report: Report) -> str:
    return render_report(_report, fmt)


def report_files(ctx: AppContext, methods: Sequence[str], report: Report) -> dict[str, str]:
    """The report of ``methods`` on the context's session as ``html``, ``csv`` and ``json`` text, each rendered once
    per report (keyed by everything it depends on)."""
    key = params_key(
        {
            "model": ctx.bundle.cache_key,
            "session": ctx.session_key,
            "methods": list(methods),
            "settings": ctx.settings.to_dict(),
            "params": ctx.method_params,
            "seed": ctx.seed,
            "training": ctx.training.fingerprint,
        }
    )
    return {fmt: _rendered(key, fmt, report) for fmt in ("html", "csv", "json")}


@st.cache_data(show_spinner=False, max_entries=16)
def _ratings(
    db: str, model_key: str, keys: tuple[tuple[int, str], ...], _bundle: ModelBundle, _values: Callable[..., Any]
) -> dict[int, tuple[float, float]]:
    values = _values([sid for sid, _ in keys], _bundle.feature_names)
    out = {}
    for sid, X in values.items():
        p = _bundle.expert_probability(X)
        out[sid] = (float(np.mean(p < NOVICE_THRESHOLD)), float(np.mean(p)) if len(p) else float("nan"))
    return out


def session_ratings(
    db: str, sessions: Sequence[tuple[int, str]], bundle: ModelBundle, values: Callable[..., Any]
) -> dict[int, tuple[float, float]]:
    """Per stored session id: (share of strokes the network rates novice, mean confidence that a stroke is
    expert-like), cached per library file, model and session content (``sessions`` is (id, content hash) pairs;
    ``values(ids, features)`` reads the strokes, :func:`ui.library.model_ratings` passes the library's). Sessions
    without the model's features are left out."""
    return _ratings(db, bundle.cache_key, tuple(sessions), bundle, values)


# -- the session library's models and tables (loaded once per server; ui.library reads them) ----------------------


@st.cache_resource(show_spinner=False, max_entries=8)
def stored_model(db: str, digest: str, _load: Callable[[str], Any]) -> Any:
    """A model stored in the library ``db`` (``_load(digest)`` is :func:`ui.library_models.load_model`), loaded once."""
    return _load(digest)


@st.cache_resource(show_spinner=False, max_entries=4)
def stored_table(db: str, key: str, _load: Callable[[str], StrokeTable]) -> StrokeTable:
    """The training table kept in the library ``db`` under ``key`` (its strokes and its schema,
    :attr:`nnfb.StoredTrainingTable.key`; ``_load`` is :func:`ui.library_models.stored_training_table`)."""
    return _load(key)


@st.cache_resource(show_spinner=False, max_entries=16)
def library_model_for(
    db: str,
    table_key: str,
    limit: int | None,
    seed: int,
    kinds: tuple[str, ...],
    _table: StrokeTable,
    _find: Callable[..., Any],
) -> str | None:
    """The hash of a model the library ``db`` held for this training table (``table_key``: its
    :func:`nnfb.store.table_key`, strokes and schema) and options when first asked, or ``None`` (looked up once per
    server: a model trained afterwards is the in-memory one, :func:`trained_bundle`). ``_find`` is
    :func:`ui.library_models.find_model`."""
    found = _find(_table, limit, seed, kinds)
    return None if found is None else found.hash


@st.cache_resource(show_spinner=False, max_entries=16)
def kept_model(db: str, model_key: str, _store: Callable[[], str | None]) -> str | None:
    """Store a trained model in the library ``db`` once per server (``_store`` does it); its hash, or ``None``."""
    return _store()


@st.cache_resource(show_spinner=False, max_entries=8)
def _profile_background(
    training_key: str,
    band_json: str,
    _training_X: np.ndarray,
    _training_labels: np.ndarray,
    _schema: Schema,
    _band: Band | None,
    _labels: str | Sequence[str],
) -> go.Figure:
    from nnfb.plots.session import profile_background

    return profile_background(_training_X, _training_labels, _schema, band=_band, band_label=_labels)


def profile_background_for(ctx: AppContext, band: Band | None, labels: str | Sequence[str]) -> go.Figure:
    """The Stroke page's profile chart without the stroke (panels, bands, violins), built once per training table
    and band: it does not change with λ or the stroke, and building it was most of a λ step's server time.
    ``nnfb.plots.session.stroke_profile`` copies it; nothing changes it."""
    band_json = json.dumps(
        [None if band is None else [np.asarray(side, dtype=float).tolist() for side in band], labels],
        default=str,
    )
    key = f"{ctx.bundle.cache_key}:{ctx.training.fingerprint}"  # the schema (titles, units) is the model's
    return _profile_background(key, band_json, ctx.training.X, ctx.training_labels, ctx.bundle.schema, band, labels)
