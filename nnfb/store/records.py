"""What the store returns: frozen records of stored sessions, imports, feedback runs, models, training tables,
educator decisions, audit rows and accounts. Each has ``to_dict()`` (JSON-ready, for the CLI and exports)."""

from __future__ import annotations

import hashlib
from dataclasses import dataclass, field
from typing import Any

from nnfb.results import DecisionFields

_NO_SCHEMA_SHA = hashlib.sha256(b"").hexdigest()  # a training table's schema_sha when it has no schema


@dataclass(frozen=True)
class StoredSession:
    """One stored session (a summary row; the strokes come from :meth:`SessionStore.session_table`)."""

    id: int
    trainee: str | None
    session: str
    date: str | None
    source_name: str
    content_sha256: str
    imported_at: str
    n_strokes: int
    n_labelled: int
    n_novice: int
    n_runs: int
    feature_names: tuple[str, ...]
    owner: str | None = None  # the educator who imported it; None = the local install (and pre-v3 imports)
    fingerprint: str | None = None  # StrokeTable.fingerprint of its strokes (None only if a v2 row was unreadable)
    model_hash: str | None = None  # the stored model it was last reviewed with (see SessionStore.session_model)
    deleted_at: str | None = None  # set while it is in the bin (soft-deleted, restorable within the retention)
    deleted_by: str | None = None

    @property
    def novice_share(self) -> float | None:
        """Share of strokes labelled novice, or ``None`` when the session has no labels."""
        return self.n_novice / self.n_labelled if self.n_labelled else None

    def to_dict(self) -> dict[str, Any]:
        return {
            "id": self.id,
            "trainee": self.trainee,
            "session": self.session,
            "date": self.date,
            "source_name": self.source_name,
            "content_sha256": self.content_sha256,
            "imported_at": self.imported_at,
            "strokes": self.n_strokes,
            "labelled": self.n_labelled,
            "novice_share": self.novice_share,
            "runs": self.n_runs,
            "features": list(self.feature_names),
            "owner": self.owner,
            "fingerprint": self.fingerprint,
            "model_hash": self.model_hash,
            **({"deleted_at": self.deleted_at, "deleted_by": self.deleted_by} if self.deleted_at else {}),
        }


def _ids(sessions: tuple[StoredSession, ...]) -> str:
    word = "session" if len(sessions) == 1 else "sessions"
    return f"{word} {', '.join(str(s.id) for s in sessions)}"


@dataclass(frozen=True)
class ImportResult:
    """What one import did: the file's stored sessions, in file order, and which of them are new.

    A session whose strokes the importing educator had already stored (same fingerprint) is not stored again;
    it appears in ``sessions`` but not in ``created_ids``. ``created`` is true when anything was added.
    """

    source_name: str
    content_sha256: str
    sessions: tuple[StoredSession, ...]
    created_ids: tuple[int, ...] = ()
    warnings: tuple[str, ...] = ()  # the loader's (ignored columns, values outside the valid range)

    @property
    def created(self) -> bool:
        return bool(self.created_ids)

    @property
    def session_ids(self) -> tuple[int, ...]:
        return tuple(s.id for s in self.sessions)

    @property
    def existing(self) -> tuple[StoredSession, ...]:
        """The file's sessions that were stored before (same strokes)."""
        return tuple(s for s in self.sessions if s.id not in self.created_ids)

    @property
    def message(self) -> str:
        new = tuple(s for s in self.sessions if s.id in self.created_ids)
        if not new:
            return f"{self.source_name} is already stored (same strokes) as {_ids(self.sessions)}; nothing was added."
        strokes = sum(s.n_strokes for s in new)
        text = f"Stored {self.source_name} as {_ids(new)} ({strokes:,} strokes)"
        if self.existing:
            text += f"; {_ids(self.existing)} held the same strokes already"
        return text + "."


@dataclass(frozen=True)
class StoredRun:
    """A feedback run's summary row; :meth:`SessionStore.load_run` gives the full :class:`FeedbackRun`."""

    id: int
    session_id: int
    methods: tuple[str, ...]
    model_id: str
    nnfb_version: str
    seed: int | None
    created_at: str
    n_results: int
    settings: dict[str, Any] = field(compare=False, repr=False)
    model_hash: str | None = None

    def to_dict(self) -> dict[str, Any]:
        return {
            "id": self.id,
            "session_id": self.session_id,
            "methods": list(self.methods),
            "model_id": self.model_id,
            "nnfb_version": self.nnfb_version,
            "seed": self.seed,
            "created_at": self.created_at,
            "results": self.n_results,
            "model_hash": self.model_hash,
            "settings": self.settings,
        }


@dataclass(frozen=True)
class StoredModel:
    """A model bundle stored in the library by content: ``hash`` is the SHA-256 of its manifest (see
    :func:`nnfb.store.models.bundle_hash`); :meth:`SessionStore.load_model` gives it back, checked file by file."""

    hash: str
    model_id: str | None
    owner: str | None
    created_at: str
    training_fingerprint: str | None
    files: tuple[tuple[str, str, int], ...]  # (name, sha256, size in bytes), sorted by name
    metadata: dict[str, Any] = field(compare=False, repr=False)

    def to_dict(self) -> dict[str, Any]:
        return {
            "hash": self.hash,
            "model_id": self.model_id,
            "owner": self.owner,
            "created_at": self.created_at,
            "training_fingerprint": self.training_fingerprint,
            "files": [{"name": n, "sha256": h, "bytes": b} for n, h, b in self.files],
        }


