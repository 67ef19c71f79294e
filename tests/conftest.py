"""Shared fixtures: small, fast, seeded data and models for the whole suite."""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from nnfb.bundle import ModelBundle, train_bundle
from nnfb.data import StrokeTable, validate_frame

ROOT = Path(__file__).resolve().parents[1]
SAMPLE = ROOT / "sample_data"
FEATURES = ("stroke_length", "drill_speed", "acceleration", "duration", "straightness", "drill_force")


def make_table(n: int = 1200, seed: int = 0, n_participants: int = 8) -> StrokeTable:
    """A small labelled table with the sample's six features: experts press harder, stroke longer and straighter."""
    rng = np.random.default_rng(seed)
    participant = rng.integers(0, n_participants, n)
    expert = participant < n_participants // 2
    force = np.clip(rng.normal(np.where(expert, 0.55, 0.35), 0.12), 0.01, 1.5)
    speed = np.clip(rng.normal(np.where(expert, 40, 28), 8), 1, 120)
    duration = np.clip(rng.lognormal(np.log(0.4), 0.3, n), 0.05, 3)
    length = np.clip(speed * duration * rng.normal(1, 0.1, n), 0.1, 60)
    frame = pd.DataFrame(
        {
            "participant": [f"{'E' if e else 'N'}{p:02d}" for p, e in zip(participant, expert, strict=True)],
            "session": [f"S{p % 3 + 1}" for p in participant],
            "stroke": np.arange(1, n + 1),
            "time": np.round(np.arange(n) / 15.0, 3),
            "label": np.where(expert, "expert", "novice"),
            "stroke_length": length.round(3),
            "drill_speed": speed.round(3),
            "acceleration": np.clip(rng.normal(np.where(expert, 90, 140), 30), 0, 600).round(2),
            "duration": duration.round(3),
            "straightness": np.clip(rng.normal(np.where(expert, 0.9, 0.78), 0.06), 0, 1).round(3),
            "drill_force": force.round(3),
        }
    )
    return validate_frame(frame, name="synthetic.csv", content_hash=f"synthetic-{n}-{seed}")


def _environment(name: str, value: str):
    """Set an environment variable for the whole run (workers included), then put back what was there."""
    previous = os.environ.get(name)
    os.environ[name] = value
    yield
    if previous is None:
        os.environ.pop(name, None)
    else:
        os.environ[name] = previous


@pytest.fixture(scope="session", autouse=True)
def _isolated_session_library(tmp_path_factory):
    """The dashboard stores uploads in the session library: keep tests out of the user's real database."""
    yield from _environment("NNFB_DB", str(tmp_path_factory.mktemp("library") / "sessions.db"))


@pytest.fixture(scope="session", autouse=True)
def _isolated_signing_key(tmp_path_factory):
    """Bundles saved by tests are signed with a key of their own, never the user's (~/.config/nnfb/secret.key)."""
    yield from _environment("NNFB_SECRET_FILE", str(tmp_path_factory.mktemp("signing") / "secret.key"))


@pytest.fixture(scope="session")
def small_table() -> StrokeTable:
    return make_table()


@pytest.fixture(scope="session")
def small_bundle(small_table: StrokeTable) -> ModelBundle:
    return train_bundle(
        small_table, kinds=("nn",), params={"nn": {"hidden_size": 32, "max_epochs": 40}}, random_state=0
    )


@pytest.fixture(scope="session")
def saved_bundle(small_bundle: ModelBundle, tmp_path_factory) -> Path:
    return small_bundle.save(tmp_path_factory.mktemp("bundle") / "model")
