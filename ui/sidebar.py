"""The sidebar: the one place where the shared settings are made (data, model, C, λ, baselines, the switches that
keep uploads and show the research view; in the research view also ε and the seed).

``app.py`` draws it on every run, before the page, so its widgets — and therefore the settings — survive page
switches. :func:`render_sidebar` also takes in uploads and returns the run's :class:`~ui.context.AppContext`.
"""

from __future__ import annotations

from collections import Counter
from typing import Any, Final

import streamlit as st

from nnfb import ModelBundle, StoredTrainingTable
from nnfb.bundle import majority_words
from ui.config import (
    EPS_CHOICES,
    LAMBDA_CHOICES,
    MODEL_LABELS,
    OPENED,
    PINNED,
    SAMPLE_TRAINING,
    TABLE,
    UPLOAD,
    baseline_choices,
    method_help,
    plain_method,
    sample_sessions,
    train_rows_limit,
)
from ui.context import AppContext, build_context
from ui.keys import Keys
from ui.model_source import resolve_model
from ui.state import (
    applied_model_options,
    fit_max_changes,
    forget_max_changes_note,
    init_state,
    max_changes_note,
    research_view,
    retrain,
)
from ui.uploads import accept_session, session_uploader, training_uploader
from ui.widgets import inline_text, strokes_text

# Sidebar widgets live in app.py but Streamlit scopes a widget's value to the page by default: "session" keeps the
# settings when the user moves to another page.
SESSION_SCOPE: Final = "session"


def render_sidebar() -> AppContext:
    """Draw the shared settings in the sidebar, accept uploads, and return this run's context (built once).

    A rejected upload is reported right under its uploader and the previous data, model and settings stay in use.
    """
    init_state()
    bar = st.sidebar
    bar.markdown("### 1 · Training data")
    options = _training_options()
    chosen = st.session_state.get(Keys.TRAINING)
    if chosen is not None and _known_training(chosen, options) != chosen:
        st.session_state[Keys.TRAINING] = _known_training(chosen, options)
    if st.session_state.get(Keys.TRAINING) not in options:
        st.session_state[Keys.TRAINING] = next(iter(options))  # the first choice (options is a dict)
    bar.selectbox(
        "Labelled strokes the models learn from",
        list(options),
        format_func=lambda value: options[value],
        key=Keys.TRAINING,
        persist_state=SESSION_SCOPE,
        help="Each row is one stroke with a 'label' column (expert or novice). Changing it retrains the models, "
        "unless the session library keeps a model trained on it with the same options.",
    )
    if st.session_state[Keys.TRAINING] == UPLOAD:
        training_uploader(bar)
    upload = _session_choice(bar)
    c_place = _feedback_settings(bar)

    resolved = resolve_model()
    _max_changes(c_place, resolved.bundle)
    if upload is not None:
        file, message, notes = upload
        accept_session(file, resolved, message, notes)
    ctx = build_context(resolved)
    _model_summary(bar, ctx)
    return ctx


def _training_options() -> dict[str, str]:
    """The training choices (value → label): the samples, the tables the library keeps, a stored model opened
    with a session, and the upload."""
    from ui.library_models import training_tables

    options = dict(SAMPLE_TRAINING)
    pinned = st.session_state.get(Keys.PINNED_MODEL)
    if pinned is not None:
        options = {PINNED: f"Model of {pinned[1]}", **options}
    options.update(_library_options([t for t in training_tables() if t.name not in SAMPLE_TRAINING]))
    options[UPLOAD] = "Upload my own labelled table (CSV)…"
    return options


def _library_options(tables: list[StoredTrainingTable]) -> dict[str, str]:
    """The choices of the training tables the library keeps (value: ``TABLE`` + the table's key, its strokes and
    its schema). The same strokes kept under several schemas are told apart by their schema file's name, and by
    when each was kept where that is the same too."""
    shared = Counter(t.fingerprint for t in tables)
    words = {}
    for t in tables:
        words[t.key] = [f"{t.n_strokes:,} strokes"]
        if shared[t.fingerprint] > 1:
            schema = f"schema {t.schema_name}" if t.schema_name else "schema not recorded"
            words[t.key].append(schema if t.has_schema else "no schema")
    alike = Counter((t.name, *words[t.key]) for t in tables)
    for t in tables:
        if shared[t.fingerprint] > 1 and alike[(t.name, *words[t.key])] > 1:
            words[t.key].append(f"kept {t.created_at[:16].replace('T', ' ')}")
    return {f"{TABLE}{t.key}": f"Library: {t.name} ({', '.join(words[t.key])})" for t in tables}


def _known_training(value: Any, options: dict[str, str]) -> Any:
    """``value`` as one of ``options``: a library table chosen by its fingerprint alone (before the library told
    the same strokes under two schemas apart) is the one table of those strokes, if there is one."""
    if value in options or not str(value).startswith(TABLE) or ":" in str(value)[len(TABLE) :]:
        return value
    found = [o for o in options if o.startswith(f"{value}:")]
    return found[0] if len(found) == 1 else value


