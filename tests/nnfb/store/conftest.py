"""Helpers of the session-library tests: small session files, row counts, a database path in tmp_path."""

from __future__ import annotations

import sqlite3
from datetime import UTC, datetime, timedelta
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from tests.conftest import SAMPLE

SESSIONS = SAMPLE / "sessions"
NOVICE_FILES = [SESSIONS / f"novice13_session{i}.csv" for i in range(1, 5)]
FEATURES = ["stroke_length", "drill_speed", "acceleration", "duration", "straightness", "drill_force"]


def session_csv(seed: int, participants=("P1",), sessions=("S1",), n: int = 12, labels: bool = True) -> bytes:
    """A small session file; every (participant, session) pair gets ``n`` strokes with distinct values."""
    rng = np.random.default_rng(seed)
    rows = []
    for p in participants:
        for s in sessions:
            for i in range(n):
                row = {"participant": p, "session": s, "stroke": i + 1, "time": round(i * 0.7 + rng.random(), 3)}
                if labels:
                    row["label"] = "expert" if rng.random() < 0.4 else "novice"
                row.update({f: float(rng.uniform(0.1, 5.0)) for f in FEATURES})
                rows.append(row)
    return pd.DataFrame(rows).to_csv(index=False).encode()


def counts(db: Path) -> tuple[int, int, int, int]:
    with sqlite3.connect(db) as conn:
        return tuple(
            conn.execute(f"SELECT COUNT(*) FROM {t}").fetchone()[0]
            for t in ("trainees", "sessions", "strokes", "feedback_runs")
        )


@pytest.fixture
def db(tmp_path) -> Path:
    return tmp_path / "library" / "sessions.db"


class Clock:
    """A clock the test moves forward (``SessionStore(clock=...)``)."""

    def __init__(self, start: datetime | None = None) -> None:
        self.now = start or datetime(2025, 3, 1, 9, 0, tzinfo=UTC)

    def __call__(self) -> datetime:
        return self.now

    def advance(self, **delta: float) -> None:
        self.now += timedelta(**delta)


def rows_of(db: Path, table: str) -> int:
    with sqlite3.connect(db) as conn:
        return conn.execute(f"SELECT COUNT(*) FROM {table}").fetchone()[0]
