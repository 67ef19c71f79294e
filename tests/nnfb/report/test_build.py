"""Building a report: the settings that reproduce it (advice range as applied, the model named), the summary and
outcome counts, the debrief, decisions, one session per report, and refusing what does not fit; chunked feedback
equals one call."""

from __future__ import annotations

import re
import shlex
from collections import Counter

import numpy as np
import pytest

from nnfb.bundle import train_bundle
from nnfb.constraints import FeedbackSettings
from nnfb.data import NOVICE, StrokeTable
from nnfb.errors import InputError
from nnfb.feedback import generate_feedback
from nnfb.methods.nnfb import NNFB
from nnfb.report import (
    MAX_NOTE,
    ReportSource,
    SessionPoint,
    StrokeDecision,
    build_report,
    feedback_in_chunks,
    report_figures,
    report_to_html,
    reproduce_command,
    select_sessions,
)
from nnfb.results import NOVICE_THRESHOLD, Change
from tests.conftest import make_table
from tests.nnfb.report.conftest import HISTORY, NOTE, SETTINGS


def options(command: str) -> dict[str, list[str]]:
    """``--option value`` pairs of a command line (flags map to [])."""
    parts = shlex.split(command)
    out: dict[str, list[str]] = {}
    for i, part in enumerate(parts):
        if part.startswith("--"):
            value = parts[i + 1] if i + 1 < len(parts) and not parts[i + 1].startswith("--") else None
            out.setdefault(part, []).extend([] if value is None else [value])
    return out


# -- settings and the command -------------------------------------------------------------------------------------
def test_report_settings_are_complete(report, small_bundle):
    st = report.settings
    assert st["methods"] == ["nnfb", "exhaustive"] and st["primary_method"] == "nnfb"
    assert st["lambda"] == 0.07 and st["epsilon"] == NNFB().eps
    assert st["max_changes"] == 1 and st["frozen"] == ["duration"] and st["bounds"] == {"drill_force": [0.1, 0.9]}
    assert st["advice_range"] == "experts" and st["expert_quantile"] == 0.05
    assert st["model_id"] == small_bundle.model_id and st["random_state"] == 3
    assert st["effective_bounds"]["drill_force"]["lower"] == pytest.approx(0.1)
    assert st["effective_bounds"]["drill_force"]["source"] == "educator"
    assert st["effective_bounds"]["duration"]["mutable"] is False
    assert st["session"]["name"] == "session.csv" and st["reference"]["n_strokes"] == 1200
    assert st["scope"] == "session" and st["session"]["participant"] == "N05"


def test_effective_bounds_are_the_applied_advice_ranges(report, run):
    """Issue 14, bug 2: the JSON's effective bounds were not narrowed to the experts' range."""
    applied = run.settings["advice_ranges"]["features"]
    for name, bound in report.settings["effective_bounds"].items():
        assert [bound["lower"], bound["upper"]] == applied[name]["applied"]
        assert bound["experts"] == applied[name]["experts"] and bound["source"] == applied[name]["source"]
    # Not the data's range: the experts' range is narrower than what the model was trained on.
    speed = report.settings["effective_bounds"]["drill_speed"]
    assert speed["source"] == "experts" and speed["upper"] < speed["valid"][1]
    assert [(r.lower, r.upper) for r in report.expert_ranges] == [
        tuple(applied[n]["applied"]) for n in report.feature_names
    ]


@pytest.mark.parametrize(
    ("settings", "expected", "absent"),
    [
        (FeedbackSettings.create(), ["--expert-range", "0.05"], "--data-range"),
        (FeedbackSettings.create(expert_quantile=0.1), ["--expert-range", "0.1"], "--data-range"),
        (FeedbackSettings.create(advice_range="data"), ["--data-range"], "--expert-range"),
    ],
)
def test_command_says_the_advice_range_as_applied(small_bundle, session, settings, expected, absent):
    run = generate_feedback(small_bundle, session, settings=settings)
    report = build_report(small_bundle, session, run)
    command = report.settings["command"]
    assert " ".join(expected) in command and absent not in command
    quantile = settings.expert_quantile
    applied = report.settings["effective_bounds"]["drill_speed"]
    if settings.advice_range == "data":
        assert applied["source"] == "data" and [applied["lower"], applied["upper"]] == applied["valid"]
    else:
        table = small_bundle.expert_quantiles[:, small_bundle.feature_names.index("drill_speed")]
        assert applied["lower"] == pytest.approx(np.interp(quantile, np.linspace(0, 1, 101), table))


