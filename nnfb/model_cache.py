"""Models kept on disk between runs: train a bundle once, load it on the next start.

The dashboard trains its models on the sample data at every server start unless they are kept; a bundle trained
on a table is saved under a folder named after the table's :attr:`~nnfb.data.StrokeTable.fingerprint`, its
schema, the training options and the code that trained it, and loaded from there the next time::

    folder = model_cache_dir()            # $NNFB_MODEL_CACHE, ~/.cache/nnfb/models, or None ("off")
    bundle = load_or_train(table, folder, limit=10_000, random_state=0, kinds=("nn", "forest"))

A saved bundle is reused only by the code that trained it: any change to the model, scaling, integrity or bundle
modules gives a new folder (:func:`code_fingerprint`). A damaged or foreign folder is trained over, never trusted:
loading goes through :meth:`ModelBundle.load`, which checks the signature, every file's hash and every value, so
a folder edited by hand, or signed by another installation, is retrained. Each bundle is written to a temporary
folder next to its place and renamed into place (:func:`nnfb.bundle.storage.write_folder`), so a reader never
sees half a bundle.
"""

from __future__ import annotations

import hashlib
import json
import os
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np

from nnfb.bundle import MODEL_KINDS, ModelBundle, train_bundle
from nnfb.bundle.storage import write_folder
from nnfb.bundle.training import effective_schema, schema_identity
from nnfb.data import StrokeTable
from nnfb.errors import BundleError

CACHE_ENV = "NNFB_MODEL_CACHE"
_OFF = ("off", "0", "no", "false")
_PACKAGE = Path(__file__).resolve().parent


def model_cache_dir(environ: Mapping[str, str] | None = None) -> Path | None:
    """Where trained bundles are kept: ``$NNFB_MODEL_CACHE``, else ``~/.cache/nnfb/models``; ``None`` if "off".

    >>> model_cache_dir({"NNFB_MODEL_CACHE": "off"}) is None
    True
    """
    text = (os.environ if environ is None else environ).get(CACHE_ENV, "").strip()
    if text.lower() in _OFF:
        return None
    return Path(text).expanduser() if text else Path.home() / ".cache" / "nnfb" / "models"


def code_fingerprint() -> str:
    """A short hash of the code that trains, scales and saves models (``nnfb/models``, ``nnfb/bundle``, scaling and
    integrity)."""
    digest = hashlib.sha256()
    paths = (
        sorted((_PACKAGE / "models").rglob("*.py"))
        + sorted((_PACKAGE / "bundle").rglob("*.py"))
        + [_PACKAGE / "scaling.py", _PACKAGE / "integrity.py", _PACKAGE / "shift.py"]
    )
    for path in paths:
        if path.is_file():
            digest.update(path.relative_to(_PACKAGE).as_posix().encode())
            digest.update(path.read_bytes())
    return digest.hexdigest()[:12]


def training_subset(
    table: StrokeTable, limit: int | None, random_state: int, *, name: str | None = None
) -> StrokeTable:
    """``table`` itself, or a seeded random ``limit`` of its strokes (in table order) when it has more, named
    ``name`` (default: ``"<table> (<limit> of <n> strokes)"``)."""
    if limit is None or len(table) <= limit:
        return table
    rng = np.random.default_rng(random_state)
    rows = np.sort(rng.choice(len(table), size=limit, replace=False))
    return table.subset(rows, name=name or f"{table.name} ({limit:,} of {len(table):,} strokes)")


def schema_key(table: StrokeTable) -> str:
    """A hash of ``table``'s schema (its canonical JSON; the empty text for a table without one): with the
    fingerprint, what names the table a model is trained from (:func:`bundle_key`, the dashboard's caches)."""
    schema = "" if table.schema is None else json.dumps(table.schema.to_dict(), sort_keys=True)
    return hashlib.sha256(schema.encode()).hexdigest()


def trained_schema(table: StrokeTable, limit: int | None, random_state: int) -> dict[str, Any]:
    """The schema of the bundle trained on (a seeded ``limit`` subset of) ``table`` as its identity holds it
    (:func:`nnfb.bundle.training.schema_identity`), computed without training: a saved bundle whose metadata
    gives the same (:func:`nnfb.bundle.training.stored_schema_identity`) was trained with this schema."""
    return schema_identity(*effective_schema(training_subset(table, limit, random_state)))


def bundle_key(table: StrokeTable, limit: int | None, random_state: int, kinds: tuple[str, ...]) -> str:
    """The folder name of the bundle trained on ``table`` (its strokes and its schema: the same strokes with
    another schema file — other units, a metric marked not changeable — make another model) with these options by
    this code.

    The kinds count as a set, in the registry's order (:data:`~nnfb.bundle.MODEL_KINDS`), as
    :func:`~nnfb.bundle.train_bundle` trains them: ``("forest", "nn")`` is the bundle of ``("nn", "forest")``, one
    training and one folder. Kinds the registry does not know are kept after them, in the order given (training
    them fails all the same)."""
    known = [kind for kind in MODEL_KINDS if kind in kinds]
    ordered = known + [kind for kind in dict.fromkeys(kinds) if kind not in MODEL_KINDS]
    identity = (
        f"{table.fingerprint}:{schema_key(table)}:{limit}:{random_state}:{','.join(ordered)}:{code_fingerprint()}"
    )
    return hashlib.sha256(identity.encode()).hexdigest()[:20]


def load_or_train(
    table: StrokeTable,
    folder: Path | None,
    *,
    limit: int | None = None,
    random_state: int = 0,
    kinds: tuple[str, ...] = ("nn",),
) -> ModelBundle:
    """The bundle trained on (a ``limit`` subset of) ``table``: loaded from ``folder`` if saved there, else trained
    and saved. ``folder=None`` trains without reading or writing anything.

    A folder that cannot be written (read-only home) only costs the next start its training time: the bundle is
    returned all the same.
    """
    path = None if folder is None else folder / bundle_key(table, limit, random_state, kinds)
    if path is not None:
        try:
            return ModelBundle.load(path)
        except BundleError:
            pass  # not saved yet, damaged, or from other code: train and save it afresh
    subset = None if limit is None or len(table) <= limit else {"rows": limit, "seed": random_state}
    bundle = train_bundle(
        training_subset(table, limit, random_state), kinds=kinds, random_state=random_state, subset=subset
    )
    if path is not None:
        _save(bundle, path)
    return bundle


def _save(bundle: ModelBundle, path: Path) -> None:
    """Keep ``bundle`` at ``path``, replacing whatever is there (the cache owns its folders)."""
    try:
        files = bundle.files()  # signs with this installation's key (made on first use)
        write_folder(files, path, replace_any=True)
    except (OSError, BundleError):
        pass  # read-only, full, no key can be made, or another process renamed its copy in first: same model
