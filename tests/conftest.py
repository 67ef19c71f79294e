"""Shared fixtures: small, fast, seeded data and models for the whole suite."""

from __future__ import annotations

import os
import shutil
from collections.abc import Callable
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from filelock import FileLock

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


def cli_files(folder: Path, table: StrokeTable, session_rows: int) -> tuple[Path, Path]:
    """``folder/train.csv`` (``table`` as it is) and ``folder/session.csv`` (its first ``session_rows`` strokes
    without their labels): the command line's inputs."""
    train, session = folder / "train.csv", folder / "session.csv"
    table.frame.to_csv(train, index=False)
    table.frame.drop(columns=["label"]).iloc[:session_rows].to_csv(session, index=False)
    return train, session


def run_cli(capsys, *argv: object) -> tuple[int, str, str]:
    """``python -m nnfb *argv`` in this process (:func:`nnfb.cli.main`): (exit code, standard output, standard
    error). What is about the process itself (start-up, imports, signals, a closed standard output) runs
    ``python -m nnfb`` instead."""
    from nnfb.cli import main

    capsys.readouterr()
    code = main([str(a) for a in argv])
    out, err = capsys.readouterr()
    return code, out, err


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


def shared_tmp(tmp_path_factory) -> Path:
    """A folder of this run that every xdist worker shares (the workers' base temps are its children)."""
    base = tmp_path_factory.getbasetemp()
    return base.parent if os.environ.get("PYTEST_XDIST_WORKER") else base


def built_once(tmp_path_factory, name: str, build: Callable[[Path], object]) -> Path:
    """The folder ``name`` in :func:`shared_tmp`, filled by ``build(folder)`` by the first worker that asks for it;
    the others wait for it (a file lock) and use it as it is."""
    folder = shared_tmp(tmp_path_factory) / name
    with FileLock(f"{folder}.lock"):
        done = folder / ".built"
        if not done.exists():
            folder.mkdir(parents=True, exist_ok=True)
            build(folder)
            done.touch()
    return folder


def sample_model_cache(tmp_path_factory, rows: int, into: Path) -> Path:
    """``into``, made a dashboard model cache (``NNFB_MODEL_CACHE``) that holds the models the dashboard trains on
    its default sample table with ``NNFB_APP_TRAIN_ROWS=rows`` (trained once per run, for every worker; each
    caller gets a copy of its own to write in). Tests that are not about the cold start give it to the app, which
    then loads its models instead of training them; ``tests/app/test_pages.py`` and
    ``tests/nnfb/test_model_cache.py`` check that the cache is written and read."""
    from nnfb import load_or_train, load_strokes
    from ui.config import DEFAULT_TRAINING, SAMPLE_DIR, model_kinds

    def build(folder: Path) -> None:
        table = load_strokes(SAMPLE_DIR / DEFAULT_TRAINING, require_labels=True)
        load_or_train(table, folder, limit=rows, random_state=0, kinds=model_kinds())

    seeded = built_once(tmp_path_factory, f"models-{rows}", build)
    shutil.copytree(seeded, into, ignore=shutil.ignore_patterns(".built"))
    return into


@pytest.fixture(scope="session", autouse=True)
def _isolated_signing_key(tmp_path_factory):
    """Bundles saved by tests are signed with a key of their own, never the user's (~/.config/nnfb/secret.key);
    one key for the run, so a bundle one worker saves loads in another (and in the servers they start)."""
    yield from _environment("NNFB_SECRET_FILE", str(shared_tmp(tmp_path_factory) / "signing" / "secret.key"))


CHEAP_SCRYPT = {
    "n": 2**4,
    "r": 1,
    "p": 1,
}  # a password hash in milliseconds (tests/nnfb/test_accounts.py checks the real cost)


@pytest.fixture
def fast_hashing(monkeypatch):
    """Password hashes in milliseconds (the stored hash records its cost, so verifying follows it)."""
    import nnfb.accounts

    monkeypatch.setattr(nnfb.accounts, "SCRYPT_COST", nnfb.accounts.ScryptCost(**CHEAP_SCRYPT))


@pytest.fixture(scope="session")
def browser():
    """One headless Chromium for every test of this worker that needs one (the browser walks, the report's print
    checks), started on first use; each test opens contexts of its own. Skips where Chromium or Playwright is
    missing."""
    from tests.browser.dashboard import CHROMIUM, CHROMIUM_ARGS

    if not CHROMIUM.exists():
        pytest.skip(f"Chromium is not installed at {CHROMIUM} (sudo apt-get install -y chromium)")
    sync_api = pytest.importorskip("playwright.sync_api", reason="the playwright Python package is not installed")
    with sync_api.sync_playwright() as playwright:
        chromium = playwright.chromium.launch(executable_path=str(CHROMIUM), args=CHROMIUM_ARGS)
        yield chromium
        chromium.close()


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


# The slowest tests first, so that with ``-n auto`` they do not become the run's tail: the browser walks (each a
# server, a Chromium and this process), then the AppTests of the pages, then the rest, each in collection order.
_FIRST = ("tests/browser/", "tests/app/")


def pytest_collection_modifyitems(config, items):
    def rank(item) -> int:
        path = Path(str(item.path)).resolve().relative_to(ROOT).as_posix()
        return next((i for i, prefix in enumerate(_FIRST) if path.startswith(prefix)), len(_FIRST))

    items.sort(key=rank)  # stable: each module's tests stay together and in order
