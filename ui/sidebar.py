"""The sidebar: the one place where the shared settings are made (data, model, C, λ, ε, baselines, seed).

``app.py`` draws it on every run, before the page, so its widgets — and therefore the settings — survive page
switches. :func:`render_sidebar` also takes in uploads and returns the run's :class:`~ui.context.AppContext`.
"""

from __future__ import annotations

from typing import Any

import streamlit as st

from ui.config import (
    EPS_CHOICES,
    LAMBDA_CHOICES,
    MODEL_LABELS,
    OPENED,
    SAMPLE_TRAINING,
    UPLOAD,
    baseline_choices,
    method_label,
    method_name,
    sample_sessions,
    train_rows_limit,
)
from ui.context import AppContext, build_context, resolve_model, resolve_training
from ui.keys import Keys
from ui.state import applied_model_options, init_state, retrain
from ui.uploads import accept_session, session_uploader, training_uploader

# Sidebar widgets live in app.py but Streamlit scopes a widget's value to the page by default: "session" keeps the
# settings when the user moves to another page.
SESSION_SCOPE = "session"


def render_sidebar() -> AppContext:
    """Draw the shared settings in the sidebar, accept uploads, and return this run's context (built once).

    A rejected upload is reported right under its uploader and the previous data, model and settings stay in use.
    """
    init_state()
    bar = st.sidebar
    bar.markdown("### 1 · Training data")
    bar.selectbox(
        "Labelled strokes the models learn from",
        [*SAMPLE_TRAINING, UPLOAD],
        format_func=lambda c: SAMPLE_TRAINING.get(c, "Upload my own labelled table (CSV)…"),
        key=Keys.TRAINING,
        persist_state=SESSION_SCOPE,
        help="Each row is one stroke with a 'label' column (expert or novice). Changing it retrains the models.",
    )
    if st.session_state[Keys.TRAINING] == UPLOAD:
        training_uploader(bar)
    upload = _session_choice(bar)
    _feedback_settings(bar)

    training, source_label = resolve_training()
    bundle = resolve_model(training)
    if upload is not None:
        file, message, notes = upload
        accept_session(file, bundle, message, notes)
    ctx = build_context(training, source_label, bundle)
    _model_summary(bar, ctx)
    return ctx


def _session_choice(bar: Any) -> tuple[Any, Any, Any] | None:
    """The session selectbox; with "Upload…" chosen, the uploader and the places for its outcome."""
    bar.markdown("### 2 · Session to review")
    options = [*sample_sessions(), UPLOAD]
    if st.session_state.get(Keys.OPENED_SESSION) is not None:
        options.insert(0, OPENED)
    if st.session_state.get(Keys.SESSION) not in options:
        st.session_state[Keys.SESSION] = options[0]
    bar.selectbox(
        "Trainee session (one row per stroke)",
        options,
        format_func=_session_option_label,
        key=Keys.SESSION,
        persist_state=SESSION_SCOPE,
        help="A session needs the same metric columns as the training data; a 'label' column is optional.",
    )
    return session_uploader(bar) if st.session_state[Keys.SESSION] == UPLOAD else None


def _session_option_label(choice: str) -> str:
    if choice == UPLOAD:
        return "Upload a session (CSV)…"
    if choice == OPENED:
        opened = st.session_state.get(Keys.OPENED_SESSION)
        return f"Opened: {opened[1]}" if opened else "Opened session"
    return f"Sample: {choice.removesuffix('.csv')}"


