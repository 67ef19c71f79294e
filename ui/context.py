"""The context of one script run: the data, model and settings every page works with.

It is built once per run — :func:`ui.sidebar.render_sidebar` calls :func:`build_context` after the sidebar's
widgets — and handed to the page by :mod:`ui.frame`. Nothing here raises for a user's mistake or draws anything:
what went wrong (a session that does not fit the model, a stored model that is gone, bounds that cannot be used)
is carried in :attr:`AppContext.warnings` (shown once, above the page) or, when there is no session to review,
in :attr:`AppContext.no_session` (the review pages show it instead of their content).

Where the model comes from is resolved by :mod:`ui.model_source` (:class:`ModelSource`, :func:`resolve_model`).

One session at a time: a file may hold several (participant, session) pairs; :attr:`AppContext.session` is the
one picked (:func:`ui.state.pick_session`, drawn on the review pages by :func:`ui.widgets.session_picker`), and
:attr:`AppContext.session_file` the whole file.
"""

from __future__ import annotations

import hashlib
from dataclasses import dataclass, fields, replace
from typing import Any, TypeVar

import numpy as np
import streamlit as st

from nnfb import (
    FeedbackSettings,
    InputError,
    ModelBundle,
    StrokeTable,
    select_sessions,
    table_sessions,
)
from nnfb.report.sessions import SessionGroup
from ui.cache import sample_session
from ui.config import DEFAULT_SESSION, OPENED, ROOT, SESSIONS_DIR, UPLOAD
from ui.keys import Keys
from ui.model_source import ModelSource, ResolvedModel
from ui.state import current_baselines, current_method_params, current_settings, picked_session


@dataclass(frozen=True, eq=False)
class AppContext:
    """Everything a page needs, resolved for this run. Never mutate it; change settings through :mod:`ui.state`.
    With a session under review it is a :class:`ReviewContext` (:func:`build_context` makes one)."""

    bundle: ModelBundle
    training: StrokeTable
    session: StrokeTable | None  # the one session under review (None: nothing that fits this model)
    settings: FeedbackSettings
    method_params: dict[str, dict[str, Any]]
    methods: tuple[str, ...]
    seed: int
    source_label: str
    model_source: ModelSource
    session_label: str = ""
    session_key: str = ""  # the session's StrokeTable.fingerprint
    session_file: StrokeTable | None = None  # the whole file the session was picked out of
    session_source: str = ""  # the session's file as the command line would name it (a sample's path, else its name)
    groups: tuple[SessionGroup, ...] = ()  # the file's (participant, session) pairs
    pick: int = 0  # which of the groups is under review
    library_id: int | None = None  # the session's id in the library, when known without a look-up
    no_session: str = ""  # why there is no session to review (names metrics and files: show it with inline_text)
    warnings: tuple[str, ...] = ()  # shown once, above the page
    setting_warnings: tuple[str, ...] = ()  # those of ``warnings`` about the settings (replaced by ``refreshed``)

    @property
    def feature_names(self) -> tuple[str, ...]:
        return self.bundle.feature_names

    @property
    def other_model(self) -> str | None:
        """The model kind that gives the second opinion on NNFB (the forest), if the bundle has one."""
        return "forest" if "forest" in self.bundle.models else None

    def unit(self, feature: str) -> str:
        return self.bundle.schema[feature].unit

    @property
    def training_labels(self) -> np.ndarray:
        """The labels of the training table (the model was trained on it, so it has them)."""
        labels = self.training.labels
        if labels is None:  # cannot happen: every model is trained on a labelled table
            raise ValueError(f"The training table {self.training.name} has no labels.")
        return labels


@dataclass(frozen=True, eq=False)
class ReviewContext(AppContext):
    """An :class:`AppContext` with a session under review: what :func:`build_context` builds when there is one.
    The review pages get it from :func:`ui.frame.review_context`; every part that reads the session takes it, so a
    page without a session cannot call one (the type check says so)."""

    session: StrokeTable


def with_session(ctx: AppContext, session: StrokeTable, **changes: Any) -> ReviewContext:
    """``ctx`` reviewing ``session`` (and the other ``changes``, as :func:`dataclasses.replace` takes them)."""
    values = {f.name: getattr(ctx, f.name) for f in fields(ctx)}
    return ReviewContext(**{**values, **changes, "session": session})


# -- the session under review -------------------------------------------------------------------------------------


@dataclass(frozen=True)
class ResolvedSession:
    file: StrokeTable | None
    label: str
    library_id: int | None = None
    no_session: str = ""
    warnings: tuple[str, ...] = ()
    source: str = ""


def session_source(name: str, sha256: str | None = None) -> str:
    """How the command line names a session file: a sample session's path under the repository (when it is that
    file: same name and, if given, same bytes), else the file name as it was given."""
    path = SESSIONS_DIR / name
    if path.is_file() and (sha256 is None or hashlib.sha256(path.read_bytes()).hexdigest() == sha256):
        return path.relative_to(ROOT).as_posix()
    return name


def _missing(table: StrokeTable, bundle: ModelBundle) -> list[str]:
    return [f for f in bundle.feature_names if f not in table.feature_names]