def test_command_names_a_stored_model_or_the_training_subset(report):
    stored = {**report.settings, "source": ReportSource(model_dir="models/m", session="s.csv").to_dict()}
    got = options(reproduce_command(stored))
    assert got["--model"] == ["models/m"] and "--train" not in got and got["--session"] == ["s.csv"]
    assert got["--seed"] == ["3"]  # the run's seed: the bundle is fixed
    trained = {
        **report.settings,
        "source": ReportSource(training="data/t.csv", train_rows=500, model_seed=7, session="s.csv").to_dict(),
    }
    got = options(reproduce_command(trained, out="x.json"))
    assert got["--train"] == ["data/t.csv"] and got["--train-rows"] == ["500"] and got["--seed"] == ["7"]
    assert got["--out"] == ["x.json"] and got["--chunk-size"] == ["60"]  # one chunk: the run was one call
    assert got["--bound"] == ["drill_force=0.1:0.9"] and got["--freeze"] == ["duration"]
    assert got["--lambda"] == ["0.07"] and got["--method"] == ["nnfb,exhaustive"]


def test_a_schema_whose_file_name_is_unknown_is_a_placeholder_and_a_note(report, small_bundle, session, run):
    """A table read with a schema whose file name was not kept: the command names SCHEMA.json and a note says to
    replace it; a known name wins, and a stored bundle (--model) needs neither."""
    unnamed = ReportSource(training="t.csv", model_seed=3, session="s.csv", schema_unnamed=True)
    got = options(reproduce_command({**report.settings, "source": unnamed.to_dict()}))
    assert got["--schema"] == ["SCHEMA.json"]
    built = build_report(small_bundle, session, run, source=unnamed)
    assert any("replace SCHEMA.json with that file" in w for w in built.warnings), built.warnings
    named = ReportSource(training="t.csv", model_seed=3, schema="units.json", schema_unnamed=True)
    assert options(reproduce_command({**report.settings, "source": named.to_dict()}))["--schema"] == ["units.json"]
    assert not any("SCHEMA.json" in w for w in build_report(small_bundle, session, run, source=named).warnings)
    plain = ReportSource(training="t.csv", model_seed=3)
    assert "--schema" not in options(reproduce_command({**report.settings, "source": plain.to_dict()}))


def test_different_model_and_method_seeds_are_warned_about(small_bundle, session, run):
    report = build_report(small_bundle, session, run, source=ReportSource(training="t.csv", model_seed=0))
    assert any("trained with seed 0 and the feedback used seed 3" in w for w in report.warnings)


def test_report_source_needs_exactly_one_model():
    with pytest.raises(InputError, match="give exactly one"):
        ReportSource()
    with pytest.raises(InputError, match="give exactly one"):
        ReportSource(model_dir="m", training="t.csv")
    with pytest.raises(InputError, match="positive number of strokes"):
        ReportSource(training="t.csv", train_rows=0)


# -- summary and outcomes -----------------------------------------------------------------------------------------
def test_advice_counts_match_brute_force(report):
    searched = [r for r in report.results if r.method == "nnfb" and r.predicted_novice]
    expected = Counter((c.feature, c.direction) for r in searched for c in r.changes)
    got = {(a.feature, a.direction): a.count for a in report.summary.advice}
    assert got == dict(expected)
    assert [a.count for a in report.summary.advice] == sorted(got.values(), reverse=True)
    for a in report.summary.advice:
        assert a.share == pytest.approx(a.count / len(searched))
        assert a.sentence() == f"{a.text} — {a.share:.0%} of novice strokes"


def test_outcome_counts_match_the_records(report):
    for counts in report.summary.outcomes:
        records = [r for r in report.records if r["method"] == counts.method and r["predicted_novice"]]
        tally = Counter(r["outcome"] for r in records)
        assert counts.n_searched == len(records)
        assert (counts.reached, counts.smaller_preferred, counts.not_reached, counts.no_change) == (
            tally["reached"],
            tally["smaller_preferred"],
            tally["not_reached"],
            tally["no_change"],
        )
        assert counts.reached == sum(r["reached_expert"] for r in records)
        assert counts.not_reaching == counts.n_searched - counts.reached
    nnfb = report.summary.outcomes_of("nnfb")
    assert nnfb.not_reaching > 0, "the fixture should hold suggestions that do not reach expert"
    assert report.summary.n_reached == nnfb.reached and report.summary.n_no_change == nnfb.no_change


