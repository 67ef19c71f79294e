"""What several session-library test modules do the same way."""

from __future__ import annotations

from nnfb import FeedbackRun, FeedbackSettings, ModelBundle, generate_feedback
from nnfb.store import Actor, SessionStore


def nnfb_run(bundle: ModelBundle, store: SessionStore, session_id: int, actor: Actor | None = None) -> FeedbackRun:
    """The nnfb method's feedback (default settings, seed 0) on a stored session's strokes, ready for ``save_run``."""
    strokes = store.session_table(session_id, actor=actor)
    return generate_feedback(bundle, strokes, methods=["nnfb"], settings=FeedbackSettings.create(), random_state=0)
