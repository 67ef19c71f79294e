"""Fuzzing the loader: random bytes and random tables either load into a consistent table or raise InputError.

Nothing else may escape ``load_strokes`` — no IndexError, KeyError, UnicodeError, csv.Error or pandas error — and
a table that loads must be usable as is: finite float64 features, labels in {0, 1}, one-line warnings.
The budget is fixed (``derandomize=True``, bounded ``max_examples``) so CI runs the same cases every time.
"""

from __future__ import annotations

import csv
import io

import numpy as np
import pandas as pd
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from nnfb.data import ID_COLUMNS, LABEL_COLUMN, StrokeTable, load_strokes, validate_frame
from nnfb.errors import InputError
from nnfb.schema import FeatureSpec, Schema

FUZZ = settings(
    derandomize=True,
    max_examples=250,
    deadline=None,
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large],
    database=None,
)

HOSTILE_NAMES = [
    "label",
    "Label",
    " LABEL ",
    "participant",
    "Participant",
    "session",
    "stroke",
    "time",
    "TIME",
    "drill_force",
    "drill_speed",
    "",
    " ",
    "=cmd|' /C calc'!A0",
    "+1",
    "@SUM(A1)",
    "-2",
    "a,b",
    'say "hi"',
    "line\nbreak",
    "tab\there",
    "semi;colon",
    "pipe|x",
    "nul\x00",
    "\ufeffbom",
    "ünïcödé",
    "🙂",
    "x" * 300,
    "<script>alert(1)</script>",
    "{0}",
    "%s",
    "\\",
    "nan",
    "None",
    "1",
    "0.5",
]
NUMBER_TEXT = [
    "0",
    "-0",
    "1",
    "0.5",
    ".5",
    "5.",
    "1e3",
    "1E-3",
    "-1.5e+10",
    "1e308",
    "-1.7e308",
    "1e999",
    "-1e999",
    "inf",
    "-inf",
    "Infinity",
    "nan",
    "NaN",
    "NA",
    "n/a",
    "null",
    "None",
    "",
    " ",
    "0,5",
    "1,234,5",
    "0x10",
    "1_000",
    "١٢",
    "∞",
    "True",
    "false",
    "12abc",
    "9" * 400,
    "-",
    "+",
    ".",
    "e5",
    "1e",
    "--1",
]
LABEL_TEXT = ["expert", "novice", "Expert", " NOVICE ", "1", "0", "1.0", "0.0", "2", "", "beginner", "nan", "E"]


def cells() -> st.SearchStrategy[str]:
    return st.one_of(
        st.sampled_from(NUMBER_TEXT),
        st.sampled_from(LABEL_TEXT),
        st.floats(allow_nan=True, allow_infinity=True).map(repr),
        st.integers(min_value=-(10**30), max_value=10**30).map(str),
        st.text(max_size=12),
    )


CELLS = cells()  # built once: a strategy is validated on first use, and a new one per row or column cost that each time


@st.composite
def tables(draw) -> tuple[bytes, dict]:
    """CSV bytes of a random table (hostile names and cells, any delimiter, line end and encoding) + load options."""
    n_cols = draw(st.integers(1, 7))
    names = draw(
        st.lists(st.one_of(st.sampled_from(HOSTILE_NAMES), st.text(max_size=10)), min_size=n_cols, max_size=n_cols)
    )
    n_rows = draw(st.integers(0, 8))
    ragged = draw(st.booleans()) and draw(st.integers(0, 9)) == 0
    row = st.lists(CELLS, min_size=n_cols if not ragged else 0, max_size=n_cols if not ragged else n_cols + 2)
    rows = [draw(row) for _ in range(n_rows)]
    delimiter = draw(st.sampled_from([",", ",", ";", "\t", "|", ":"]))
    buffer = io.StringIO()
    writer = csv.writer(
        buffer,
        delimiter=delimiter,
        lineterminator=draw(st.sampled_from(["\n", "\r\n", "\r"])),
        quoting=draw(st.sampled_from([csv.QUOTE_MINIMAL, csv.QUOTE_ALL, csv.QUOTE_NONNUMERIC])),
    )
    writer.writerow(names)
    for row in rows:
        writer.writerow(row)
    if draw(st.booleans()):
        buffer.write(draw(st.sampled_from(["\n\n", '"', "\x00", ",,,\n", "\ufeff"])))
    encoding = draw(st.sampled_from(["utf-8", "utf-8", "utf-8-sig", "utf-16", "latin-1"]))
    data = buffer.getvalue().encode(encoding, errors="replace")
    options = draw(
        st.fixed_dictionaries(
            {
                "require_labels": st.booleans(),
                "features": st.one_of(
                    st.none(), st.lists(st.sampled_from(names + ["drill_force"]), max_size=3, unique=True)
                ),
                "schema": st.one_of(st.none(), st.just("bounded")),
            }
        )
    )
    if options["schema"] == "bounded":
        bounded = [n.strip() for n in names if n.strip()] or ["drill_force"]
        try:
            options["schema"] = Schema(tuple(FeatureSpec(n, lower=-1.0, upper=1.0) for n in dict.fromkeys(bounded)))
        except InputError:
            options["schema"] = None
    return data, options


