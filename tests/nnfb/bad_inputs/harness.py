"""Fixtures and assertions shared by the library and command-line halves of the bad-input tests
(``tests/nnfb/test_bad_input.py``, ``tests/nnfb/cli/test_bad_input.py``): ``from …harness import *`` brings a test
module the fixtures (pytest finds them by name in the module; imported one by one, each would be a redefinition where
a test asks for it); the other names are imported by name."""

from __future__ import annotations

import re
from pathlib import Path

import pytest
import torch

from nnfb.bundle import MODEL_KINDS, ModelBundle, train_bundle
from nnfb.data import load_strokes, validate_frame
from nnfb.text import quote
from tests.conftest import run_cli as cli  # noqa: F401 (the command-line half's runner)
from tests.nnfb.bad_inputs import CATALOGUE, PICKLE_MARKER, session_frame, to_csv, training_frame

# What ``from tests.nnfb.bad_inputs.harness import *`` brings: the fixtures.
__all__ = ["bundle", "bundle_dir", "clean_session", "no_pickle_marker", "one_torch_thread", "other_bundle_dir"]

SESSIONS = [c for c in CATALOGUE if c.role == "session"]
TRAINING = [c for c in CATALOGUE if c.role == "training"]
SMALL_NN = {"nn": {"hidden_size": 8, "max_epochs": 15}}


@pytest.fixture(scope="module", autouse=True)
def one_torch_thread():
    """These models and batches are tiny: on a busy 2-core machine a second torch thread only spins (~400x slower)."""
    previous = torch.get_num_threads()
    torch.set_num_threads(1)
    yield
    torch.set_num_threads(previous)


@pytest.fixture(scope="module", autouse=True)
def no_pickle_marker():
    """Fail the module if anything ever ran the hostile pickle's payload."""
    PICKLE_MARKER.unlink(missing_ok=True)
    yield
    assert not PICKLE_MARKER.exists(), "a hostile pickle was executed"


@pytest.fixture(scope="module")
def bundle() -> ModelBundle:
    table = validate_frame(training_frame(), name="train.csv", content_hash="bad-input-train")
    # Both kinds the dashboard trains, so the forest's file is attacked too.
    forest = {"forest": {"n_estimators": 5, "max_depth": 3}} if "forest" in MODEL_KINDS else {}
    return train_bundle(table, kinds=("nn", *forest), params={**SMALL_NN, **forest}, random_state=0)


@pytest.fixture(scope="module")
def bundle_dir(bundle: ModelBundle, tmp_path_factory) -> Path:
    return bundle.save(tmp_path_factory.mktemp("bad-input") / "model")


@pytest.fixture(scope="module")
def other_bundle_dir(tmp_path_factory) -> Path:
    """A second bundle with the same features, for the cases that swap files between bundles."""
    table = validate_frame(training_frame(seed=8), name="other.csv", content_hash="bad-input-other")
    forest = {"forest": {"n_estimators": 5, "max_depth": 3}}
    other = train_bundle(table, kinds=("nn", "forest"), params={**SMALL_NN, **forest}, random_state=1)
    return other.save(tmp_path_factory.mktemp("bad-input-other") / "model")


@pytest.fixture(scope="module")
def clean_session(bundle: ModelBundle):
    return load_strokes(to_csv(session_frame()), name="clean.csv", features=bundle.feature_names, schema=bundle.schema)


def write_case(directory: Path, case) -> Path:
    path = directory / f"{case.id}.csv"
    path.write_bytes(case.make())
    return path


def assert_one_line_message(err: BaseException, name: str) -> None:
    message = str(err)
    assert "\n" not in message and "\r" not in message, message
    assert quote(name) in message, f"message does not name the file: {message}"


def assert_cli_error(code: int, err: str, pattern: str) -> None:
    lines = err.splitlines()
    assert code == 2, err
    assert len(lines) == 1, lines
    assert lines[0].startswith("error: "), lines
    assert "Traceback" not in err
    assert re.search(pattern, lines[0]), (pattern, lines[0])