def _resolve_session(bundle: ModelBundle) -> ResolvedSession:
    choice = st.session_state.get(Keys.SESSION, DEFAULT_SESSION)
    features = bundle.feature_names
    if choice == OPENED and st.session_state.get(Keys.OPENED_SESSION) is not None:
        table, label, session_id, source = st.session_state[Keys.OPENED_SESSION]
        if tuple(table.feature_names) == features:
            return ResolvedSession(table, label, session_id, source=source)
        return ResolvedSession(
            None,
            label,
            no_session=(
                f"The opened session {label} has other metrics than this model (it needs "
                f"{', '.join(_missing(table, bundle)) or 'the same metrics in the same order'}); open it again on the "
                "Sessions page, which chooses the model it was reviewed with."
            ),
        )
    if choice == UPLOAD:
        uploaded = st.session_state.get(Keys.UPLOADED_SESSION)
        if uploaded is None:
            return ResolvedSession(
                None, "", no_session="Upload a session in the sidebar (2 · Session to review) to review it."
            )
        table, name = uploaded
        if tuple(table.feature_names) == features:
            return ResolvedSession(table, f"Uploaded: {name}", source=name)
        return ResolvedSession(
            None,
            name,
            no_session=(
                f"The uploaded session {name} does not have this model's metrics; upload it again to read it against "
                "this model, or choose the training data it was recorded for."
            ),
        )
    if choice not in (OPENED, UPLOAD) and (SESSIONS_DIR / str(choice)).is_file():
        try:
            table = sample_session(SESSIONS_DIR / choice, bundle)
        except InputError:
            return ResolvedSession(
                None,
                "",
                no_session=(
                    "The sample sessions were recorded with other metrics than this model's "
                    f"({', '.join(features)}): upload a session recorded with them in the sidebar (2 · Session to "
                    "review)."
                ),
            )
        st.session_state[Keys.LAST_SESSION] = choice
        return ResolvedSession(
            table, f"Sample session {str(choice).removesuffix('.csv')}", source=session_source(str(choice))
        )
    return ResolvedSession(None, "", no_session="Choose a session to review in the sidebar (2 · Session to review).")


def _pick(file: StrokeTable) -> tuple[StrokeTable, tuple[SessionGroup, ...], int]:
    """The picked (participant, session) of ``file`` (the first one until another is picked)."""
    groups = table_sessions(file)
    if len(groups) <= 1:
        return file, groups, 0
    wanted = picked_session(file.fingerprint)
    index = next((i for i, g in enumerate(groups) if wanted == (g.participant, g.session)), 0)
    group = groups[index]
    table = select_sessions(file, participant=group.participant, session=group.session)
    return table, groups, index


def build_context(resolved: ResolvedModel) -> AppContext:
    """This run's context for the resolved model: the session under review (one of its file's sessions) and the
    settings as they are in the session state, with what could not be used in ``warnings``."""
    bundle = resolved.bundle
    found = _resolve_session(bundle)
    settings, notes = current_settings(bundle)
    session, groups, pick = (None, (), 0) if found.file is None else _pick(found.file)
    label = found.label
    if len(groups) > 1:
        label = f"{label} · {groups[pick].label}"
    key = "" if session is None else session.fingerprint
    st.session_state[Keys.SESSION_KEY] = key
    ids = dict(st.session_state.get(Keys.UPLOADED_IDS, {}))
    library_id = found.library_id if found.library_id is not None else ids.get(key)
    ctx = AppContext(
        bundle=bundle,
        training=resolved.training,
        session=session,
        settings=settings,
        method_params=current_method_params(),
        methods=current_baselines(bundle),
        seed=int(st.session_state.get(Keys.SEED, 0)),
        source_label=resolved.label,
        model_source=resolved.source,
        session_label=label,
        session_key=key,
        session_file=found.file,
        session_source=found.source,
        groups=groups,
        pick=pick,
        library_id=library_id,
        no_session=found.no_session,
        warnings=(*resolved.warnings, *found.warnings, *notes, *_procedure_warning(bundle, session)),
        setting_warnings=notes,
    )
    return ctx if session is None else with_session(ctx, session)


def _procedure_warning(bundle: ModelBundle, session: StrokeTable | None) -> tuple[str, ...]:
    """The warnings when the session under review does not look like the model's training sessions (another
    procedure's data), or is of a participant the model was trained on (see :mod:`nnfb.shift`)."""
    from nnfb.shift import session_fit_warnings

    return () if session is None else session_fit_warnings(bundle, session)


_Context = TypeVar("_Context", bound=AppContext)


def refreshed(ctx: _Context) -> tuple[_Context, tuple[str, ...]]:
    """``ctx`` with the settings as they are now (after a page changed bounds or frozen features this run), and
    why any of them cannot be used; its ``warnings`` say that instead of what was said of the settings before
    (redraw them with :func:`ui.frame.redraw_warnings`)."""
    settings, notes = current_settings(ctx.bundle)
    others = tuple(w for w in ctx.warnings if w not in ctx.setting_warnings)
    return replace(ctx, settings=settings, warnings=(*others, *notes), setting_warnings=notes), notes
