"""What several command-line test modules build the same way."""

from __future__ import annotations


def on_session(command: str, model: object, session: object, *options: object) -> list[str]:
    """The arguments of ``command --model MODEL --session SESSION *options`` (every one as text): the form of
    ``feedback`` and ``report`` on a saved model."""
    return [command, "--model", str(model), "--session", str(session), *(str(o) for o in options)]
