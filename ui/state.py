"""Reading and changing the shared settings in ``st.session_state`` (keys in :class:`ui.keys.Keys`).

Everything here is safe in a widget callback. The settings are made in the sidebar (:mod:`ui.sidebar`) and on the
Tuning page; :func:`ui.context.build_context` reads them once per run.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping
from typing import TYPE_CHECKING, Any

import numpy as np
import streamlit as st

from nnfb import (
    METHODS,
    PAPER_METHODS,
    FeedbackProblem,
    FeedbackSettings,
    InputError,
    ModelBundle,
    StrokeTable,
)
from ui.cache import novice_rows
from ui.config import (
    DEFAULT_EPS,
    DEFAULT_LAMBDA,
    DEFAULT_SESSION,
    DEFAULT_TRAINING,
    OPENED,
    PINNED,
    SESSIONS_DIR,
    TYPICALITY_OWN,
    TYPICALITY_TYPED,
    UPLOAD,
    baseline_choices,
    sample_sessions,
)
from ui.keys import Keys

if TYPE_CHECKING:
    from ui.context import ReviewContext


def _defaults() -> dict[str, Any]:
    return {
        Keys.TRAINING: DEFAULT_TRAINING,
        Keys.SESSION: DEFAULT_SESSION
        if (SESSIONS_DIR / DEFAULT_SESSION).is_file()
        else (sample_sessions() or [UPLOAD])[0],
        Keys.TRAIN_SIZE: "subset",
        Keys.MAX_CHANGES: 1,
        Keys.LAM: DEFAULT_LAMBDA,
        Keys.EXPERT_RANGE: True,
        Keys.EPS: DEFAULT_EPS,
        Keys.TYPICALITY: TYPICALITY_OWN,  # the model's own β
        Keys.METHODS: [m for m in baseline_choices() if m in PAPER_METHODS],
        Keys.SEED: 0,
        Keys.BOUNDS: {},
        Keys.FROZEN: [],
        Keys.STORE_UPLOADS: True,
        Keys.RESEARCH: False,
    }


def init_state() -> None:
    """Put every setting's default into ``st.session_state`` once (widgets then read their value from there)."""
    for key, value in _defaults().items():
        if key not in st.session_state:
            st.session_state[key] = value
    pending = st.session_state.pop(Keys.PENDING_SESSION, None)
    if pending is not None:
        st.session_state[Keys.SESSION] = pending
    pending = st.session_state.pop(Keys.PENDING_TRAINING, None)
    if pending is not None:
        st.session_state[Keys.TRAINING] = pending


def research_view() -> bool:
    """Whether the research view is on (the Benchmark page, ε, the seed, method-internal columns, Figure 3)."""
    return bool(st.session_state.get(Keys.RESEARCH, False))


def arrived_on_page() -> bool:
    """Whether this run's page was just opened (the previous run showed another page, or none)."""
    return bool(st.session_state.get(Keys.ARRIVED, True))


def storing_uploads() -> bool:
    """Whether uploads are kept in the session library (the sidebar's switch, on by default)."""
    return bool(st.session_state.get(Keys.STORE_UPLOADS, True))


def applied_model_options() -> tuple[str, int]:
    """(training size, seed) the current model is trained with; they change when the user presses "Retrain"."""
    applied = st.session_state.get(Keys.MODEL_OPTIONS)
    if applied is None:
        applied = (str(st.session_state.get(Keys.TRAIN_SIZE, "subset")), int(st.session_state.get(Keys.SEED, 0)))
        st.session_state[Keys.MODEL_OPTIONS] = applied
    return str(applied[0]), int(applied[1])


def retrain() -> None:
    """Apply the sidebar's training size and seed to the model (a widget callback: trains on the next run)."""
    st.session_state[Keys.MODEL_OPTIONS] = (
        str(st.session_state.get(Keys.TRAIN_SIZE, "subset")),
        int(st.session_state.get(Keys.SEED, 0)),
    )


def set_session(table: StrokeTable, label: str, session_id: int | None = None, source: str = "") -> None:
    """Review ``table`` from now on (e.g. a stored session opened on another page; ``session_id`` is its id in the
    library, ``source`` its file as the command line names it); the settings stay.

    The sidebar shows it as the chosen session from the next run on; call ``st.rerun()`` afterwards unless this
    runs in a widget callback.
    """
    st.session_state[Keys.OPENED_SESSION] = (table, label, session_id, source or table.name)
    st.session_state[Keys.PENDING_SESSION] = OPENED


