"""Trained model bundles kept in the library by content, and the model each session was reviewed with.

A bundle directory's files are stored as they are (``model_files``: name, bytes, SHA-256); nothing is ever
unpickled here. The bundle's ``hash`` (:func:`bundle_hash`) is the SHA-256 of its ``manifest.json`` (bundle
format 2, whose manifest lists every other file's hash) or, for a bundle without a manifest (format 1), of the
canonical JSON of ``{name: sha256}`` of its files. A bundle is validated by :class:`~nnfb.bundle.ModelBundle`
(from a copy of exactly the bytes being stored) before it is stored, and every file is checked against its stored
SHA-256 whenever it is read back: the library is the trust root for the bundles it stores.
"""

from __future__ import annotations

import hashlib
import json
import os
import shutil
import sqlite3
import tempfile
from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

from nnfb.errors import BundleError, InputError
from nnfb.store.access import Actor, owner_of, select_owned
from nnfb.store.base import StoreBase
from nnfb.store.records import SessionModel, StoredModel, StoredTrainingTable
from nnfb.store.tables import TablesPart, pick_model_table, select_tables
from nnfb.text import quote

if TYPE_CHECKING:
    from nnfb.bundle import ModelBundle

MANIFEST_FILE = "manifest.json"
METADATA_FILE = "metadata.json"
MAX_BUNDLE_FILES = 32
MAX_BUNDLE_BYTES = 512 * 1024 * 1024


class ModelNotStoredError(BundleError):
    """The model asked for is not (or no longer) stored in the library, or the actor may not use it."""


def bundle_hash(files: dict[str, bytes]) -> str:
    """The content hash a bundle is stored under: SHA-256 of ``manifest.json`` if it has one (format 2), else of
    the canonical JSON (sorted keys, no spaces) of ``{name: sha256}`` of all its files (format 1)."""
    if MANIFEST_FILE in files:
        return hashlib.sha256(files[MANIFEST_FILE]).hexdigest()
    listing = {name: hashlib.sha256(content).hexdigest() for name, content in files.items()}
    return hashlib.sha256(json.dumps(listing, sort_keys=True, separators=(",", ":")).encode()).hexdigest()


def read_bundle_files(directory: str | os.PathLike[str]) -> dict[str, bytes]:
    """The files of a bundle directory, by name; :class:`BundleError` for anything that is not a flat folder of
    regular files holding ``metadata.json`` (links and sub-folders are refused, not followed)."""
    folder = Path(directory)
    where = quote(str(folder))
    if not folder.is_dir():
        raise BundleError(
            f"Model directory {where} does not exist or is not a folder; give the directory "
            "'python -m nnfb train' wrote."
        )
    if not (folder / METADATA_FILE).is_file():
        raise BundleError(
            f"{where} is not an nnfb model bundle (no {METADATA_FILE}); train one with 'python -m nnfb train'."
        )
    files: dict[str, bytes] = {}
    total = 0
    for entry in sorted(folder.iterdir()):
        if entry.is_symlink() or not entry.is_file():
            raise BundleError(
                f"{where} holds {quote(entry.name)}, which is a link or a folder; a model bundle is "
                "a folder of plain files. Save the bundle again."
            )
        if len(files) >= MAX_BUNDLE_FILES:
            raise BundleError(f"{where} holds more than {MAX_BUNDLE_FILES} files; it is not a model bundle.")
        try:
            content = entry.read_bytes()
        except OSError as err:
            raise BundleError(f"{quote(str(entry))} cannot be read ({err.strerror or err}).") from err
        total += len(content)
        if total > MAX_BUNDLE_BYTES:
            raise BundleError(f"{where} is larger than {MAX_BUNDLE_BYTES // 2**20} MiB; it is not a model bundle.")
        files[entry.name] = content
    return files


def write_bundle_files(files: dict[str, bytes], directory: Path) -> None:
    for name, content in files.items():
        (directory / name).write_bytes(content)


def _load_bundle(files: dict[str, bytes], name: str) -> ModelBundle:
    """A :class:`ModelBundle` from these bytes, already checked against the hashes the library keeps (the library is
    the trust root, so no installation's signature is needed); the loader's messages name the bundle ``name``."""
    from nnfb.bundle import ModelBundle

    return ModelBundle.from_files(files, where=name)


_MODEL_COLUMNS = (
    "m.hash AS hash, m.model_id AS model_id, m.owner AS owner, m.created_at AS created_at, "
    "m.training_fingerprint AS training_fingerprint, m.metadata_json AS metadata"
)


