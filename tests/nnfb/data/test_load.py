"""Loading stroke tables: the happy paths, the limits, and the streamed reading (the catalogue of bad input is in
tests/nnfb/test_bad_input.py)."""

from __future__ import annotations

import hashlib
import os
import threading

import numpy as np
import pandas as pd
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import nnfb.data.load
import nnfb.data.parse
import nnfb.data.source
from nnfb.data import check_training_table, load_strokes, validate_frame
from nnfb.errors import InputError
from nnfb.limits import MAX_COLUMNS, MAX_VALUE
from nnfb.schema import Schema
from nnfb.text import quote
from tests.conftest import FEATURES, SAMPLE


def test_sample_training_table_loads_with_its_schema():
    table = load_strokes(SAMPLE / "tympanotomy.csv", require_labels=True)
    assert table.feature_names == FEATURES
    assert table.schema is not None and table.schema["drill_force"].unit == "N"
    assert set(np.unique(table.labels)) == {0, 1}
    assert table.id_columns == ("participant", "session", "stroke", "time")
    check_training_table(table)


def test_any_feature_names_and_counts_work():
    csv = "label,Alpha Beta,γ,x3\nexpert,1,2,3\nnovice,4,5,6\n"
    table = load_strokes(csv.encode(), name="odd.csv")
    assert table.feature_names == ("Alpha Beta", "γ", "x3")
    np.testing.assert_array_equal(table.X, [[1, 2, 3], [4, 5, 6]])


@pytest.mark.parametrize("spelling", ["Expert", " EXPERT ", "1", "1.0"])
def test_label_spellings(spelling):
    table = load_strokes(f"label,f\n{spelling},1\nnovice,2\n".encode())
    assert table.labels.tolist() == [1, 0]


def test_session_without_labels_and_with_extra_columns(small_bundle):
    csv = "stroke,notes," + ",".join(small_bundle.feature_names) + "\n1,hi," + ",".join(["1"] * 6) + "\n"
    table = load_strokes(csv.encode(), features=small_bundle.feature_names)
    assert not table.has_labels
    assert any("notes" in w for w in table.warnings)


def test_semicolon_file_with_decimal_commas_loads():
    table = load_strokes(b"label;force\nexpert;0,25\nnovice;1,5\n")
    np.testing.assert_allclose(table.X.ravel(), [0.25, 1.5])


def test_schema_round_trip(tmp_path):
    schema = Schema.load(SAMPLE / "schema.json")
    schema.save(tmp_path / "s.json")
    assert Schema.load(tmp_path / "s.json") == schema


def test_one_class_only_is_refused():
    table = load_strokes(("label,f\n" + "expert,1\n" * 30).encode(), name="one.csv")
    with pytest.raises(InputError, match="every stroke is labelled expert"):
        check_training_table(table)


# -- limits and the streamed, chunked reading (issue 15: linear, bounded loading) -------------------------------


def wide_csv(n_columns: int) -> bytes:
    names = ["label", *(f"f{i}" for i in range(n_columns - 1))]
    rows = [
        ",".join(["expert" if r % 2 else "novice", *(str(r + i % 7) for i in range(n_columns - 1))]) for r in range(3)
    ]
    return ("\n".join([",".join(names), *rows]) + "\n").encode()


def test_a_table_of_exactly_the_column_limit_loads_and_one_more_is_refused():
    table = load_strokes(wide_csv(MAX_COLUMNS), name="wide.csv")
    assert len(table.feature_names) == MAX_COLUMNS - 1 and table.X.shape == (3, MAX_COLUMNS - 1)
    with pytest.raises(InputError, match=r"'wider\.csv' has 10,001 columns, more than the 10,000 nnfb reads"):
        load_strokes(wide_csv(MAX_COLUMNS + 1), name="wider.csv")
    frame = pd.DataFrame(np.zeros((2, MAX_COLUMNS + 1)), columns=[f"c{i}" for i in range(MAX_COLUMNS + 1)])
    with pytest.raises(InputError, match=r"has 10,001 columns, more than the 10,000 nnfb reads"):
        validate_frame(frame, name="frame")


def test_numbers_up_to_the_float32_range_load_and_beyond_are_refused():
    assert load_strokes(f"label,f\nexpert,{MAX_VALUE!r}\nnovice,-1\n".encode()).X.max() == MAX_VALUE
    with pytest.raises(InputError, match=r"column 'f' has 1 infinite or too large value, first on line 3"):
        load_strokes(b"label,f\nexpert,1\nnovice,-3.5e38\n")