def pin_model(digest: str, label: str) -> None:
    """Use the library's stored model ``digest`` from the next run on (the sidebar shows it as the training data
    chosen, named ``label``); choosing other training data in the sidebar leaves it."""
    st.session_state[Keys.PINNED_MODEL] = (digest, label)
    st.session_state[Keys.PENDING_TRAINING] = PINNED


def picked_session(fingerprint: str) -> tuple[str | None, str | None] | None:
    """The (participant, session) picked out of the file with this fingerprint, if one was picked."""
    found = st.session_state.get(Keys.PICKED, {}).get(fingerprint)
    return None if found is None else (found[0], found[1])


def pick_session(fingerprint: str, participant: str | None, session: str | None) -> None:
    """Review the (participant, session) pair of the file with this fingerprint (a widget callback is fine)."""
    picks = dict(st.session_state.get(Keys.PICKED, {}))
    picks[fingerprint] = (participant, session)
    st.session_state[Keys.PICKED] = picks


def set_bounds(bounds: Mapping[str, tuple[float | None, float | None]], frozen: Iterable[str]) -> None:
    """Replace the per-feature bounds (original units; ``None`` = the schema's bound) and the frozen features."""
    st.session_state[Keys.BOUNDS] = {f: (lo, hi) for f, (lo, hi) in bounds.items()}
    st.session_state[Keys.FROZEN] = sorted(set(frozen))


def select_stroke(row: int) -> None:
    """Open stroke ``row`` (position in the session under review) on the Stroke page; safe in widget callbacks."""
    st.session_state[Keys.STROKE] = (st.session_state.get(Keys.SESSION_KEY, ""), int(row))


def selected_stroke(ctx: ReviewContext) -> int:
    """The row (position in the session) opened on the Stroke page: the chosen one, else the first novice stroke."""
    stored = st.session_state.get(Keys.STROKE)
    if stored is not None and stored[0] == ctx.session_key and 0 <= stored[1] < len(ctx.session):
        return int(stored[1])
    novices = novice_rows(ctx)
    return int(novices[0]) if novices.size else 0


def changeable(bundle: ModelBundle) -> tuple[tuple[str, ...], dict[str, str]]:
    """The metrics of ``bundle`` a suggestion may change with the metrics frozen now, and why each other one may
    not (its label → "frozen", "derived", …): what C can count (a derived metric follows its inputs and is never
    counted)."""
    schema = bundle.schema
    frozen = [f for f in st.session_state.get(Keys.FROZEN, []) if f in schema.names]
    try:
        constraints = bundle.constraints(FeedbackSettings.create(frozen=frozen, advice_range="data"))
    except InputError:  # a model that cannot say: every metric may count (the pages say what is wrong with it)
        return schema.names, {}
    mutable = FeedbackProblem(np.empty((0, len(schema.names))), constraints).mutable
    derived = constraints.derived
    why = {}
    for j, spec in enumerate(schema.features):
        if mutable[j]:
            continue
        if not spec.mutable:
            why[spec.label] = "not changeable in the schema"
        elif spec.name in frozen:
            why[spec.label] = "frozen"
        elif derived[j]:
            why[spec.label] = "derived from other metrics"
        elif constraints.mutable[j]:
            why[spec.label] = "it would move a frozen derived metric"
        else:
            why[spec.label] = "the same in every training stroke"
    return tuple(n for n, m in zip(schema.names, mutable, strict=True) if m), why


def fit_max_changes(bundle: ModelBundle) -> int:
    """The largest C worth offering for ``bundle`` (what its suggestions can change, at least 1). A C in the
    session state above it (kept from another model, or from before a metric was frozen) is lowered to it, with
    the words the sidebar says under C until C is set again (:data:`Keys.MAX_CHANGES_NOTE`)."""
    names, why = changeable(bundle)
    limit = max(1, len(names))
    asked = int(st.session_state.get(Keys.MAX_CHANGES, 1))
    if asked > limit:
        st.session_state[Keys.MAX_CHANGES] = limit
        reasons = "; ".join(f"{label}: {reason}" for label, reason in why.items())
        st.session_state[Keys.MAX_CHANGES_NOTE] = (
            bundle.cache_key,
            limit,
            f"C is now {limit}, not {asked}: this model's suggestions can change "
            f"{'no metric' if not names else f'at most {len(names)} of its {len(bundle.feature_names)} metrics'}"
            + (f" ({reasons})." if reasons else "."),
        )
    return limit