def select_models(
    conn: sqlite3.Connection, actor: Actor | None, where: str = "", params: Sequence[Any] = ()
) -> list[StoredModel]:
    """Models ``actor`` may use matching ``where`` (SQL on ``models m``, starting with AND), newest first."""
    out = []
    for r in select_owned(conn, actor, "model", _MODEL_COLUMNS, where, params):
        files = conn.execute(
            "SELECT name, sha256, length(content) FROM model_files WHERE model_hash = ? ORDER BY name", (r["hash"],)
        ).fetchall()
        listing = tuple((n, h, int(b)) for n, h, b in files)
        out.append(StoredModel(**{**r, "files": listing, "metadata": json.loads(r["metadata"] or "{}")}))
    return out


def require_model(conn: sqlite3.Connection, path: Path, model_hash: str, actor: Actor | None) -> StoredModel:
    """The stored model ``model_hash`` ``actor`` may use; :class:`ModelNotStoredError` otherwise."""
    found = select_models(conn, actor, "AND m.hash = ?", [str(model_hash)])
    if not found:
        raise ModelNotStoredError(
            f"There is no stored model {quote(model_hash)} in {quote(str(path))}; store the "
            "bundle first, or choose another model."
        )
    return found[0]


class ModelsPart(TablesPart, StoreBase):
    """Storing bundles, reading them back checked, and each session's model (see :class:`SessionStore`)."""

    def store_model(
        self, directory: str | os.PathLike[str], *, training_fingerprint: str | None = None, actor: Actor | None = None
    ) -> StoredModel:
        """Store the bundle in ``directory`` (every file, by content) after checking that it loads; returns it.

        ``training_fingerprint``: the :attr:`StrokeTable.fingerprint` of its training table (default: the
        bundle's ``training.data_fingerprint``, if recorded). Storing a bundle that is stored already changes
        nothing but gives the actor the use of it. Writes one ``store_model`` audit row.
        """
        from nnfb.bundle import ModelBundle  # torch: imported only when a model is actually stored or loaded

        files = read_bundle_files(directory)
        bundle = ModelBundle.load(Path(directory))  # BundleError (corrupt, tampered, other version): nothing stored
        if read_bundle_files(directory) != files:
            raise BundleError(f"{quote(str(directory))} changed while it was being stored; store it again.")
        try:
            metadata = json.loads(files[METADATA_FILE].decode("utf-8"))
        except (UnicodeDecodeError, json.JSONDecodeError) as err:  # the loader accepted it, so this is a bug
            raise BundleError(f"{quote(str(directory))}: {METADATA_FILE} is not JSON ({err}).") from err
        training = metadata.get("training", {}) if isinstance(metadata, dict) else {}
        fingerprint = training_fingerprint or training.get("data_fingerprint")
        digest = bundle_hash(files)
        with self._write() as conn:
            exists = conn.execute("SELECT 1 FROM models WHERE hash = ?", (digest,)).fetchone()
            if exists is None:
                conn.execute(
                    "INSERT INTO models (hash, model_id, owner, created_at, training_fingerprint, "
                    "metadata_json) VALUES (?, ?, ?, ?, ?, ?)",
                    (
                        digest,
                        bundle.model_id,
                        owner_of(actor),
                        self._now(),
                        fingerprint,
                        json.dumps(metadata, allow_nan=False),
                    ),
                )
                conn.executemany(
                    "INSERT INTO model_files (model_hash, name, content, sha256) VALUES (?, ?, ?, ?)",
                    [(digest, name, content, hashlib.sha256(content).hexdigest()) for name, content in files.items()],
                )
            self._audit(
                conn,
                actor,
                "store_model",
                f"model:{digest}",
                {"model_id": bundle.model_id, "files": len(files), "bytes": sum(map(len, files.values()))},
            )
            return require_model(conn, self.path, digest, actor)

    def list_models(self, *, actor: Actor | None = None) -> list[StoredModel]:
        """The stored models ``actor`` may use, newest first."""
        with self._connect() as conn:
            return select_models(conn, actor)

    def get_model(self, model_hash: str, *, actor: Actor | None = None) -> StoredModel:
        """The stored model ``model_hash``; :class:`ModelNotStoredError` if ``actor`` has none by that hash."""
        with self._connect() as conn:
            return require_model(conn, self.path, model_hash, actor)

    def find_model(self, model_id: str, *, actor: Actor | None = None) -> StoredModel | None:
        """The newest stored model with this ``model_id`` (:attr:`ModelBundle.model_id`), or ``None``."""
        with self._connect() as conn:
            found = select_models(conn, actor, "AND m.model_id = ?", [str(model_id)])
        return found[0] if found else None

    def model_files(self, model_hash: str, *, actor: Actor | None = None) -> dict[str, bytes]:
        """The stored bundle's files by name, each checked against its stored SHA-256 (and the set against the
        bundle's hash); :class:`BundleError` naming the file on any mismatch."""
        with self._connect() as conn:
            info = require_model(conn, self.path, model_hash, actor)
            rows = conn.execute(
                "SELECT name, content, sha256 FROM model_files WHERE model_hash = ? ORDER BY name", (info.hash,)
            ).fetchall()
        files: dict[str, bytes] = {}
        for name, content, digest in rows:
            if hashlib.sha256(content).hexdigest() != digest:
                raise BundleError(
                    f"The stored model {info.hash[:12]} in {quote(str(self.path))} is corrupt: "
                    f"{quote(name)} does not match the hash recorded when it was stored; store the "
                    "bundle again or retrain."
                )
            files[name] = bytes(content)
        if METADATA_FILE not in files or bundle_hash(files) != info.hash:
            raise BundleError(
                f"The stored model {info.hash[:12]} in {quote(str(self.path))} is corrupt: its files "
                "do not match the hash it was stored under; store the bundle again or retrain."
            )
        return files

    def extract_model(self, model_hash: str, directory: str | os.PathLike[str], *, actor: Actor | None = None) -> Path:
        """Write the stored bundle (checked) as a new folder ``directory`` (written next to it under a temporary
        name, then renamed into place); an existing ``directory`` is refused."""
        target = Path(directory)
        if target.exists() or target.is_symlink():
            raise InputError(f"{quote(str(target))} exists already; give a new folder name for the model.")
        files = self.model_files(model_hash, actor=actor)
        target.parent.mkdir(parents=True, exist_ok=True)
        tmp = Path(tempfile.mkdtemp(prefix=f".{target.name}.", dir=target.parent))
        try:
            write_bundle_files(files, tmp)
            os.rename(tmp, target)
        except OSError as err:
            shutil.rmtree(tmp, ignore_errors=True)
            raise InputError(f"Cannot write the model to {quote(str(target))} ({err.strerror or err}).") from err
        return target

    def load_model(self, model_hash: str, *, actor: Actor | None = None) -> ModelBundle:
        """The stored bundle as a :class:`~nnfb.bundle.ModelBundle` (files checked, then loaded by the bundle's
        own loader); :class:`ModelNotStoredError` when it is not stored (see :meth:`session_model`)."""
        files = self.model_files(model_hash, actor=actor)
        return _load_bundle(files, f"the stored model {str(model_hash)[:12]}")

    # -- the model a session was reviewed with ----------------------------------------------------------------

    def set_session_model(self, session_id: int, model_hash: str | None, *, actor: Actor | None = None) -> None:
        """Record the stored model ``model_hash`` as the one the session is reviewed with (``None`` forgets it)."""
        with self._write() as conn:
            info = self._session(conn, session_id, actor)
            if model_hash is not None:
                require_model(conn, self.path, model_hash, actor)
            conn.execute("UPDATE sessions SET model_hash = ? WHERE id = ?", (model_hash, info.id))

    def session_model(self, session_id: int, *, actor: Actor | None = None) -> SessionModel:
        """The model the session was last reviewed with: stored, gone (with what to do), or none recorded."""
        with self._connect() as conn:
            info = self._session(conn, session_id, actor)
            if info.model_hash is None:
                return SessionModel(info.id, None, None, None, None)
            found = select_models(conn, actor, "AND m.hash = ?", [info.model_hash])
            model = found[0] if found else None
            model_id = model.model_id if model else None
            if model_id is None:
                row = conn.execute(
                    "SELECT model_id FROM feedback_runs WHERE model_hash = ? ORDER BY id DESC LIMIT 1",
                    (info.model_hash,),
                ).fetchone()
                model_id = row[0] if row and row[0] else None
        table = None if model is None else self._model_table(model, actor)
        return SessionModel(info.id, info.model_hash, model, model_id, table)

    def model_training_table(self, model_hash: str, *, actor: Actor | None = None) -> StoredTrainingTable | None:
        """The stored training table the stored model ``model_hash`` was trained on: of the tables with its
        training fingerprint, the only one, else the one with the model's schema (:func:`pick_model_table`), else
        ``None``; :class:`ModelNotStoredError` when ``actor`` has no model by that hash."""
        with self._connect() as conn:
            model = require_model(conn, self.path, model_hash, actor)
        return self._model_table(model, actor)

    def _model_table(self, model: StoredModel, actor: Actor | None) -> StoredTrainingTable | None:
        if not model.training_fingerprint:
            return None
        with self._connect() as conn:
            candidates = select_tables(conn, actor, "AND t.fingerprint = ?", [model.training_fingerprint])
            schemas = dict(
                conn.execute(
                    "SELECT table_key, schema_json FROM training_tables WHERE fingerprint = ?",
                    (model.training_fingerprint,),
                ).fetchall()
            )
        return pick_model_table(candidates, model.metadata, schemas)
