"""What the tests of ui/ share: a dashboard context on the small synthetic table and model."""

from __future__ import annotations

from typing import Any

from nnfb import FeedbackSettings
from ui.context import AppContext
from ui.model_source import ModelSource


def synthetic_context(small_table, small_bundle, *, seed: int, methods: tuple[str, ...], **fields: Any) -> AppContext:
    """The context the dashboard builds for a model trained on ``small_table`` (uploaded as synthetic.csv), C = 1,
    NNFB at λ 0 and ε 0.2; ``fields`` set the rest (``session=…``)."""
    return AppContext(
        bundle=small_bundle,
        training=small_table,
        settings=FeedbackSettings.create(max_changes=1),
        method_params={"nnfb": {"lam": 0.0, "eps": 0.2}},
        methods=methods,
        seed=seed,
        source_label="synthetic",
        model_source=ModelSource("upload", "synthetic.csv", None, seed),
        **fields,
    )