def check_loaded(table: StrokeTable, require_labels: bool) -> None:
    assert isinstance(table, StrokeTable)
    X = table.X
    assert len(table) > 0
    assert X.dtype == np.float64 and X.shape == (len(table), len(table.feature_names))
    assert np.isfinite(X).all()
    assert len(set(table.feature_names)) == len(table.feature_names)
    assert not set(table.feature_names) & {*ID_COLUMNS, LABEL_COLUMN}
    if table.labels is not None:
        assert table.labels.shape == (len(table),) and set(np.unique(table.labels)) <= {0, 1}
        assert set(table.frame[LABEL_COLUMN]) <= {"expert", "novice"}
    else:
        assert not require_labels
    for warning in table.warnings:
        assert isinstance(warning, str) and "\n" not in warning
    assert len(table.stroke_ids()) == len(table)
    assert len(table.subset([0]).X) == 1


def check_error(err: InputError) -> None:
    message = str(err)
    assert message and "\n" not in message and "\r" not in message, repr(message)


@FUZZ
@given(st.binary(max_size=600))
def test_random_bytes_load_or_raise_input_error(data: bytes) -> None:
    try:
        table = load_strokes(data, name="fuzz.csv")
    except InputError as err:
        check_error(err)
        return
    check_loaded(table, require_labels=False)


@FUZZ
@given(st.binary(max_size=200), st.sampled_from([b"a,b\n", b"label,x\n", b"x;y;label\n", b"\xef\xbb\xbfa\tb\n"]))
def test_random_bytes_after_a_header(body: bytes, header: bytes) -> None:
    try:
        table = load_strokes(header + body, name="fuzz.csv")
    except InputError as err:
        check_error(err)
        return
    check_loaded(table, require_labels=False)


@settings(FUZZ, max_examples=400)
@given(tables())
def test_random_tables_load_or_raise_input_error(case: tuple[bytes, dict]) -> None:
    data, options = case
    try:
        table = load_strokes(data, name="fuzz.csv", **options)
    except InputError as err:
        check_error(err)
        return
    check_loaded(table, options["require_labels"])
    if options["features"] is not None:
        assert table.feature_names == tuple(f.strip() for f in options["features"])  # names are stripped


@st.composite
def frames(draw):
    """A DataFrame as a Python caller might build one: mixed object cells, None, NaN, bools, non-string names."""
    n_cols = draw(st.integers(1, 5))
    names = draw(
        st.lists(
            st.one_of(st.sampled_from(HOSTILE_NAMES), st.integers(-3, 3), st.text(max_size=6)),
            min_size=n_cols,
            max_size=n_cols,
        )
    )
    n_rows = draw(st.integers(0, 6))
    cell = st.one_of(CELLS, st.none(), st.booleans(), st.floats(), st.integers(-(10**400), 10**400))
    column = st.lists(cell, min_size=n_rows, max_size=n_rows)
    columns = {}
    for i, _ in enumerate(names):
        columns[i] = draw(column)
    frame = pd.DataFrame(columns, dtype=object) if n_rows else pd.DataFrame({i: [] for i in columns})
    frame.columns = names
    if draw(st.booleans()):
        frame = frame.infer_objects()
    return frame


@settings(FUZZ, max_examples=300)
@given(frames(), st.booleans())
def test_random_frames_validate_or_raise_input_error(frame, require_labels: bool) -> None:
    try:
        table = validate_frame(frame, name="frame", require_labels=require_labels)
    except InputError as err:
        check_error(err)
        return
    check_loaded(table, require_labels)