def loaded_or_error(data: bytes, **options):
    try:
        table = load_strokes(data, name="t.csv", **options)
    except InputError as err:
        return str(err)
    return (table.frame, table.warnings, table.fingerprint)


def same(a, b) -> None:
    if isinstance(a, str) or isinstance(b, str):
        assert a == b
    else:
        pd.testing.assert_frame_equal(a[0], b[0])
        assert a[1:] == b[1:]


CELLS = st.sampled_from(
    [
        "1",
        "2.5",
        "-0",
        "",
        "x",
        "é",
        "ü",
        "🙂",
        "nan",
        "1e39",
        '"a,b"',
        '"q\nq"',
        "expert",
        "novice",
        "N01",
        "  ",
        "\x00",
    ]
)


@st.composite
def csv_bytes(draw) -> bytes:
    n_columns = draw(st.integers(1, 4))
    header = draw(
        st.sampled_from([["label", "f1", "f2", "f3"], ["participant", "stroke", "f", "g"], ["f", "g", "h", "i"]])
    )[:n_columns]
    rows = [
        [draw(CELLS) for _ in range(n_columns + draw(st.sampled_from([0, 0, 0, 0, 1])))]
        for _ in range(draw(st.integers(0, 12)))
    ]
    end = draw(st.sampled_from(["\n", "\r\n", "\r"]))
    text = end.join([",".join(header), *(",".join(r) for r in rows)]) + draw(st.sampled_from(["", end]))
    data = text.encode("utf-8")
    if draw(st.booleans()):  # a byte that is not UTF-8, somewhere
        at = draw(st.integers(0, len(data)))
        data = data[:at] + b"\xff" + data[at:]
    return data


