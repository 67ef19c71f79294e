"""train_bundle's progress callback: what it hears, and that listening changes nothing."""

from __future__ import annotations

import io

from nnfb import train_bundle
from nnfb.cli.train import _TrainingBars
from tests.conftest import make_table

PARAMS = {"nn": {"hidden_size": 16, "max_epochs": 25}, "forest": {"n_estimators": 5}}


def test_progress_hears_every_epoch_and_the_forest_and_changes_nothing():
    table = make_table(600, seed=3)
    heard: list[tuple[str, int, int]] = []
    listened = train_bundle(
        table, kinds=("nn", "forest"), params=PARAMS, random_state=1, progress=lambda *event: heard.append(event)
    )
    quiet = train_bundle(table, kinds=("nn", "forest"), params=PARAMS, random_state=1)
    epochs = [(done, total) for kind, done, total in heard if kind == "nn"]
    assert epochs == [(n, 25) for n in range(1, listened.model("nn").n_epochs + 1)]
    assert [(done, total) for kind, done, total in heard if kind == "forest"] == [(0, 1), (1, 1)]
    assert listened.model_id == quiet.model_id
    for name in ("nn.npz", "forest.npz"):  # the same weights and trees (metadata differs only in its timing)
        assert listened.files()[name] == quiet.files()[name]


def test_bars_only_on_a_terminal(monkeypatch):
    class Terminal(io.StringIO):
        def isatty(self) -> bool:
            return True

    shown = Terminal()
    monkeypatch.setattr("sys.stderr", shown)
    with _TrainingBars() as bars:
        for epoch in range(1, 4):
            bars.update("nn", epoch, 10)
        bars.update("forest", 0, 1)
        bars.update("forest", 1, 1)
    text = shown.getvalue()
    assert "training the network" in text and "3/10" in text
    assert "training the random forest" in text and "1/1" in text

    piped = io.StringIO()  # not a terminal: nothing at all
    monkeypatch.setattr("sys.stderr", piped)
    with _TrainingBars() as bars:
        bars.update("nn", 1, 10)
    assert piped.getvalue() == "" and not bars.bars
