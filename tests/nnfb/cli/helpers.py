"""What several command-line test modules build the same way."""

from __future__ import annotations

from pathlib import Path


def on_session(command: str, model: object, session: object, *options: object) -> list[str]:
    """The arguments of ``command --model MODEL --session SESSION *options`` (every one as text): the form of
    ``feedback`` and ``report`` on a saved model."""
    return [command, "--model", str(model), "--session", str(session), *(str(o) for o in options)]


def trained_model(folder: Path, train: Path) -> Path:
    """The bundle ``python -m nnfb train`` makes of ``train`` with a small network (32 hidden units), in
    ``folder/model``: the model a module's command-line tests share."""
    from nnfb.cli import main

    assert main(["train", "--data", str(train), "--out", str(folder / "model"), "--hidden-size", "32"]) == 0
    return folder / "model"
