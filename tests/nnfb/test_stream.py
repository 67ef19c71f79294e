"""Live feedback (nnfb.stream): every line answered in order, malformed lines survived with the loader's wording,
records equal to batch feedback (the command, ``python -m nnfb stream``, is tested in tests/nnfb/cli/test_stream.py)."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from nnfb.bundle import ModelBundle, train_bundle
from nnfb.data import StrokeTable, validate_frame
from nnfb.errors import InputError
from nnfb.feedback import generate_feedback
from nnfb.results import RECORD_KEYS
from nnfb.stream import MAX_LINE_LENGTH, FeedbackStream, StreamAnswer
from nnfb.stream_parser import StrokeParser
from tests.conftest import make_table

HEADER = "participant,session,stroke,time,stroke_length,drill_speed,acceleration,duration,straightness,drill_force"


def session_lines(table: StrokeTable, n: int, *, label: bool = False) -> list[str]:
    frame = table.frame.iloc[:n]
    if not label:
        frame = frame.drop(columns=["label"])
    return frame.to_csv(index=False).splitlines(keepends=True)


def records(answers: list[StreamAnswer]) -> list[dict]:
    return [a.record for a in answers if a.record is not None]


@pytest.fixture(scope="module")
def session(small_table: StrokeTable) -> StrokeTable:
    return make_table(n=120, seed=7)


@pytest.fixture(scope="module")
def forest_bundle(small_table: StrokeTable) -> ModelBundle:
    return train_bundle(
        small_table,
        kinds=("nn", "forest"),
        params={"nn": {"hidden_size": 16, "max_epochs": 20}, "forest": {"n_estimators": 20, "max_depth": 5}},
        random_state=0,
    )


# -- the engine ---------------------------------------------------------------------------------------------------


def test_every_line_is_answered_in_order_with_the_records_of_batch_feedback(small_bundle, session):
    lines = session_lines(session, 60)
    stream = FeedbackStream(small_bundle, methods="nnfb")
    stream.warm_up()
    answers = list(stream.run(lines))
    assert [a.line for a in answers] == list(range(2, 62))
    assert not any(a.error for a in answers)
    got = records(answers)
    unlabelled = validate_frame(session.frame.drop(columns=["label"]).iloc[:60], name="s.csv")
    expected = generate_feedback(small_bundle, unlabelled, methods="nnfb").to_records()
    assert len(got) == len(expected) == 60
    for mine, theirs in zip(got, expected, strict=True):
        for key in theirs:
            if key in ("p_expert_before", "p_expert_after", "seconds", "drivers", "alternatives"):
                continue  # probabilities agree to float rounding (one row vs a batch); seconds are per call
            assert mine[key] == theirs[key], key
        assert mine["p_expert_before"] == pytest.approx(theirs["p_expert_before"], abs=1e-12)
        assert mine["p_expert_after"] == pytest.approx(theirs["p_expert_after"], abs=1e-12)


def test_a_byte_order_mark_inside_the_stream_is_no_part_of_the_participant(small_bundle, session):
    """Two exported files joined (cat a.csv b.csv): b's byte-order mark starts a data line, and it ended up inside
    the participant id ('\ufeffN13'), where no filter or trainee would find it (probe's finding)."""
    lines = session_lines(session, 3)
    joined = [lines[0], lines[1], "\ufeff" + lines[2]]
    got = records(list(FeedbackStream(small_bundle, only_novice=False).run(joined)))
    assert [r["participant"] for r in got] == list(session.frame["participant"].iloc[:2])


def test_expert_strokes_get_a_record_without_changes(small_bundle, session):
    answers = list(FeedbackStream(small_bundle).run(session_lines(session, 120)))
    got = records(answers)
    experts = [r for r in got if not r["predicted_novice"]]
    novices = [r for r in got if r["predicted_novice"]]
    assert experts and novices, "the sample should hold both kinds of strokes"
    for record in experts:
        assert record["changes"] == [] and "no change needed" in record["message"]
        assert record["p_expert_before"] >= 0.5
    assert any(r["changes"] for r in novices)


@pytest.mark.parametrize(
    ("line", "wording"),
    [
        ("N01,S1,5,0.3,abc,30,100,0.4,0.9,0.3\n", "column 'stroke_length' has text 'abc' on line 3 where a number"),
        ("N01,S1,5,0.3,12,30,100,0.4\n", "line 3 has 8 fields but the header has 10"),
        ("N01,S1,5,0.3,12,30,100,0.4,0.9,0.3,7\n", "line 3 has 11 fields but the header has 10"),
        (
            "N01,S1,5,0.3,NaN,30,100,0.4,0.9,0.3\n",
            "column 'stroke_length' has 1 empty or NaN value, first on line 3",
        ),
        ("N01,S1,5,0.3,12,,100,0.4,0.9,0.3\n", "column 'drill_speed' has 1 empty or NaN value, first on line 3"),
        ("N01,S1,5,0.3,12,30,1e999,0.4,0.9,0.3\n", "column 'acceleration' has 1 infinite"),
        ("N01,S1,5,0.3,12,30,inf,0.4,0.9,0.3\n", "column 'acceleration' has 1 infinite"),
        (
            "N01,S1,5,0.3,12,30,1e300,0.4,0.9,0.3\n",
            "column 'acceleration' has 1 infinite or too large value, "
            "first on line 3; replace them with finite numbers within ±3.4e+38",
        ),
        ("N01,S1,5,later,12,30,100,0.4,0.9,0.3\n", "column 'time' has text 'later' on line 3"),
        # Digits of other scripts: Python's float() reads "١٢" as 12, the loader refuses it, and so must the stream
        ("N01,S1,5,0.3,١٢,30,100,0.4,0.9,0.3\n", "column 'stroke_length' has text '١٢' on line 3"),
        ('N01,S1,"5,0.3,12,30,100,0.4,0.9,0.3\n', "a quoted field opened on line 3 is not closed"),
        (b"N01,S1,5,0.3,\xff12,30,100,0.4,0.9,0.3\n", "line 3 is not UTF-8 text (byte 0xFF)"),
        ("N01,S1,5,0.3,12,30,100,0.4,0.9,\x000.3\n", "line 3 contains binary data"),
        ("1" * (MAX_LINE_LENGTH + 1) + "\n", "line 3 is over"),
    ],
)
def test_a_malformed_line_gets_an_error_and_the_stream_goes_on(small_bundle, session, line, wording):
    good = session_lines(session, 3)
    answers = list(FeedbackStream(small_bundle).run([good[0], good[1], line, good[2]]))
    assert [a.line for a in answers] == [2, 3, 4]
    error = answers[1]
    assert error.record is None and wording in error.error
    assert error.to_dict() == {"error": error.error, "line": 3}
    assert [r["row"] for r in records(answers)] == [0, 1], "a bad line takes no stroke position"
    assert [r["stroke"] for r in records(answers)] == session.stroke_ids()[:2]


def test_line_numbers_count_blank_lines_and_labels_are_checked(small_bundle, session):
    lines = session_lines(session, 4, label=True)
    bad_label = lines[2].replace(",novice,", ",beginner,").replace(",expert,", ",beginner,")
    answers = list(FeedbackStream(small_bundle).run([lines[0], "\n", lines[1], "  \r\n", bad_label, lines[3]]))
    assert [a.line for a in answers] == [3, 5, 6]
    assert "column 'label' has unexpected value 'beginner' on line 5" in answers[1].error
    assert records(answers)[1]["row"] == 1


def test_a_bad_header_or_no_input_is_fatal(small_bundle):
    stream = FeedbackStream(small_bundle)
    with pytest.raises(InputError, match=r"column 'drill_force' is missing; expected feature columns"):
        list(stream.run([HEADER.replace("drill_force", "force") + "\n", "1,2,3\n"]))
    with pytest.raises(InputError, match="column name 'duration' appears twice"):
        list(FeedbackStream(small_bundle).run([HEADER + ",duration\n"]))
    with pytest.raises(InputError, match="is empty; send a header line"):
        list(FeedbackStream(small_bundle).run(["\n", "  \n"]))
    with pytest.raises(InputError, match="is empty"):
        list(FeedbackStream(small_bundle).run([]))


def test_an_excel_delimiter_hint_as_the_header_is_refused_in_words(small_bundle, session):
    """A file for Excel replayed into the stream starts with 'sep=;': it is not the header, and was refused as one
    ("column 2 of the header (line 1) has no name"); the loader reads such a file, the stream says what the line is."""
    lines = session_lines(session, 2)
    with pytest.raises(InputError, match=r"the header line is Excel's delimiter hint \(sep=;\), not the column names"):
        list(FeedbackStream(small_bundle).run(["sep=;\n", *lines]))


def test_header_warnings_come_first_as_a_notice(small_bundle, session):
    lines = session_lines(session, 2)
    header = lines[0].rstrip("\n") + ",comment\n"
    answers = list(FeedbackStream(small_bundle).run([header, lines[1].rstrip("\n") + ",ok\n"]))
    assert answers[0].is_notice and "Ignored column 'comment':" in answers[0].warnings[0]
    with pytest.raises(ValueError, match="notice"):
        answers[0].to_dict()
    assert answers[1].record is not None


def test_out_of_range_values_are_kept_with_the_loaders_warning(small_bundle, session):
    lines = session_lines(session, 2)
    cells = lines[1].rstrip("\n").split(",")
    cells[-1] = "99"  # drill force far above the training range
    answers = list(FeedbackStream(small_bundle).run([lines[0], ",".join(cells) + "\n"]))
    (answer,) = answers
    assert answer.record is not None
    assert any("Column 'drill_force' has 1 value outside its range" in w and "line 2" in w for w in answer.warnings)


def test_semicolons_with_decimal_commas_read_as_the_loader_reads_them(small_bundle, session):
    frame = session.frame.drop(columns=["label"]).iloc[:5]
    text = frame.to_csv(index=False, sep=";").replace(".", ",")
    semicolon = records(list(FeedbackStream(small_bundle).run(text.splitlines(keepends=True))))
    plain = records(list(FeedbackStream(small_bundle).run(session_lines(session, 5))))
    assert [r["message"] for r in semicolon] == [r["message"] for r in plain]
    assert [r["changes"] for r in semicolon] == [r["changes"] for r in plain]


def test_each_answer_carries_its_read_time_for_the_latency(small_bundle, session):
    ticks = iter(range(1, 1000))
    stream = FeedbackStream(small_bundle, clock=lambda: float(next(ticks)))
    answers = list(stream.run(session_lines(session, 3)))
    assert all(a.read_at > 0 for a in answers)
    assert answers[0].read_at < answers[1].read_at
    record = answers[0].to_dict(latency_ms=12.3456)
    assert record["latency_ms"] == 12.346 and record["line"] == 2
    assert set(RECORD_KEYS) <= set(record)
    assert stream.latency_ms(StreamAnswer(2, read_at=stream.clock() - 0.5)) == pytest.approx(500.0, abs=1000.0)


def test_every_method_answers_in_turn_and_seeded_methods_vary_per_stroke(forest_bundle, session):
    lines = session_lines(session, 40)
    stream = FeedbackStream(forest_bundle, methods="all", random_state=3)
    stream.warm_up()
    answers = list(stream.run(lines))
    methods = list(stream.methods)
    assert methods[0] == "nnfb" and {"rr", "ri", "sv", "ilp"} <= set(methods)
    got = records(answers)
    assert [r["method"] for r in got] == methods * 40
    assert [r["row"] for r in got] == [i for i in range(40) for _ in methods]
    rr = [r for r in got if r["method"] == "rr" and r["changes"]]
    assert len({r["changes"][0]["feature"] for r in rr}) > 1, "RR must not draw the same feature every stroke"
    again = records(list(FeedbackStream(forest_bundle, methods="all", random_state=3).run(lines)))
    assert [r["changes"] for r in again] == [r["changes"] for r in got], "same seed, same feedback"


def test_a_seeded_method_gives_a_stroke_the_target_batch_feedback_gives_it(forest_bundle, session):
    """RR and RI draw per stroke from the stroke's own values (stroke_uniforms), so that a stroke gets the same
    target alone, in a batch or in a stream. The stream reseeded every stroke from its position, so `stream --method
    rr --seed 3` and `feedback --method rr --seed 3` told the trainee different things for the same stroke (and a
    replay that started one line later, different things again)."""
    lines = session_lines(session, 40)
    streamed = records(list(FeedbackStream(forest_bundle, methods=("rr", "ri"), random_state=3).run(lines)))
    batch = generate_feedback(
        forest_bundle,
        validate_frame(session.frame.iloc[:40].drop(columns=["label"]), features=forest_bundle.feature_names),
        methods=("rr", "ri"),
        random_state=3,
    ).to_records()
    key = ("method", "row", "changes", "p_expert_after", "message")
    assert sorted([tuple(str(r[k]) for k in key) for r in streamed]) == sorted(
        [tuple(str(r[k]) for k in key) for r in batch]
    )
    later = records(list(FeedbackStream(forest_bundle, methods=("rr",), random_state=3).run([lines[0], *lines[11:]])))
    assert [r["changes"] for r in later] == [r["changes"] for r in streamed if r["method"] == "rr"][10:]


def test_unknown_method_or_missing_model_fails_before_any_stroke(small_bundle):
    with pytest.raises(InputError, match="Unknown method 'nope'"):
        FeedbackStream(small_bundle, methods="nope")
    with pytest.raises(InputError, match="no 'forest' model"):
        FeedbackStream(small_bundle, methods="rr")


# -- the parser's fast path agrees with the loader ----------------------------------------------------------------

_NUMBER_SPELLINGS = st.one_of(
    st.floats(-1e6, 1e6, allow_nan=False).map(repr),
    st.floats(0, 200, allow_nan=False).map(lambda v: f"{v:.3f}"),
    st.integers(-(10**17), 10**17).map(str),
    st.floats(0, 1e3).map(lambda v: f"{v:.4e}"),
    st.sampled_from(
        [
            "",
            " ",
            "nan",
            "NaN",
            "inf",
            "-inf",
            "1e400",
            "abc",
            "1,5",
            " 2.5 ",
            "+3",
            ".5",
            "5.",
            "1_000",
            "0x10",
            "1e5",
            "--1",
            "١٢",
            "True",
        ]
    ),
)
_LABELS = st.sampled_from(["expert", "novice", " Expert ", "NOVICE", "1", "0", "1.0", "0.0", "", "x", "2"])


_LABELLED_HEADER = (
    "participant,session,stroke,time,label,stroke_length,drill_speed,acceleration,duration,straightness,drill_force"
)


@pytest.fixture(scope="module")
def labelled_parser(small_bundle: ModelBundle) -> StrokeParser:
    """One parser for every line, as the stream has (parsing a line changes nothing in it)."""
    return StrokeParser(_LABELLED_HEADER, small_bundle)


@settings(max_examples=150, derandomize=True, deadline=None)
@given(
    cells=st.lists(_NUMBER_SPELLINGS, min_size=7, max_size=7),
    label=_LABELS,
    ids=st.lists(st.sampled_from(["N01", " S2 ", "", "7", "a b"]), min_size=3, max_size=3),
)
def test_a_parsed_line_equals_the_loaders_one_row_table(small_bundle, labelled_parser, cells, label, ids):
    header = _LABELLED_HEADER
    parser = labelled_parser
    row = [*ids, cells[0], label, *cells[1:]]
    line = ",".join(f'"{c}"' if "," in c else c for c in row) + "\n"
    frame = pd.DataFrame([row], columns=header.split(","), dtype=object)
    try:
        expected = validate_frame(
            frame,
            name="standard input",
            schema=small_bundle.schema,
            features=small_bundle.feature_names,
            line_numbers=[9],
        )
    except InputError as err:
        with pytest.raises(InputError) as raised:
            parser.parse(line, 9)
        assert str(raised.value) == str(err)
        return
    got = parser.parse(line, 9)
    assert np.array_equal(got.X, expected.X)
    assert np.array_equal(got.labels, expected.labels)
    assert got.warnings == expected.warnings
    assert got.stroke_ids() == expected.stroke_ids()
    for column in ("participant", "session", "time"):
        assert got.column_or_none(column) == expected.column_or_none(column)
    assert list(got.frame.columns) == list(expected.frame.columns)