@dataclass(frozen=True)
class StoredTrainingTable:
    """A training table stored in the library (its validated CSV, zlib-compressed, its schema and participants);
    :meth:`SessionStore.training_table` of its :attr:`key` gives back a table with the same ``fingerprint`` and
    schema. The same strokes under two schemas are two stored tables (same ``fingerprint``, other ``key``)."""

    fingerprint: str
    name: str
    owner: str | None
    created_at: str
    n_strokes: int
    participants: tuple[str, ...]
    schema_name: str | None = None  # the file name of the schema it was uploaded with (--schema), when known
    schema_sha: str = ""  # SHA-256 of its schema's canonical JSON (of the empty text without a schema)

    @property
    def key(self) -> str:
        """What names it in the library: its strokes and its schema (:func:`nnfb.store.table_key`)."""
        return f"{self.fingerprint}:{self.schema_sha}"

    @property
    def has_schema(self) -> bool:
        """Whether it was stored with a schema (units, ranges, frozen metrics)."""
        return self.schema_sha != _NO_SCHEMA_SHA

    def to_dict(self) -> dict[str, Any]:
        return {
            "key": self.key,
            "fingerprint": self.fingerprint,
            "name": self.name,
            "owner": self.owner,
            "created_at": self.created_at,
            "strokes": self.n_strokes,
            "participants": list(self.participants),
        }


@dataclass(frozen=True)
class SessionModel:
    """Which stored model a session was last reviewed with, and whether it is still stored.

    ``status`` is ``"none"`` (no model recorded), ``"stored"`` (``model`` can be loaded with
    :meth:`SessionStore.load_model`) or ``"gone"`` (recorded, but no longer stored — e.g. removed when a trainee
    it was trained on was erased). :attr:`message` says what to do, in words for an educator.
    """

    session_id: int
    model_hash: str | None
    model: StoredModel | None
    model_id: str | None  # also known when gone, from the session's feedback runs
    training_table: StoredTrainingTable | None  # the stored table a stored model was trained on, if still stored

    @property
    def status(self) -> str:
        if self.model_hash is None:
            return "none"
        return "stored" if self.model is not None else "gone"

    @property
    def message(self) -> str | None:
        """``None`` when the model is stored; else one sentence for the educator."""
        if self.status == "stored":
            return None
        if self.status == "none":
            return "No model is recorded for this session; choose a model or train one."
        # Gone: the model's row, and with it the fingerprint that named its training table, is deleted (erasing a
        # trainee removes the tables with their strokes too), so no stored table can be named here.
        which = f" ({self.model_id})" if self.model_id else ""
        return (
            f"The model this session was reviewed with{which} is no longer stored; retrain from its training data "
            "or choose another model."
        )


@dataclass(frozen=True)
class EditedChange:
    """One feature change an educator wrote themselves (original units)."""

    feature: str
    from_value: float
    to_value: float

    def to_dict(self) -> dict[str, Any]:
        return {"feature": self.feature, "from": self.from_value, "to": self.to_value}


@dataclass(frozen=True)
class Decision(DecisionFields):
    """An educator's decision on the suggestion for one stroke of a session: accept, reject or edit.

    The current decision of a stroke is its latest; older ones are its history. An ``edit`` holds the
    educator's own change and is the educator's advice, not the method's: :attr:`suggested_by` is
    ``"educator"`` for it (``method`` then says which method's suggestion was edited, if any).
    """

    id: int
    session_id: int
    position: int  # 0-based row of the stroke in the stored session
    stroke: str | None  # the stroke's id in the file, if it had a stroke column
    method: str | None
    action: str
    changes: tuple[EditedChange, ...]
    note: str | None
    educator: str | None  # None = the local install
    created_at: str

    def to_dict(self) -> dict[str, Any]:
        return self.decision_record(("id", "session_id", "position"), "created_at")


@dataclass(frozen=True)
class AuditEntry:
    """One audit row: who (``None`` = the local install), when, what action, on which object, with details."""

    id: int
    at: str
    educator: str | None
    action: str
    object: str | None
    detail: dict[str, Any] = field(compare=False)

    def to_dict(self) -> dict[str, Any]:
        return {
            "id": self.id,
            "at": self.at,
            "educator": self.educator,
            "action": self.action,
            "object": self.object,
            "detail": self.detail,
        }


@dataclass(frozen=True)
class Account:
    """An educator known to the library: a local account (with a password) or one from an identity provider."""

    username: str
    display_name: str | None
    role: str
    created_at: str | None
    local: bool  # has a password stored here

    def to_dict(self) -> dict[str, Any]:
        return {
            "username": self.username,
            "display_name": self.display_name,
            "role": self.role,
            "created_at": self.created_at,
            "local": self.local,
        }


@dataclass(frozen=True)
class ErasureReport:
    """What :meth:`SessionStore.erase_trainee` removed (counts only: the report holds none of the trainee's data)."""

    sessions: int
    runs: int
    decisions: int
    tables_rewritten: int
    tables_removed: int
    models_deleted: int
    sessions_unlinked: int  # other sessions reviewed with a deleted model: their model is now "gone"

    def to_dict(self) -> dict[str, Any]:
        return {
            "sessions": self.sessions,
            "runs": self.runs,
            "decisions": self.decisions,
            "tables_rewritten": self.tables_rewritten,
            "tables_removed": self.tables_removed,
            "models_deleted": self.models_deleted,
            "sessions_unlinked": self.sessions_unlinked,
        }
