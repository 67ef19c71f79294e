"""train_bundle's progress callback: what it hears, and that listening changes nothing."""

from __future__ import annotations

import io

from nnfb import train_bundle
from nnfb.cli.train import _TrainingBars
from tests.conftest import make_table

PARAMS = {"nn": {"hidden_size": 16, "max_epochs": 25}, "forest": {"n_estimators": 45}}


def test_progress_hears_every_epoch_and_the_forest_and_changes_nothing():
    table = make_table(600, seed=3)
    heard: list[tuple[str, int, int]] = []
    listened = train_bundle(
        table, kinds=("nn", "forest"), params=PARAMS, random_state=1, progress=lambda *event: heard.append(event)
    )
    quiet = train_bundle(table, kinds=("nn", "forest"), params=PARAMS, random_state=1)
    epochs = [(done, total) for kind, done, total in heard if kind == "nn"]
    assert epochs == [(n, 25) for n in range(1, listened.model("nn").n_epochs + 1)]
    trees = [(done, total) for kind, done, total in heard if kind == "forest"]  # grown in steps of 45 // 20 = 2
    assert trees == [(0, 45), *((n, 45) for n in range(2, 45, 2)), (45, 45)]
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
        bars.update("forest", 0, 120)
        bars.update("forest", 60, 120)
    text = shown.getvalue()
    assert "training the network" in text and "3/10" in text
    assert "training the random forest" in text and "60/120" in text

    piped = io.StringIO()  # not a terminal: nothing at all
    monkeypatch.setattr("sys.stderr", piped)
    with _TrainingBars() as bars:
        bars.update("nn", 1, 10)
    assert piped.getvalue() == "" and not bars.bars


def test_a_forest_grown_in_steps_is_the_forest_grown_at_once():
    """The forest's progress comes from growing it in steps (warm_start): it must be the same forest."""
    import numpy as np

    from nnfb.models.forest import RandomForestModel

    rng = np.random.default_rng(4)
    X = rng.random((800, 5))
    y = (X[:, 0] + 0.4 * rng.random(800) > 0.7).astype(int)
    heard: list[tuple[int, int]] = []
    stepped = RandomForestModel(n_estimators=37, random_state=9).fit(X, y, progress=lambda *e: heard.append(e))
    at_once = RandomForestModel(n_estimators=37, random_state=9).fit(X, y)
    assert heard[0] == (0, 37) and heard[-1] == (37, 37) and len(heard) > 10
    assert stepped.state().keys() == at_once.state().keys()
    for name, array in at_once.state().items():
        np.testing.assert_array_equal(stepped.state()[name], array, err_msg=name)