def max_changes_too_high(bundle: ModelBundle) -> bool:
    """Whether C in the session state is above what ``bundle``'s suggestions can change (a metric was frozen
    after the sidebar drew C): a rerun lets the sidebar lower it, and say so."""
    return int(st.session_state.get(Keys.MAX_CHANGES, 1)) > max(1, len(changeable(bundle)[0]))


def max_changes_note(bundle: ModelBundle) -> str:
    """What the sidebar says under C about the last time it was lowered, while C is still that (else "")."""
    note = st.session_state.get(Keys.MAX_CHANGES_NOTE)
    if note is None or note[0] != bundle.cache_key or note[1] != st.session_state.get(Keys.MAX_CHANGES):
        return ""
    return str(note[2])


def forget_max_changes_note() -> None:
    """C was set in the sidebar: what was said of lowering it is old news (a widget callback)."""
    st.session_state.pop(Keys.MAX_CHANGES_NOTE, None)


def current_settings(bundle: ModelBundle) -> tuple[FeedbackSettings, tuple[str, ...]]:
    """The feedback settings as they are in the session state, for ``bundle``'s features, and why any part of
    them was left out (shown to the user)."""
    names = set(bundle.feature_names)
    bounds = {f: tuple(v) for f, v in dict(st.session_state.get(Keys.BOUNDS, {})).items() if f in names}
    frozen = [f for f in st.session_state.get(Keys.FROZEN, []) if f in names]
    c = int(st.session_state.get(Keys.MAX_CHANGES, 1))
    c = min(max(c, 1), len(bundle.feature_names))
    experts = bool(st.session_state.get(Keys.EXPERT_RANGE, True))
    warnings = []
    if experts and bundle.expert_quantiles is None:
        warnings.append(
            "This model records no expert strokes (it was trained by an older nnfb), so suggestions may go "
            "anywhere in the data's range; retrain it to keep them where experts are."
        )
        experts = False
    advice = "experts" if experts else "data"
    settings = FeedbackSettings.create(max_changes=c, bounds=bounds, frozen=frozen, advice_range=advice)
    problem = settings_problem(bundle, settings)
    if problem is not None:
        warnings.append(f"Ignoring the custom bounds: {problem}")
        settings = FeedbackSettings.create(max_changes=c, frozen=frozen, advice_range=advice)
    return settings, tuple(warnings)


def settings_problem(bundle: ModelBundle, settings: FeedbackSettings) -> str | None:
    """Why ``bundle`` cannot apply ``settings`` (a bound outside what the simulator can produce, …), or ``None``."""
    try:
        bundle.constraints(settings)
    except InputError as err:
        return str(err)
    return None


def current_method_params() -> dict[str, dict[str, Any]]:
    """The options of each method set in the sidebar (NNFB's λ and ε) and on the Tuning page (NNFB's β, only
    when set: else the model's own)."""
    beta = st.session_state.get(Keys.TYPICALITY)  # a number, the model's own, or the typed one
    if beta == TYPICALITY_TYPED:
        beta = st.session_state.get(Keys.TYPICALITY_TYPED)
    typicality = {"plausibility": float(beta)} if isinstance(beta, (int, float)) and not isinstance(beta, bool) else {}
    return {
        "nnfb": {
            "lam": float(st.session_state.get(Keys.LAM, DEFAULT_LAMBDA)),
            "eps": float(st.session_state.get(Keys.EPS, DEFAULT_EPS)),
            **typicality,
        }
    }


def current_baselines(bundle: ModelBundle) -> tuple[str, ...]:
    """The baselines chosen in the sidebar that ``bundle`` has a model for, in the order chosen (the research-only
    ones only in the research view)."""
    offered = set(baseline_choices(research_view()))
    return tuple(
        m
        for m in st.session_state.get(Keys.METHODS, [])
        if m in METHODS and METHODS[m].model_kind in bundle.models and m != "nnfb" and m in offered
    )
