"""Bad and hostile input at the library's entry points (catalogue: tests/nnfb/bad_inputs; the command line's half
is tests/nnfb/cli/test_bad_input.py).

Every catalogued file either raises :class:`InputError` (a :class:`BundleError` for model folders) whose one-line
message names the file, what is wrong, where and how to fix it — checked with ``match=`` — or loads into a
consistent table, with the catalogued warning. Nothing a user hands in is unpickled.
"""

from __future__ import annotations

import io
import re

import numpy as np
import pytest

from nnfb.bundle import ModelBundle, train_bundle
from nnfb.constraints import FeedbackSettings
from nnfb.data import DEFAULT_MAX_BYTES, load_strokes
from nnfb.errors import BundleError, InputError
from nnfb.feedback import generate_feedback
from nnfb.schema import Schema
from tests.nnfb.bad_inputs import (
    BUNDLES,
    BY_ID,
    FEATURES,
    PICKLE_MARKER,
    SCHEMAS,
    make_bundle_variant,
    session_frame,
    to_csv,
)
from tests.nnfb.bad_inputs.harness import *  # noqa: F403 (the shared fixtures, for pytest to find here)
from tests.nnfb.bad_inputs.harness import SESSIONS, SMALL_NN, TRAINING, assert_one_line_message

# -- the library: sessions -------------------------------------------------------------------------------------


@pytest.mark.parametrize("case", SESSIONS, ids=lambda c: c.id)
def test_library_session(case, bundle, clean_session):
    name = f"{case.id}.csv"
    if not case.loads:
        with pytest.raises(InputError, match=case.error) as info:
            load_strokes(case.make(), name=name, features=bundle.feature_names, schema=bundle.schema)
        assert type(info.value) is InputError
        assert_one_line_message(info.value, name)
        return
    table = load_strokes(case.make(), name=name, features=bundle.feature_names, schema=bundle.schema)
    assert table.feature_names == bundle.feature_names
    assert len(table) == len(clean_session)
    assert np.isfinite(table.X).all() and table.X.dtype == np.float64
    if case.warning:
        assert any(re.search(case.warning, w) for w in table.warnings), table.warnings
    else:
        assert table.warnings == ()
    if case.id != "out_of_bounds":  # every other loadable variant holds exactly the clean session's numbers
        np.testing.assert_allclose(table.X, clean_session.X)
    run = generate_feedback(bundle, table, methods=("nnfb",))
    assert len(run.results) == len(table)


def test_out_of_bounds_session_searches_from_the_clipped_stroke(bundle):
    table = load_strokes(
        BY_ID["out_of_bounds"].make(), name="oob.csv", features=bundle.feature_names, schema=bundle.schema
    )
    j = bundle.feature_names.index("drill_force")
    lower, upper = bundle.schema["drill_force"].lower, bundle.schema["drill_force"].upper
    assert table.X[1, j] == 9.5 and table.X[4, j] == -0.5  # kept as recorded
    run = generate_feedback(bundle, table, methods=("nnfb",), only_novice=False)
    for result in run.results:
        for change in result.changes:
            spec = bundle.schema[change.feature]
            assert spec.lower - 1e-9 <= change.to_value <= spec.upper + 1e-9, change
    # A suggestion on the out-of-range feature lands inside the range, i.e. the search started from the clip.
    moved = [c for r in run.results if r.row in (1, 4) for c in r.changes if c.feature == "drill_force"]
    assert all(lower <= c.to_value <= upper for c in moved)


def test_a_table_loaded_without_the_models_features_is_refused_by_feedback(bundle):
    table = load_strokes(to_csv(session_frame().drop(columns="duration")), name="other.csv")
    with pytest.raises(
        InputError,
        match=r"'other\.csv' does not match the model: column 'duration' is missing; the "
        r"model expects features 'stroke_length', ",
    ):
        generate_feedback(bundle, table)


def test_hostile_ids_are_kept_as_text(bundle):
    table = load_strokes(
        BY_ID["hostile_ids"].make(), name="ids.csv", features=bundle.feature_names, schema=bundle.schema
    )
    assert table.column_or_none("participant")[0] == '=HYPERLINK("http://evil.example","x")'
    assert table.stroke_ids()[2] == "@SUM(1+1)*cmd|' /C calc'!A0"


# -- the library: training tables ------------------------------------------------------------------------------


@pytest.mark.parametrize("case", TRAINING, ids=lambda c: c.id)
def test_library_training(case):
    name = f"{case.id}.csv"
    if case.error and case.stage == "load":
        with pytest.raises(InputError, match=case.error) as info:
            load_strokes(case.make(), name=name, require_labels=True)
        assert_one_line_message(info.value, name)
        return
    table = load_strokes(case.make(), name=name, require_labels=True)
    if case.error:
        with pytest.raises(InputError, match=case.error) as info:
            train_bundle(table, kinds=("nn",), params=SMALL_NN)
        assert_one_line_message(info.value, name)
        return
    trained = train_bundle(table, kinds=("nn",), params=SMALL_NN)
    if case.warning:
        assert any(re.search(case.warning, w) for w in trained.warnings), trained.warnings


