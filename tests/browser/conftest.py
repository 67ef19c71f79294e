"""What the browser tests share: the screenshot folder and the dashboard's environment (its models pre-trained, a
library of its own); the one Chromium of each worker is ``tests/conftest.py``'s ``browser``.

Runs wherever Debian's Chromium is at /usr/bin/chromium (CI installs it); each module skips, with the reason,
elsewhere (:func:`tests.browser.dashboard.browser_api`).
"""

from __future__ import annotations

import os
from collections.abc import Callable, Iterator
from pathlib import Path

import pytest

from tests.browser.dashboard import ROOT, SHOTS_ENV, TRAIN_ROWS, running
from tests.conftest import sample_model_cache


@pytest.fixture(scope="session")
def shots(tmp_path_factory) -> Path:
    """Where the screenshots go: ``$NNFB_SCREENSHOTS_DIR`` if set, else a temporary folder (the tree stays clean)."""
    chosen = os.environ.get(SHOTS_ENV, "").strip()
    folder = Path(chosen) if chosen else tmp_path_factory.mktemp("screenshots")
    folder.mkdir(parents=True, exist_ok=True)
    return folder


@pytest.fixture(scope="session")
def app_env(tmp_path_factory) -> Callable[..., dict[str, str]]:
    """``app_env(folder, **more)``: the environment of a dashboard whose files live in ``folder``: the training
    subset of the browser tests, a model cache of its own that already holds the sample models (the servers load
    them instead of training: the cold start is tested in ``tests/app`` and ``tests/nnfb/test_model_cache.py``), a
    session library ``folder/sessions.db``, no login; ``more`` adds or replaces variables."""

    def env(folder: Path, **more: str) -> dict[str, str]:
        models = folder / "models"
        if not models.exists():
            sample_model_cache(tmp_path_factory, int(TRAIN_ROWS), models)
        out = {
            **os.environ,
            "PYTHONPATH": str(ROOT),
            "NNFB_APP_TRAIN_ROWS": TRAIN_ROWS,
            "NNFB_MODEL_CACHE": str(models),
            "NNFB_DB": str(folder / "sessions.db"),
            **more,
        }
        if "NNFB_LOGIN" not in more:
            out.pop("NNFB_LOGIN", None)
        return out

    return env


@pytest.fixture(scope="module")
def server(app_env, tmp_path_factory, request) -> Iterator[str]:
    """The URL of a dashboard shared by a module's tests (files in a folder named after the module, no login); a
    module that needs another set-up (accounts, a seeded library) declares its own ``server``."""
    folder = tmp_path_factory.mktemp(request.module.__name__.rsplit(".", 1)[-1])
    with running(app_env(folder), folder / "server.log") as url:
        yield url
