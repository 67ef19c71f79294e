"""ui.context: a context with a session under review is a ReviewContext, the type every part that reads the
session takes."""

from __future__ import annotations

from dataclasses import fields, replace

import pytest

from nnfb import validate_frame
from tests.ui.contexts import synthetic_context
from ui.context import AppContext, ReviewContext, refreshed, with_session


@pytest.fixture(scope="module")
def bare(small_table, small_bundle) -> AppContext:
    return synthetic_context(
        small_table,
        small_bundle,
        seed=3,
        methods=("rr",),
        session=None,
        no_session="Choose a session.",
        warnings=("a warning",),
    )


def test_with_session_keeps_every_other_field_and_applies_the_changes(bare, small_table):
    session = validate_frame(small_table.frame.iloc[:20], name="twenty.csv", features=small_table.feature_names)
    ctx = with_session(bare, session, session_key=session.fingerprint, library_id=7)
    assert type(ctx) is ReviewContext and not isinstance(bare, ReviewContext)
    assert ctx.session is session and ctx.session_key == session.fingerprint and ctx.library_id == 7
    kept = {f.name for f in fields(AppContext)} - {"session", "session_key", "library_id"}
    assert all(getattr(ctx, name) is getattr(bare, name) for name in kept)


def test_a_review_context_stays_one_when_its_settings_are_refreshed_or_replaced(bare, small_table):
    ctx = with_session(bare, small_table)
    assert type(replace(ctx, seed=4)) is ReviewContext
    refreshed_ctx, _ = refreshed(ctx)
    assert type(refreshed_ctx) is ReviewContext and refreshed_ctx.session is small_table


def test_the_training_labels_are_the_training_table_s(bare, small_table):
    assert bare.training_labels is small_table.labels
    with pytest.raises(ValueError, match="has no labels"):
        _ = replace(bare, training=replace(small_table, labels=None)).training_labels
