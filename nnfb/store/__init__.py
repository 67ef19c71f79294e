"""The session library: every imported session, its strokes, feedback runs and educator decisions, the models and
training tables they were reviewed with, the educators who own them, and an audit of every change — one SQLite file.

A :class:`SessionStore` wraps one database file (standard-library :mod:`sqlite3`, no server). Promises:

* **Location.** :func:`resolve_db_path` picks the file: an explicit path (``--db PATH``), else the environment
  variable ``NNFB_DB``, else ``$XDG_DATA_HOME/nnfb/sessions.db`` (``~/.local/share/nnfb/sessions.db``). The file
  and its folder are created on first use. A file that is read-only, damaged or not a library gives one line.
* **Versioned schema.** ``PRAGMA user_version`` holds the schema version; :data:`MIGRATIONS` upgrades a database
  one version at a time, from an empty file (version 0) upward, each step in its own transaction. A database of a
  newer version, or an SQLite file that is not a session library, is refused with an :class:`InputError`.
* **Owners.** Every method that reads or changes sessions takes ``actor`` (:class:`Actor`, or ``None`` for the
  single-user install without login): an educator sees only what it owns, an administrator everything, and
  nothing tells one educator what another has stored (:mod:`nnfb.store.access`).
* **Atomic, idempotent import.** One import is one ``BEGIN IMMEDIATE … COMMIT`` transaction: if anything fails
  half-way, nothing of it is stored. A session whose strokes the importing educator already holds (same
  :attr:`~nnfb.data.StrokeTable.fingerprint`, whatever the line endings, quoting or trailing whitespace) is not
  stored again; the result names the stored one.
* **Several writers.** WAL journal mode and a 30 s busy timeout let several threads and processes (two browser
  tabs, the dashboard and the command line) import at the same time without losing a write. Every method opens
  its own short-lived connection, so a store object may be shared between threads.
* **One file, several sessions.** A stroke table is split into one stored session per (``participant``,
  ``session``) pair, in the order they first appear; each stored session belongs to the trainee named by its
  ``participant`` value (or to ``trainee=`` when the file has no participant column, else to no trainee). A file
  without a ``session`` column gives one session per participant, named after the file.
* **Exact rebuild.** Strokes keep every feature in original units (a JSON array per stroke, feature names on the
  session, so any feature set fits), the id columns and the label; :meth:`SessionStore.session_table` rebuilds the
  :class:`~nnfb.data.StrokeTable` with the same values. A feedback run keeps its methods, settings, method
  parameters, model id and version, seed and every result, so :meth:`SessionStore.load_run` returns a
  :class:`~nnfb.results.FeedbackRun` equal to the one saved.
* **Models and training tables** are stored by content and checked when read back (``models``, ``tables``); a
  training table by its strokes and its schema (:func:`table_key`: the same strokes under another schema are
  another table); each session remembers the model it was reviewed with (:meth:`SessionStore.session_model`).
* **Decisions, audit, recoverable delete, erasure, accounts**: ``decisions``, ``audit``, ``lifecycle``,
  ``accounts`` (password hashing in :mod:`nnfb.accounts`).

WAL needs a local file system (not a network share); keep the database on a local disk.

Layout: ``location`` (which file), ``connection`` (opening it, transactions, file errors), ``migrations`` (the
schema), ``records`` (what the store returns), ``rows`` and ``runs`` (tables and feedback runs to rows and back),
``access`` (actors and what they see), ``base`` (shared by the parts), the parts ``lifecycle``, ``models``,
``tables``, ``decisions``, ``accounts``, ``audit``, ``files`` (atomic writes and output checks), and
``session_store`` (the :class:`SessionStore` made of them).
"""

from nnfb.store.access import AccessDenied, Actor
from nnfb.store.connection import BUSY_TIMEOUT_MS
from nnfb.store.decisions import decisions_csv
from nnfb.store.location import DB_ENV, RETENTION_ENV, default_db_path, resolve_db_path
from nnfb.store.migrations import APPLICATION_ID, MIGRATIONS, SCHEMA_VERSION
from nnfb.store.models import ModelNotStoredError, bundle_hash
from nnfb.store.records import (
    Account,
    AuditEntry,
    Decision,
    EditedChange,
    ErasureReport,
    ImportResult,
    SessionModel,
    StoredModel,
    StoredRun,
    StoredSession,
    StoredTrainingTable,
)
from nnfb.store.rows import date_from_name
from nnfb.store.session_store import SessionStore
from nnfb.store.tables import table_key, trained_on

__all__ = [
    "APPLICATION_ID",
    "AccessDenied",
    "BUSY_TIMEOUT_MS",
    "DB_ENV",
    "MIGRATIONS",
    "RETENTION_ENV",
    "SCHEMA_VERSION",
    "Account",
    "Actor",
    "AuditEntry",
    "Decision",
    "EditedChange",
    "ErasureReport",
    "ImportResult",
    "ModelNotStoredError",
    "SessionModel",
    "SessionStore",
    "StoredModel",
    "StoredRun",
    "StoredSession",
    "StoredTrainingTable",
    "bundle_hash",
    "date_from_name",
    "decisions_csv",
    "default_db_path",
    "resolve_db_path",
    "table_key",
    "trained_on",
]