def _feedback_settings(bar: Any) -> None:
    bar.markdown("### 3 · Feedback settings")
    bar.number_input(
        "Most metrics one suggestion may change (C)",
        min_value=1,
        max_value=6,
        step=1,
        key=Keys.MAX_CHANGES,
        persist_state=SESSION_SCOPE,
        help="The paper uses 1: one clear instruction per stroke is easiest to act on.",
    )
    bar.select_slider(
        "λ — preference for small changes",
        LAMBDA_CHOICES,
        key=Keys.LAM,
        persist_state=SESSION_SCOPE,
        help="How far a suggestion may move a metric from what the trainee did. At 0, NNFB suggests the value "
        "experts use that makes the stroke most convincingly expert-like. Raise it and the suggested value moves "
        "closer to the trainee's own, even when that is no longer enough to make the stroke expert-like — the "
        "Stroke page then says so, and what would be enough. The Tuning page shows, for this session, how far "
        "the suggestions move and how many are enough at each step.",
    )
    bar.toggle(
        "Keep suggestions where experts are",
        key=Keys.EXPERT_RANGE,
        persist_state=SESSION_SCOPE,
        help="On (the default): every suggestion stays within the range 90 % of expert strokes in the training data "
        "fall in (their 5th–95th percentile). Off: anywhere the simulator can produce, as in the paper. Ranges set "
        "on the Tuning page always win.",
    )
    bar.multiselect(
        "Baselines to compare with NNFB",
        baseline_choices(),
        format_func=method_name,
        key=Keys.METHODS,
        persist_state=SESSION_SCOPE,
        help="Other ways to find a suggestion (Ma et al. 2017, section 4):\n\n"
        + "\n".join(f"- {method_label(m)}" for m in baseline_choices()),
    )
    with bar.expander("Advanced: step size, seed, model"):
        _advanced()


def _advanced() -> None:
    st.select_slider(
        "ε — NNFB's step size (share of the distance to the bound)",
        EPS_CHOICES,
        key=Keys.EPS,
        persist_state=SESSION_SCOPE,
        help="Each NNFB step moves a metric this fraction of the way towards its bound.",
    )
    st.number_input(
        "Random seed",
        min_value=0,
        step=1,
        key=Keys.SEED,
        persist_state=SESSION_SCOPE,
        help="Seeds the random baselines now, and the model when you press Retrain.",
    )
    limit = train_rows_limit()
    st.radio(
        "Training strokes",
        ["subset", "all"],
        format_func=lambda v: (
            (f"A random {limit:,} (quick)" if limit else "All strokes")
            if v == "subset"
            else "All strokes (slower, a bit more accurate)"
        ),
        key=Keys.TRAIN_SIZE,
        persist_state=SESSION_SCOPE,
        help="Large tables train on a random subset by default so the dashboard starts quickly.",
    )
    wanted = (str(st.session_state[Keys.TRAIN_SIZE]), int(st.session_state[Keys.SEED]))
    st.button(
        "Retrain the models",
        key=Keys.RETRAIN,
        on_click=retrain,
        disabled=wanted == applied_model_options(),
        use_container_width=True,
        help="Enabled when the seed or the training size differs from the current model's.",
    )


def _model_summary(bar: Any, ctx: AppContext) -> None:
    info = ctx.bundle.training
    kinds = " + ".join(MODEL_LABELS.get(k, k) for k in ctx.bundle.models)
    bar.caption(
        f"**Model:** {kinds}, trained on {info.get('n_strokes', 0):,} strokes of {ctx.source_label} "
        f"({info.get('n_expert', 0):,} expert, {info.get('n_novice', 0):,} novice) in {info.get('seconds', 0):.0f} s. "
        f"**Reviewing:** {ctx.session_label} — {len(ctx.session):,} strokes."
    )
    validation = ctx.bundle.validation or {}
    if validation.get("accuracy") is not None:
        n = len(validation.get("participants") or ())
        strokes = int(validation.get("n_strokes") or 0)
        whose = f"of {n} participant{'s' if n != 1 else ''} the network never saw in training" if n else (
            "the network never saw in training")
        bar.caption(f"**Held-out accuracy:** {float(validation['accuracy']):.0%} right on {strokes:,} strokes {whose}.")
    for warning in ctx.bundle.warnings:
        bar.warning(warning)