def _session_choice(bar: Any) -> tuple[Any, Any, Any] | None:
    """The session selectbox; with "Upload…" chosen, the uploader and the places for its outcome."""
    bar.markdown("### 2 · Session to review")
    options = [*sample_sessions(), UPLOAD]
    if st.session_state.get(Keys.OPENED_SESSION) is not None:
        options.insert(0, OPENED)
    if st.session_state.get(Keys.SESSION) not in options:
        st.session_state[Keys.SESSION] = options[0]
    # The labels are written now, not by reading the session state when the widget asks: its format_func may be
    # called outside this run (AppTest does, and could not run a page twice with a session opened).
    labels = {choice: _session_option_label(choice) for choice in options}
    bar.selectbox(
        "Trainee session (one row per stroke)",
        options,
        format_func=labels.__getitem__,
        key=Keys.SESSION,
        persist_state=SESSION_SCOPE,
        help="A session needs the same metric columns as the training data; a 'label' column is optional. A file "
        "with several trainees or sessions is reviewed one session at a time (the pages offer a picker).",
    )
    uploading = st.session_state[Keys.SESSION] == UPLOAD or st.session_state[Keys.TRAINING] == UPLOAD
    if uploading:
        bar.toggle(
            "Keep my uploads in the session library",
            key=Keys.STORE_UPLOADS,
            persist_state=SESSION_SCOPE,
            help="On: an uploaded training table and every session of an uploaded file are stored in the session "
            "library on this computer (see the Sessions page), with the model they were reviewed with, so that "
            "they can be opened again after a restart and show on the Progress page. Off: uploads stay in this "
            "browser session only and are gone when it ends.",
        )
    return session_uploader(bar) if st.session_state[Keys.SESSION] == UPLOAD else None


def _session_option_label(choice: str) -> str:
    if choice == UPLOAD:
        return "Upload a session (CSV)…"
    if choice == OPENED:
        opened = st.session_state.get(Keys.OPENED_SESSION)
        return f"Opened: {opened[1]}" if opened else "Opened session"
    return f"Sample: {choice.removesuffix('.csv')}"


def _feedback_settings(bar: Any) -> Any:
    """The feedback settings; returns the place of C, drawn once the model is known (:func:`_max_changes`)."""
    bar.markdown("### 3 · Feedback settings")
    c_place = bar.container()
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
    research = research_view()
    choices = baseline_choices(research)
    chosen = st.session_state.get(Keys.METHODS, [])
    if any(m not in choices for m in chosen):  # research-only methods leave the list with the research view
        st.session_state[Keys.METHODS] = [m for m in chosen if m in choices]
    bar.pills(  # pills, not a multiselect: a multiselect's chips cut these names in the sidebar
        "Other methods shown next to NNFB",
        choices,
        selection_mode="multi",
        format_func=plain_method,
        key=Keys.METHODS,
        persist_state=SESSION_SCOPE,
        help="Other ways to find a suggestion, for comparison (Ma et al. 2017, section 4). The paper's name of "
        "each:\n\n" + method_help(choices),
    )
    with bar.expander("Model: training strokes" + (", step size, seed" if research else "")):
        _advanced(research)
    bar.toggle(
        "Research view",
        key=Keys.RESEARCH,
        persist_state=SESSION_SCOPE,
        help="Shows what the paper's evaluation needs and an educator does not: the Benchmark page, NNFB's step "
        "size, the random seed, the methods' internal columns (which model each works on, whether its answer is "
        "proven optimal, its time), the paper's own NNFB and its Figure 3.",
    )
    return c_place


def _max_changes(place: Any, bundle: ModelBundle) -> None:
    """C, up to what ``bundle``'s suggestions can change with the metrics frozen now; a C kept from another model
    (or from before a metric was frozen) is lowered to that, and said so under it."""
    limit = fit_max_changes(bundle)
    place.number_input(
        "Most metrics one suggestion may change (C)",
        min_value=1,
        max_value=limit,
        step=1,
        key=Keys.MAX_CHANGES,
        persist_state=SESSION_SCOPE,
        on_change=forget_max_changes_note,
        help="The paper uses 1: one clear instruction per stroke is easiest to act on. At most the metrics this "
        f"model's suggestions can change ({limit} here; frozen and derived metrics are not counted).",
    )
    note = max_changes_note(bundle)
    if note:
        place.info(inline_text(note), icon=":material/info:")


def _advanced(research: bool) -> None:
    if research:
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
        help="Enabled when the training size (or, in the research view, the seed) differs from the current model's.",
    )


def _model_summary(bar: Any, ctx: AppContext) -> None:
    info = ctx.bundle.training
    kinds = " + ".join(MODEL_LABELS.get(k, k) for k in ctx.bundle.models)
    stored = " (kept in the session library)" if ctx.model_source.stored else ""
    reviewing = (
        f"{inline_text(ctx.session_label)} — {strokes_text(len(ctx.session))}"
        if ctx.session is not None
        else "no session yet"
    )
    bar.caption(
        f"**Model:** {kinds}, trained on {info.get('n_strokes', 0):,} strokes of {inline_text(ctx.source_label)} "
        f"({info.get('n_expert', 0):,} expert, {info.get('n_novice', 0):,} novice) in {info.get('seconds', 0):.0f} s"
        f"{stored}. **Reviewing:** {reviewing}."
    )
    validation = ctx.bundle.validation or {}
    if validation.get("accuracy") is not None:
        n = len(validation.get("participants") or ())
        strokes = int(validation.get("n_strokes") or 0)
        whose = (
            f"of {n} participant{'s' if n != 1 else ''} the network never saw in training"
            if n
            else (
                "the network never saw in training, but of participants it trained on (fewer than 3 experts or 3 "
                "novices: none could be held out whole), so expect less on a new trainee"
            )
        )
        bar.caption(
            f"**Held-out accuracy:** {float(validation['accuracy']):.0%} right on {strokes:,} strokes {whose}."
            + majority_words(ctx.training, validation.get("participants") or ())
        )
    # The uploaded training table's load warnings are already under its uploader (the model repeats them).
    uploaded = st.session_state.get(Keys.UPLOADED_TRAINING)
    said = set(uploaded.warnings) if uploaded is not None and uploaded is ctx.training else set()
    for warning in ctx.bundle.warnings:
        if warning not in said:
            bar.warning(inline_text(warning))
