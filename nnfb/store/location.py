"""Where the session library lives (``--db PATH``, else ``$NNFB_DB``, else the user's data folder) and how long it
keeps deleted sessions (``$NNFB_RETENTION_DAYS``, default 30 days)."""

from __future__ import annotations

import os
from pathlib import Path

from nnfb.errors import InputError
from nnfb.text import quote

DB_ENV = "NNFB_DB"
RETENTION_ENV = "NNFB_RETENTION_DAYS"
DEFAULT_RETENTION_DAYS = 30


def default_db_path() -> Path:
    """``$XDG_DATA_HOME/nnfb/sessions.db``, or ``~/.local/share/nnfb/sessions.db`` when XDG_DATA_HOME is unset."""
    base = os.environ.get("XDG_DATA_HOME", "").strip()
    root = Path(base) if base else Path.home() / ".local" / "share"
    return root / "nnfb" / "sessions.db"


def resolve_db_path(explicit: str | os.PathLike[str] | None = None) -> Path:
    """The database file to use: ``explicit`` if given, else ``$NNFB_DB``, else :func:`default_db_path`."""
    if explicit is not None and str(explicit).strip():
        return Path(explicit).expanduser()
    env = os.environ.get(DB_ENV, "").strip()
    return Path(env).expanduser() if env else default_db_path()


def retention_days() -> int:
    """Days a deleted session stays restorable: ``$NNFB_RETENTION_DAYS`` (0-36500), else 30."""
    text = os.environ.get(RETENTION_ENV, "").strip()
    if not text:
        return DEFAULT_RETENTION_DAYS
    if not text.isdigit() or int(text) > 36_500:
        raise InputError(
            f"{RETENTION_ENV}={quote(text)} is not a whole number of days from 0 to 36500; set it "
            f"to e.g. 30, or unset it for the default ({DEFAULT_RETENTION_DAYS})."
        )
    return int(text)