def test_summary_counts(report, small_bundle, session):
    p = small_bundle.expert_probability(session.X)
    s = report.summary
    assert s.n_strokes == 60 and s.n_novice == int((p < NOVICE_THRESHOLD).sum())
    assert s.participants == ("N05",) and s.sessions == ("S3",)
    assert s.time_start == pytest.approx(session.frame["time"].min())
    assert s.n_labelled_novice == int((session.labels == NOVICE).sum())
    assert s.title == "Feedback report: N05, session S3" and s.scope == "session"


def test_partial_run_still_lists_every_stroke_and_shades_the_applied_range(small_bundle, session):
    run = generate_feedback(small_bundle, session, rows=[0, 1, 2])
    report = build_report(small_bundle, session, run)
    text = report_to_html(report, include_plotlyjs=False)
    assert len(re.findall(r"<tr class='(novice|expert)'>", text)) == len(session)
    assert report.reference is None and len(report.expert_ranges) == 6  # the band comes from the run, not a table
    assert "Shaded: the experts&#39; range (5th–95th percentile" in text
    bands = [t for t in report_figures(report)["ranges"].data if str(t.legendgroup).startswith("band")]
    assert len(bands) == 6 and bands[0].name == "experts' range (5th–95th percentile)"
    lower, upper = report.expert_ranges[0].lower, report.expert_ranges[0].upper
    assert min(bands[0].y) == pytest.approx(lower) and max(bands[0].y) == pytest.approx(upper)


def test_expert_only_session_says_no_feedback_needed(small_bundle, small_table):
    p = small_bundle.expert_probability(small_table.X)
    experts = np.asarray(small_table.column_or_none("participant")) == "E00"
    rows = np.flatnonzero(experts & (p > 0.9))[:10]
    session = small_table.subset(rows)
    report = build_report(small_bundle, session, generate_feedback(small_bundle, session))
    assert report.summary.n_novice == 0 and report.summary.advice == () and report.debrief.coaching == ()
    assert "no feedback needed" in report_to_html(report, include_plotlyjs=False)


# -- one session per report ---------------------------------------------------------------------------------------
def test_a_file_with_several_sessions_is_refused(small_bundle, several):
    run = generate_feedback(small_bundle, several)
    with pytest.raises(
        InputError,
        match=r"'p11\.csv' holds 3 sessions \('P11 · P11-S1', .*a report is about one "
        r"session: pick one",
    ):
        build_report(small_bundle, several, run)


def test_all_sessions_of_one_trainee_are_reported_together(small_bundle, several):
    run = generate_feedback(small_bundle, several)
    report = build_report(small_bundle, several, run, all_sessions=True)
    s = report.summary
    assert s.scope == "trainee" and s.sessions == ("P11-S1", "P11-S2", "P11-S3")
    assert [(i.session, i.n_strokes) for i in s.session_list] == [("P11-S1", 20), ("P11-S2", 20), ("P11-S3", 20)]
    assert sum(i.n_novice for i in s.session_list) == s.n_novice
    assert s.title == "Feedback report: P11, all sessions (P11-S1, P11-S2, P11-S3)"
    assert "--all-sessions" in report.settings["command"]
    text = report_to_html(report, include_plotlyjs=False)
    assert "This report covers all 3 sessions of trainee P11" in text


def test_one_session_picked_from_the_file(small_bundle, several):
    one = select_sessions(several, participant="P11", session="P11-S2")
    assert len(one) == 20 and set(one.column_or_none("session")) == {"P11-S2"}
    report = build_report(
        small_bundle,
        one,
        generate_feedback(small_bundle, one),
        source=ReportSource(training="t.csv", model_seed=0, session="p11.csv", picked=True),
    )
    got = options(report.settings["command"])
    assert got["--participant"] == ["P11"] and got["--session-id"] == ["P11-S2"] and "--all-sessions" not in got


def test_all_sessions_needs_one_trainee(small_bundle, small_table):
    rows = np.concatenate(
        [np.flatnonzero(np.asarray(small_table.column_or_none("participant")) == p)[:10] for p in ("N05", "N06")]
    )
    two = small_table.subset(rows, name="two.csv")
    with pytest.raises(InputError, match="holds the sessions of 2 trainees"):
        build_report(small_bundle, two, generate_feedback(small_bundle, two), all_sessions=True)