def test_a_constant_feature_is_frozen_with_a_warning():
    table = load_strokes(BY_ID["train_constant_feature"].make(), name="c.csv", require_labels=True)
    trained = train_bundle(table, kinds=("nn",), params=SMALL_NN)
    assert len(trained.warnings) == 1 and "straightness" in trained.warnings[0] and "frozen" in trained.warnings[0]
    mutable = trained.constraints(FeedbackSettings()).mutable
    assert not mutable[FEATURES.index("straightness")] and mutable.sum() == len(FEATURES) - 1


# -- the library: size limit, paths, streams -------------------------------------------------------------------


def test_size_limit_bytes_stream_and_path(tmp_path):
    data = to_csv(session_frame())
    pattern = rf"'big\.csv' is {len(data)} bytes, over the 100 bytes limit; split it into smaller files"
    with pytest.raises(InputError, match=pattern):
        load_strokes(data, name="big.csv", max_bytes=100)
    with pytest.raises(InputError, match=r"'big\.csv' is over the 100 bytes limit; split it"):
        load_strokes(io.BytesIO(data), name="big.csv", max_bytes=100)
    (tmp_path / "big.csv").write_bytes(data)
    with pytest.raises(InputError, match=pattern):
        load_strokes(tmp_path / "big.csv", max_bytes=100)
    assert len(load_strokes(data, max_bytes=len(data))) == 12


def test_a_stream_is_read_no_further_than_the_limit():
    class Counting(io.BytesIO):
        asked: list[int] = []

        def read(self, size=-1):
            self.asked.append(size)
            return super().read(size)

    stream = Counting(b"a,b\n" + b"1,2\n" * 10_000)
    stream.name = "upload.csv"
    with pytest.raises(InputError, match=r"'upload\.csv' is over the 1000 bytes limit"):
        load_strokes(stream, max_bytes=1000)
    assert stream.asked == [1001]


def test_an_upload_that_knows_its_size_is_refused_unread():
    class Upload(io.BytesIO):
        name, size = "session.csv", 5_000_000

        def read(self, size=-1):
            raise AssertionError("read before the size check")

    with pytest.raises(InputError, match=r"'session\.csv' is 4\.8 MiB, over the 1\.0 MiB limit"):
        load_strokes(Upload(), max_bytes=2**20)


def test_a_file_over_the_default_limit_is_refused_before_reading(tmp_path):
    path = tmp_path / "huge.csv"
    with path.open("wb") as handle:  # sparse: no disk space, no time
        handle.truncate(DEFAULT_MAX_BYTES + 1)
    with pytest.raises(InputError, match=r"'huge\.csv' is 200\.0 MiB, over the 200\.0 MiB limit"):
        load_strokes(path)


@pytest.mark.parametrize(
    ("make_path", "pattern"),
    [
        (lambda d: d / "nope.csv", r"File '.*nope\.csv' does not exist; check the path"),
        (lambda d: d, r"is a folder, not a CSV file; give the path of the file"),
    ],
    ids=["missing_file", "folder"],
)
def test_paths_that_are_not_files(tmp_path, make_path, pattern):
    with pytest.raises(InputError, match=pattern):
        load_strokes(make_path(tmp_path))


def test_a_text_stream_loads_like_bytes(clean_session, bundle):
    text = to_csv(session_frame()).decode()
    table = load_strokes(io.StringIO(text), features=bundle.feature_names)
    np.testing.assert_allclose(table.X, clean_session.X)


# -- the library: model bundles --------------------------------------------------------------------------------


@pytest.mark.parametrize("case", BUNDLES, ids=lambda c: c.id)
def test_library_bundle(case, bundle_dir, other_bundle_dir, tmp_path):
    target = make_bundle_variant(bundle_dir, case, tmp_path / case.id, other_bundle_dir)
    with pytest.raises(BundleError, match=case.error) as info:
        ModelBundle.load(target)
    assert "\n" not in str(info.value)
    assert not PICKLE_MARKER.exists()


def test_a_file_in_place_of_the_bundle_folder(bundle_dir):
    with pytest.raises(BundleError, match=r"metadata\.json' is a file; give the model directory"):
        ModelBundle.load(bundle_dir / "metadata.json")


def test_the_intact_bundle_still_loads(bundle_dir, bundle):
    loaded = ModelBundle.load(bundle_dir)
    assert loaded.feature_names == bundle.feature_names


# -- schema files ----------------------------------------------------------------------------------------------


@pytest.mark.parametrize("case", SCHEMAS, ids=lambda c: c.id)
def test_library_schema(case, tmp_path):
    path = tmp_path / f"{case.id}.json"
    path.write_bytes(case.text)
    with pytest.raises(InputError, match=case.error) as info:
        Schema.load(path)
    assert "\n" not in str(info.value)
