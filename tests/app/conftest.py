"""The environment every AppTest of the dashboard runs in (the helpers are in ``tests/app/apptest.py``).

The models train on a seeded 2,500 strokes of the sample data (``NNFB_APP_TRAIN_ROWS``) and are cached for the
whole process. The on-disk model cache (``NNFB_MODEL_CACHE``) of each module is a copy of one that already holds
the sample models (trained once per run, :func:`tests.conftest.sample_model_cache`), so a test that forgets the
in-memory caches ("a restart") loads them rather than training them again, as a restarted server does; a test of
the cache itself gives the app a folder of its own.
"""

from __future__ import annotations

import os

import pytest

from tests.conftest import sample_model_cache

TRAIN_ROWS = "2500"


@pytest.fixture(scope="module", autouse=True)
def app_environment(tmp_path_factory):
    """A small training subset and a model cache of the module's own, restored after the module (other variables
    are the tests')."""
    models = sample_model_cache(tmp_path_factory, int(TRAIN_ROWS), tmp_path_factory.mktemp("app") / "models")
    saved = {k: os.environ.get(k) for k in ("NNFB_APP_TRAIN_ROWS", "NNFB_MODEL_CACHE", "NNFB_DB")}
    os.environ["NNFB_APP_TRAIN_ROWS"] = TRAIN_ROWS
    os.environ["NNFB_MODEL_CACHE"] = str(models)
    yield
    for key, value in saved.items():
        if value is None:
            os.environ.pop(key, None)
        else:
            os.environ[key] = value