# -- debrief ------------------------------------------------------------------------------------------------------
def test_debrief_has_who_when_trend_and_three_coaching_points(decided, run):
    d = decided.debrief
    assert d.participants == ("N05",) and d.sessions == ("S3",) and d.session_date == "2025-01-02"
    assert d.generated_at == "2025-01-02T03:04:05Z" and d.note == NOTE
    assert d.novice_share == decided.summary.novice_share and d.history == HISTORY
    assert d.previous == HISTORY[-1] and d.change_from_previous == pytest.approx(d.novice_share - 0.8)
    assert d.reviewed_by == ("Dr. A", "Dr. B") and d.decisions == {"accept": 1, "reject": 1, "edit": 1}
    assert len(d.coaching) == 3
    searched = [r for r in run.results if r.method == "nnfb" and r.predicted_novice]
    for point, advice in zip(d.coaching, decided.summary.advice, strict=False):
        assert (point.feature, point.direction, point.count) == (advice.feature, advice.direction, advice.count)
        assert point.share == pytest.approx(point.count / len(searched))
        assert point.range == decided.expert_range(point.feature)
        example = next(r for r in searched if r.row == point.example_row)
        assert any((c.feature, c.direction) == (point.feature, point.direction) for c in example.changes)
        assert point.example_message == example.message and point.example_stroke == example.stroke


def test_coaching_example_prefers_the_stroke_the_educator_accepted(small_bundle, session, run):
    searched = [r for r in run.results if r.method == "nnfb" and r.predicted_novice and r.changes]
    feature, direction = searched[-1].changes[0].feature, searched[-1].changes[0].direction
    accept = StrokeDecision(searched[-1].row, "accept")
    report = build_report(small_bundle, session, run, decisions=[accept])
    point = next(c for c in report.debrief.coaching if (c.feature, c.direction) == (feature, direction))
    assert point.example_row == searched[-1].row


@pytest.mark.parametrize(
    ("history", "match"),
    [([("S1", None, 1.5)], "between 0 and 1"), ([("S1", None, "much")], "must be a number"), ([("S1",)], "name, date")],
)
def test_bad_history_is_refused(small_bundle, session, run, history, match):
    with pytest.raises(InputError, match=match):
        build_report(small_bundle, session, run, history=history)


def test_history_accepts_tuples_and_points(small_bundle, session, run):
    report = build_report(
        small_bundle, session, run, history=[("S1", "2024-01-01", 0.7), SessionPoint("S2", None, 0.6)]
    )
    assert report.debrief.history == (SessionPoint("S1", "2024-01-01", 0.7), SessionPoint("S2", None, 0.6))


@pytest.mark.parametrize(
    ("note", "match"), [("x" * (MAX_NOTE + 1), "keep it to"), ("a\x00b", "plain text"), (b"bytes", "plain text")]
)
def test_bad_note_is_refused(small_bundle, session, run, note, match):
    with pytest.raises(InputError, match=match):
        build_report(small_bundle, session, run, note=note)


def test_bad_session_date_is_refused(small_bundle, session, run):
    with pytest.raises(InputError, match="write it as YYYY-MM-DD"):
        build_report(small_bundle, session, run, session_date="yesterday")


# -- decisions ----------------------------------------------------------------------------------------------------
def test_decisions_get_stroke_ids_and_units(decided, session):
    ids = session.stroke_ids()
    assert [d.stroke for d in decided.decisions] == [ids[d.row] for d in decided.decisions]
    edit = next(d for d in decided.decisions if d.action == "edit")
    assert edit.suggested_by == "educator" and edit.changes[0].feature == "drill_force"


@pytest.mark.parametrize(
    ("decision", "match"),
    [
        (lambda r: StrokeDecision(999, "accept"), "refers to row 999"),
        (lambda r: StrokeDecision(r, "accept", stroke="nope"), "is about stroke 'nope'"),
        (lambda r: StrokeDecision(r, "accept", method="sv"), "'sv' suggestion, which this report does not have"),
        (lambda r: StrokeDecision(r, "edit", changes=(Change("nosuch", 1, 2),)), "names feature 'nosuch'"),
    ],
)
def test_decisions_that_do_not_fit_are_refused(small_bundle, session, run, decision, match):
    row = next(r.row for r in run.results if r.predicted_novice)
    with pytest.raises(InputError, match=match):
        build_report(small_bundle, session, run, decisions=[decision(row)])


