"""ui.cache: the cached paths to the library give the library's answers, keyed by everything that changes them."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from nnfb import NOVICE_THRESHOLD, InputError, generate_feedback, validate_frame
from nnfb.evaluation import DEFAULT_LAMBDAS
from tests.ui.contexts import synthetic_context
from ui.cache import feedback_for, lambda_curve_data, novice_rows, sample_session, session_probabilities
from ui.config import SESSIONS_DIR
from ui.context import AppContext


@pytest.fixture(scope="module")
def ctx(small_table, small_bundle) -> AppContext:
    session = validate_frame(small_table.frame.iloc[:40], name="forty.csv", features=small_table.feature_names)
    return synthetic_context(
        small_table,
        small_bundle,
        seed=0,
        methods=("exhaustive",),
        session=session,
        session_key=session.fingerprint,
    )


def test_feedback_is_the_library_s_merged_in_the_order_asked(ctx):
    rows = novice_rows(ctx)[:3].tolist()
    run = feedback_for(ctx, ["exhaustive", "nnfb"], rows=rows)
    assert [r.method for r in run.results] == ["exhaustive"] * len(rows) + ["nnfb"] * len(rows)
    assert run.settings["methods"] == ["exhaustive", "nnfb"] and "nnfb" in run.settings["method_params"]
    direct = generate_feedback(
        ctx.bundle,
        ctx.session,
        methods=["nnfb"],
        settings=ctx.settings,
        method_params=ctx.method_params,
        rows=rows,
        random_state=ctx.seed,
    )
    assert [r.message for r in run.results[len(rows) :]] == [r.message for r in direct.results]


def test_a_new_lambda_gives_nnfb_s_answer_for_that_lambda(ctx):
    rows = novice_rows(ctx)[:2].tolist()
    moved = replace(ctx, method_params={"nnfb": {"lam": 1.0, "eps": 0.2}})
    assert dict(feedback_for(ctx, "nnfb", rows=rows).results[0].params)["lam"] == 0.0
    assert dict(feedback_for(moved, "nnfb", rows=rows).results[0].params)["lam"] == 1.0


def test_novice_rows_use_the_threshold(ctx):
    p = session_probabilities(ctx)
    assert np.array_equal(novice_rows(ctx), np.flatnonzero(p < NOVICE_THRESHOLD))
    assert np.allclose(p, ctx.bundle.expert_probability(ctx.session.X))


def test_the_lambda_curve_covers_the_papers_grid(ctx):
    sweep = lambda_curve_data(ctx, novice_rows(ctx).tolist())
    assert list(sweep["lam"]) == list(DEFAULT_LAMBDAS)


def test_a_sample_session_is_read_against_the_model(small_bundle):
    table = sample_session(SESSIONS_DIR / "novice13_session1.csv", small_bundle)
    assert table.feature_names == small_bundle.feature_names and len(table) == 320
    with pytest.raises(InputError, match="is missing"):
        sample_session(SESSIONS_DIR / "novice13_session1.csv", _bundle_with_feature(small_bundle, "pressure"))


def _bundle_with_feature(bundle, name):
    from nnfb import FeatureSpec, Schema

    schema = Schema([*bundle.schema.features, FeatureSpec(name)])
    return replace(bundle, schema=schema)


def test_the_same_strokes_under_another_schema_train_another_model(small_table):
    """The in-memory model is keyed as the disk cache keys a bundle (nnfb.model_cache.bundle_key): by the strokes
    and the schema; the same strokes with another schema file (other units, a metric marked not changeable) got
    the first schema's model."""
    from nnfb import FeatureSpec, Schema
    from ui.cache import trained_bundle

    table = small_table.subset(list(range(300)), name="schema-test.csv")
    specs = [FeatureSpec(n, unit="mm" if n == "stroke_length" else "") for n in table.feature_names]
    first = replace(table, schema=Schema(specs))
    frozen = [replace(s, mutable=False) if s.name == "drill_force" else replace(s, unit="cm") for s in specs]
    second = replace(table, schema=Schema(frozen))
    assert first.fingerprint == second.fingerprint  # the same strokes
    a = trained_bundle(first, None, 0, persist=False)
    b = trained_bundle(second, None, 0, persist=False)
    assert a.schema["stroke_length"].unit == "mm" and a.schema["drill_force"].mutable
    assert b.schema["stroke_length"].unit == "cm" and not b.schema["drill_force"].mutable
    assert trained_bundle(first, None, 0, persist=False) is a  # and each is kept