@settings(max_examples=250, derandomize=True, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(csv_bytes(), st.integers(1, 9), st.integers(1, 12))
def test_block_and_chunk_boundaries_change_nothing(data, block, cells):
    """The text is decoded a block at a time and rows converted a chunk at a time: with tiny blocks (multibyte
    characters and CRLF cut in two) and tiny chunks (problems counted across chunks) the table, the warnings and
    every message (line numbers, counts) are those of one block and one chunk."""
    whole = loaded_or_error(data)
    with pytest.MonkeyPatch.context() as patch:
        patch.setattr(nnfb.data.source, "_BLOCK", block)
        patch.setattr(nnfb.data.parse, "_CHUNK_CELLS", cells)
        same(loaded_or_error(data), whole)


def test_problems_are_counted_over_every_chunk_and_the_first_is_named(monkeypatch):
    monkeypatch.setattr(nnfb.data.parse, "_CHUNK_CELLS", 4)
    rows = [f"{'expert' if i % 2 else 'novice'},{i}" for i in range(40)]
    rows[17], rows[30] = "novice,fast", "expert,slow"
    with pytest.raises(
        InputError,
        match=r"column 'f' has text 'fast' on line 19 where a number is expected "
        r"\(2 such cells\)",
    ):
        load_strokes(("label,f\n" + "\n".join(rows)).encode(), name="t.csv")


def test_a_pipe_is_read_once(tmp_path, small_table):
    """A path that is a pipe (``--session /dev/stdin``, ``<(...)``) cannot be read twice: it is read into memory."""
    fifo = tmp_path / "strokes.csv"
    os.mkfifo(fifo)
    data = small_table.frame.iloc[:50].to_csv(index=False).encode()

    def feed():
        with open(fifo, "wb") as handle:
            handle.write(data)

    writer = threading.Thread(target=feed)
    writer.start()
    table = load_strokes(fifo, require_labels=True)
    writer.join(timeout=30)
    assert len(table) == 50 and table.content_hash == hashlib.sha256(data).hexdigest()


def test_a_file_that_changes_while_it_is_read_is_refused(tmp_path, monkeypatch, small_table):
    path = tmp_path / "growing.csv"
    small_table.frame.iloc[:30].to_csv(path, index=False)
    checked = nnfb.data.load._inspect

    def inspect_then_append(source):
        result = checked(source)
        with open(path, "a") as handle:  # the simulator appends a stroke between the two passes
            handle.write(small_table.frame.iloc[30:31].to_csv(index=False, header=False))
        return result

    monkeypatch.setattr(nnfb.data.load, "_inspect", inspect_then_append)
    with pytest.raises(InputError, match=r"'growing\.csv' changed while it was read; load it again"):
        load_strokes(path)


def test_a_wide_file_of_ignored_columns_warns_in_one_short_line(small_bundle):
    frame = pd.DataFrame(np.ones((2, 506)), columns=[*small_bundle.feature_names, *(f"x{i}" for i in range(500))])
    table = validate_frame(frame, features=small_bundle.feature_names)
    (warning,) = table.warnings
    assert warning.startswith("Ignored columns 'x0', 'x1'") and "and 490 more: they are not features" in warning
    assert len(warning) < 200


@settings(max_examples=150, derandomize=True, deadline=None)
@given(
    st.lists(
        st.tuples(st.integers(0, 2), st.sampled_from([0.0, -0.0, 1.5]), st.integers(0, 1)), min_size=1, max_size=30
    )
)
def test_contradictory_labels_are_counted_exactly(rows):
    frame = pd.DataFrame(rows, columns=["a", "b", "label"])
    frame["label"] = frame["label"].map({1: "expert", 0: "novice"})
    table = validate_frame(frame, name="t")
    groups: dict[tuple[float, float], set[str]] = {}
    for a, b, label in zip(frame["a"], frame["b"] + 0.0, frame["label"], strict=True):
        groups.setdefault((a, b), set()).add(label)
    mixed = [key for key, labels in groups.items() if len(labels) == 2]
    involved = sum(1 for a, b in zip(frame["a"], frame["b"] + 0.0, strict=True) if (a, b) in mixed)
    found = [w for w in table.warnings if "labelled both expert and novice" in w]
    if mixed:
        assert len(found) == 1 and found[0].startswith(
            f"{involved} strokes ({len(mixed)} group{'' if len(mixed) == 1 else 's'} "
        )
    else:
        assert found == []


def test_progress_hears_the_reading_to_the_end_and_changes_nothing(tmp_path, monkeypatch):
    import nnfb.data.source
    from tests.conftest import make_table

    monkeypatch.setattr(nnfb.data.source, "_BLOCK", 4096)  # several blocks from a small file
    path = tmp_path / "train.csv"
    make_table(3000, seed=2).frame.to_csv(path, index=False)
    size = path.stat().st_size
    heard: list[tuple[int, int]] = []
    listened = load_strokes(path, require_labels=True, progress=lambda done, total: heard.append((done, total)))
    quiet = load_strokes(path, require_labels=True)
    assert len(heard) > 10 and all(total == size for _, total in heard)
    done = [d for d, _ in heard]
    assert done == sorted(done) and done[-1] == size and done[0] <= 4096
    assert listened.fingerprint == quiet.fingerprint and listened.content_hash == quiet.content_hash


def test_a_windows_1252_file_is_read_with_its_accents_and_a_warning():
    """Excel's plain 'CSV' on a Western-European Windows writes Windows-1252: the names keep their accents (é, ü,
    and the 0x80–0x9F letters only Windows-1252 has: Š, €), the strokes are those of the UTF-8 file, and a warning
    says how the file was read."""
    from tests.nnfb.bad_inputs import session_frame, to_csv

    frame = session_frame()
    frame.loc[:, "participant"] = "Šimon-Gérard-Müller€"
    utf8 = load_strokes(to_csv(frame), name="utf8.csv")
    cp1252 = load_strokes(to_csv(frame, encoding="cp1252"), name="cp1252.csv")
    names = ["Šimon-Gérard-Müller€"] * len(frame)
    assert list(cp1252.frame["participant"]) == list(utf8.frame["participant"]) == names
    np.testing.assert_array_equal(cp1252.X, utf8.X)
    assert not any("Windows-1252" in w for w in utf8.warnings)
    assert any("'cp1252.csv' is not UTF-8 text; it was read as Windows-1252" in w for w in cp1252.warnings)


def test_columns_a_schema_leaves_out_are_said_to_be_left_out_by_the_schema(tmp_path):
    """A schema written to freeze one metric and give another's range lists only those two: the other metric
    columns are not trained on. Before a model existed the warning said they 'are not features of this model', which
    names no cause; it says the schema does not list them, and how to use them."""
    path = tmp_path / "mine.csv"
    path.write_text(
        "participant,label,force_N,time_ms,depth_mm\nE1,expert,0.4,500,2.5\nN1,novice,0.9,900,1.8\n", encoding="utf-8"
    )
    (tmp_path / "mine.schema.json").write_text(
        '{"version": 2, "features": {"depth_mm": {"mutable": false}, "force_N": {"lower": 0, "upper": 5}}}',
        encoding="utf-8",
    )
    table = load_strokes(path, require_labels=True)
    assert list(table.feature_names) == ["depth_mm", "force_N"]
    (warning,) = table.warnings
    assert warning.startswith("Ignored column 'time_ms':"), warning
    assert "the schema does not list them" in warning and "add it to the schema" in warning, warning
    assert "of this model" not in warning


def test_labels_spelt_otherwise_are_listed_in_words_not_as_a_python_list():
    """Labels 'Experte'/'Anfänger' (or True/False from a spreadsheet) are refused; the message listed what it saw
    as a Python list of quoted strings: values seen: ["'Anfänger'", "'Experte'"]."""
    frame = pd.DataFrame({"label": ["Experte", "Anfänger", "Experte"], "force_N": ["0.4", "0.9", "0.5"]})
    with pytest.raises(InputError) as err:
        validate_frame(frame, name="mine.csv", require_labels=True)
    message = str(err.value)
    assert "values seen: 'Anfänger' and 'Experte')" in message, message
    assert "[" not in message and '"' not in message, message


def test_a_column_whose_every_value_is_outside_its_range_asks_about_its_unit():
    """A session exported in seconds for a model of milliseconds: all 40 values of time_ms lay outside
    [100, 1416], and the warning said only that they were kept, not that the column looks like another unit.
    A few values outside stay a plain warning."""
    schema = Schema.from_dict({"version": 2, "features": {"time_ms": {"unit": "ms", "lower": 100, "upper": 1416}}})
    seconds = pd.DataFrame({"time_ms": [f"{0.4 + 0.01 * i:.2f}" for i in range(40)]})
    (warning,) = validate_frame(seconds, name="s.csv", schema=schema).warnings
    assert "40 values outside its range" in warning and "Every value is outside it" in warning, warning
    assert "another unit (the range is in ms)?" in warning, warning
    some = pd.DataFrame({"time_ms": ["50", *(str(300 + i) for i in range(39))]})
    (plain,) = validate_frame(some, name="s.csv", schema=schema).warnings
    assert "1 value outside its range 100–1416 ms," in plain and "unit" not in plain, plain  # with its unit


def test_a_range_outside_which_values_lie_is_written_as_the_tuning_page_writes_it():
    """A range from the training data's min/max has all their digits: the warning said "[1, 89.2912] mm" where the
    Tuning page says "1.0–89.3 mm"; a negative end is written "to", not with a dash that reads as a minus."""
    schema = Schema.from_dict(
        {
            "version": 2,
            "features": {
                "length_mm": {"unit": "mm", "lower": 1, "upper": 89.2912},
                "tilt": {"lower": -90, "upper": 90},
            },
        }
    )
    frame = pd.DataFrame({"length_mm": ["0.5", *(["20"] * 9)], "tilt": ["-95", *(["0"] * 9)]})
    length, tilt = validate_frame(frame, name="s.csv", schema=schema).warnings
    assert "outside its range 1.0–89.3 mm," in length, length
    assert "outside its range -90 to 90," in tilt, tilt


@pytest.mark.parametrize(
    ("hint", "body"),
    [
        ("sep=;", b"label;force;depth\nexpert;0,25;1\nnovice;1,5;2\n"),
        ("SEP=;", b"label;force;depth\nexpert;0,25;1\nnovice;1,5;2\n"),
        ("sep=,", b"label,force,depth\nexpert,0.25,1\nnovice,1.5,2\n"),
        ("sep=\t", b"label\tforce\tdepth\nexpert\t0.25\t1\nnovice\t1.5\t2\n"),
        ('"sep=;"', b"label;force;depth\nexpert;0,25;1\nnovice;1,5;2\n"),
    ],
)
def test_an_excel_sep_line_names_the_delimiter(hint, body):
    """Excel reads a first line 'sep=;' as the file's delimiter, and files meant for Excel carry it. It was read as
    the header: "column 2 of the header (line 1) has no name; name every column", about a header that has names."""
    table = load_strokes(hint.encode() + b"\r\n" + body, name="excel.csv")
    assert table.feature_names == ("force", "depth")
    np.testing.assert_allclose(table.X, [[0.25, 1], [1.5, 2]])
    assert table.labels.tolist() == [1, 0]


def test_after_an_excel_sep_line_problems_name_the_file_lines():
    with pytest.raises(InputError, match=r"column 'force' has text 'fast' on line 4 "):
        load_strokes(b"sep=;\nlabel;force;depth\nexpert;0,25;1\nnovice;fast;2\nnovice;1,5;3\n", name="excel.csv")


def test_an_excel_sep_line_with_a_delimiter_nnfb_does_not_read_says_so():
    with pytest.raises(InputError) as err:
        load_strokes(b"sep=:\nlabel:force\nexpert:0.25\nnovice:1.5\n", name="excel.csv")
    message = str(err.value)
    assert "'excel.csv': line 1 (sep=:) declares ':' as the delimiter" in message, message
    assert "commas" in message and "\n" not in message, message


@pytest.mark.parametrize("encoding", ["utf-16-le", "utf-16-be"])
def test_utf16_without_a_byte_order_mark_reads_as_with_one(encoding):
    """Some Windows tools write UTF-16 without the byte-order mark. Every other byte of such a file is NUL, and it
    was refused as "binary data (a NUL byte on line 1), not CSV text; export it as a .csv file" — about a .csv file.
    """
    from tests.nnfb.bad_inputs import session_frame, to_csv

    frame = session_frame()
    frame.loc[:, "participant"] = "Gérard"
    with_bom = load_strokes(to_csv(frame, encoding="utf-16"), name="bom.csv")
    without = load_strokes(to_csv(frame, encoding=encoding), name="no-bom.csv")
    np.testing.assert_array_equal(without.X, with_bom.X)
    assert list(without.frame["participant"]) == ["Gérard"] * len(frame)
    assert without.fingerprint == with_bom.fingerprint and not without.warnings


def test_binary_data_that_is_not_utf16_is_still_refused():
    with pytest.raises(InputError, match=r"contains binary data \(a NUL byte on line 1\)"):
        load_strokes(b"label,force\x00\x00\x00\x01\x02\nexpert,1\n", name="odd.csv")


@pytest.mark.parametrize("written", ["Grip_Force_N", "grip force N", "GRIP-FORCE-N", " grip_force_n"])
def test_a_missing_feature_names_the_column_that_differs_only_in_case_or_spacing(written):
    """A spreadsheet that capitalised a header ('Grip_Force_N' for the model's 'grip_force_N') was refused with
    "column 'grip_force_N' is missing; … Rename or add the column", leaving the educator to spot the difference."""
    with pytest.raises(InputError) as err:
        load_strokes(
            f"stroke,{written},depth_mm\n1,0.5,2\n".encode(), name="s.csv", features=["grip_force_N", "depth_mm"]
        )
    message = str(err.value)
    assert message.startswith("'s.csv': column 'grip_force_N' is missing; the file has ")
    assert f"{quote(written.strip())}, which differs only in case or spacing: rename it 'grip_force_N'" in message
    assert "\n" not in message


def test_a_missing_feature_without_a_near_name_is_refused_as_before():
    with pytest.raises(InputError) as err:
        load_strokes(b"stroke,force,depth_mm\n1,0.5,2\n", name="s.csv", features=["grip_force_N", "depth_mm"])
    assert "differs only" not in str(err.value)
    assert "column 'grip_force_N' is missing; expected feature columns:" in str(err.value)


def test_a_delimiter_at_the_end_of_every_line_is_read_as_no_column():
    """Some loggers end every line with the delimiter ("a,b,c,"): the header's last column has no name and every
    row's last field is empty. It was refused with "column 4 of the header (line 1) has no name; name every
    column", a column the educator cannot see in a spreadsheet."""
    plain = load_strokes(b"label,force,depth\nexpert,0.25,1\nnovice,1.5,2\n", name="plain.csv")
    trailing = load_strokes(b"label,force,depth,\nexpert,0.25,1,\nnovice,1.5,2,\n", name="trailing.csv")
    assert trailing.feature_names == plain.feature_names == ("force", "depth")
    np.testing.assert_array_equal(trailing.X, plain.X)
    assert trailing.fingerprint == plain.fingerprint


def test_a_value_under_a_trailing_unnamed_column_is_refused_with_its_line():
    with pytest.raises(InputError) as err:
        load_strokes(b"label;force;depth;\nexpert;0,25;1;\nnovice;1,5;2;7\n", name="t.csv")
    message = str(err.value)
    assert message == "'t.csv': column 4 of the header (line 1) has no name; name every column (line 3 has '7' in it)."
    with pytest.raises(InputError, match=r"column 2 of the header \(line 1\) has no name"):
        load_strokes(b"label,,depth\nexpert,0.25,1\n", name="t.csv")  # an unnamed column inside is still refused