def test_two_decisions_for_one_stroke_are_refused(small_bundle, session, run):
    row = next(r.row for r in run.results if r.predicted_novice)
    with pytest.raises(InputError, match="Two decisions for stroke"):
        build_report(
            small_bundle, session, run, decisions=[StrokeDecision(row, "accept"), StrokeDecision(row, "reject")]
        )


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"action": "like"}, "is not one of"),
        ({"action": "edit"}, "needs the educator's change"),
        ({"action": "accept", "changes": (Change("drill_force", 0.1, 0.2),)}, "Only an edit carries changes"),
        ({"action": "reject", "method": None}, "Say which method"),
        ({"action": "edit", "changes": (Change("a", 1, 2), Change("a", 1, 3))}, "at most once"),
        ({"action": "edit", "changes": (Change("a", 1, float("nan")),)}, "finite numbers"),
        ({"action": "accept", "row": "3"}, "whole number"),
    ],
)
def test_bad_decisions_are_refused(kwargs, match):
    with pytest.raises(InputError, match=match):
        StrokeDecision(**{"row": 0, **kwargs})


def test_decision_reads_the_session_librarys_records():
    record = {
        "id": 4,
        "session_id": 2,
        "position": 7,
        "stroke": "8",
        "action": "edit",
        "suggested_by": "educator",
        "method": None,
        "changes": [{"feature": "drill_force", "from": 0.2, "to": 0.5}],
        "note": None,
        "educator": "ed",
        "created_at": "2025-01-01T00:00:00.000+00:00",
    }
    d = StrokeDecision.from_dict(record)
    assert (d.row, d.stroke, d.action, d.method, d.note, d.educator) == (7, "8", "edit", None, "", "ed")
    assert d.decided_at == record["created_at"] and d.changes == (Change("drill_force", 0.2, 0.5),)
    assert StrokeDecision.from_dict(d.to_dict()) == d


# -- refusing what does not fit -------------------------------------------------------------------------------------
def test_build_report_rejects_a_run_of_another_model(small_bundle, session, run):
    other = train_bundle(make_table(n=300, seed=5), kinds=("nn",), params={"nn": {"hidden_size": 8, "max_epochs": 5}})
    with pytest.raises(InputError, match="made with model"):
        build_report(other, session, run)


def test_build_report_rejects_rows_outside_the_session(small_bundle, session, run):
    with pytest.raises(InputError, match="refers to row"):
        build_report(small_bundle, session.subset(np.arange(10)), run)


def test_build_report_rejects_a_run_of_another_session(small_bundle, small_table, run):
    other = small_table.subset(
        np.flatnonzero(np.asarray(small_table.column_or_none("participant")) == "N07")[:60], name="other.csv"
    )
    with pytest.raises(InputError, match="generate the feedback for this session"):
        build_report(small_bundle, other, run)


def test_build_report_rejects_an_unlabelled_reference(small_bundle, session, run):
    unlabelled = StrokeTable(session.frame.drop(columns=["label"]), session.feature_names, None, "u.csv")
    with pytest.raises(InputError, match="no 'label' column"):
        build_report(small_bundle, session, run, unlabelled)


# -- chunked feedback -------------------------------------------------------------------------------------------------
def test_chunked_feedback_equals_one_call(small_bundle, session):
    done: list[int] = []
    chunked = feedback_in_chunks(small_bundle, session, methods=("nnfb",), chunk_size=7, on_progress=done.append)
    whole = generate_feedback(small_bundle, session, methods=("nnfb",))
    assert sum(done) == len(session) and len(done) == 9
    # Batched float32 arithmetic may differ in the last bits between batch sizes: same suggestions, same sentences.
    for got, want in zip(chunked.to_records(), whole.to_records(), strict=True):
        assert (got["row"], got["stroke"], got["message"]) == (want["row"], want["stroke"], want["message"])
        assert [c["feature"] for c in got["changes"]] == [c["feature"] for c in want["changes"]]
        assert got["p_expert_before"] == pytest.approx(want["p_expert_before"], abs=1e-6)
        assert got["p_expert_after"] == pytest.approx(want["p_expert_after"], abs=1e-4)
    assert chunked.settings["chunk_size"] == 7


@pytest.mark.parametrize(
    "kwargs, match", [({"chunk_size": 0}, "chunk_size must be at least 1"), ({"rows": [0]}, "covers every stroke")]
)
def test_feedback_in_chunks_refuses_bad_arguments(small_bundle, session, kwargs, match):
    with pytest.raises(InputError, match=match):
        feedback_in_chunks(small_bundle, session, **kwargs)


def test_settings_fixture_is_what_the_run_used(run):
    assert run.settings["bounds"] == SETTINGS.to_dict()["bounds"]
