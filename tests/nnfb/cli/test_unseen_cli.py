"""The command line on stroke tables unlike the sample (``tests/nnfb/unseen_tables.py``), read as a user would."""

from __future__ import annotations

import json

import pytest

from tests.conftest import run_cli
from tests.nnfb import unseen_tables


@pytest.fixture(scope="module")
def files(tmp_path_factory):
    """Every unseen table on disk: name → (training CSV, session CSV)."""
    folder = tmp_path_factory.mktemp("unseen_cli")
    return {name: unseen_tables.write(build(), folder) for name, build in unseen_tables.ALL.items()}


def test_train_on_few_participants_says_how_the_accuracy_was_held_out(files, tmp_path, capsys):
    """4 participants, one expert: no participant can be held out whole, and the line must not claim one was
    (it printed 'strokes of participants not trained on ()')."""
    train, _ = files["imbalanced"]
    code, out, err = run_cli(capsys, "train", "--data", train, "--out", tmp_path / "model")
    assert code == 0, err
    line = next(line for line in out.splitlines() if line.startswith("Held-out accuracy"))
    assert "()" not in line and "not trained on" not in line
    assert "at random" in line and "fewer than 3 participants" in line


def test_train_on_enough_participants_names_them(files, tmp_path, capsys):
    train, _ = files["three"]
    code, out, err = run_cli(capsys, "train", "--data", train, "--out", tmp_path / "model")
    assert code == 0, err
    line = next(line for line in out.splitlines() if line.startswith("Held-out accuracy"))
    assert "participants not trained on (E" in line and "at random" not in line
