"""The report as JSON and CSV: the records are exactly the feedback command's (outcome, drivers, alternatives,
consequences), the CSV reads back into them and into the educator's decisions, an edit is the educator's and never a
method's, every stroke keeps its values and ids, settings are on every CSV row, and hostile text stays inert but
exact."""

from __future__ import annotations

import csv
import io
import json
from collections import Counter

import pytest

from nnfb.data import StrokeTable
from nnfb.export import plain_floats, to_json
from nnfb.feedback import generate_feedback
from nnfb.report import (
    REPORT_FORMAT,
    REPORT_FORMAT_VERSION,
    StrokeDecision,
    build_report,
    decisions_from_csv,
    records_from_csv,
    report_to_csv,
    report_to_json,
)
from nnfb.results import Change
from tests.nnfb.report.conftest import HOSTILE, HOSTILE_NOTE


# -- JSON -------------------------------------------------------------------------------------------------------
def test_json_records_are_the_feedback_cli_records(report, run):
    document = json.loads(report_to_json(report))
    assert document["format"] == REPORT_FORMAT and document["format_version"] == REPORT_FORMAT_VERSION == 2
    assert document["records"] == json.loads(to_json(run.to_records()))
    assert len(document["records"]) == 2 * 60
    assert [s["row"] for s in document["strokes"]] == list(range(60))


def test_json_records_carry_outcome_drivers_alternatives_and_consequences(report):
    records = json.loads(report_to_json(report))["records"]
    searched = [r for r in records if r["predicted_novice"]]
    assert searched and all(
        set(r) >= {"outcome", "drivers", "alternatives", "consequences", "reached_expert"} for r in records
    )
    assert {r["outcome"] for r in searched} <= {"reached", "smaller_preferred", "not_reached", "no_change"}
    assert all(len(r["drivers"]) == 6 for r in searched)  # every metric, frozen ones too
    assert any(d["frozen"] and d["feature"] == "duration" for d in searched[0]["drivers"])
    assert any(r["alternatives"] for r in searched)


def test_json_expert_ranges_are_the_applied_ranges(report):
    document = json.loads(report_to_json(report))
    applied = document["settings"]["advice_ranges"]["features"]
    for r in document["expert_ranges"]:
        assert [r["lower"], r["upper"]] == applied[r["feature"]]["applied"] and r["source"]
        assert r["experts"] == applied[r["feature"]]["experts"] and "p10" not in r


def test_json_has_the_debrief_and_decisions(decided):
    document = json.loads(report_to_json(decided))
    assert document["debrief"]["note"] == decided.debrief.note
    assert len(document["debrief"]["coaching"]) == 3 and document["debrief"]["history"][-1]["name"] == "S2"
    assert [StrokeDecision.from_dict(d) for d in document["decisions"]] == list(decided.decisions)
    edit = next(d for d in document["decisions"] if d["action"] == "edit")
    assert edit["suggested_by"] == "educator" and edit["changes"][0]["to"] == 0.55
    # The records are the methods' own, untouched by the edit (their floats as JSON writes them).
    assert document["records"] == plain_floats(decided.records)
    record = next(r for r in document["records"] if r["row"] == edit["row"] and r["method"] == "nnfb")
    assert all(c["to"] != 0.55 for c in record["changes"])


def test_json_strokes_keep_values_and_ids(report, session):
    document = json.loads(report_to_json(report))
    first = document["strokes"][0]
    assert first["stroke"] == session.stroke_ids()[0]
    assert first["participant"] == session.column_or_none("participant")[0]
    assert list(first["values"].values()) == session.X[0].tolist()
    assert first["time"] == pytest.approx(float(session.frame["time"][0]))


def test_json_summary_matches_report(report):
    summary = json.loads(report_to_json(report))["summary"]
    assert summary == json.loads(json.dumps(plain_floats(report.summary.to_dict())))
    assert summary["generated_at"] == "2025-01-02T03:04:05Z"


def test_json_numbers_carry_no_binary_noise(report):
    numbers: list[str] = []
    json.loads(report_to_json(report), parse_float=lambda text: numbers.append(text))
    digits = [n.lower().split("e")[0].replace(".", "").lstrip("-0").rstrip("0") for n in numbers]
    assert len(numbers) > 1000 and max(map(len, digits)) <= 12, max(numbers, key=len)


def test_json_without_time_column_stays_strict(small_bundle, session):
    no_time = StrokeTable(session.frame.drop(columns=["time"]), session.feature_names, session.labels, "nt.csv")
    run = generate_feedback(small_bundle, no_time)
    text = report_to_json(build_report(small_bundle, no_time, run))
    assert "NaN" not in text and json.loads(text)["strokes"][0]["time"] is None


# -- CSV --------------------------------------------------------------------------------------------------------
def test_csv_round_trips_the_records(report):
    assert records_from_csv(report_to_csv(report)) == report.records
    assert decisions_from_csv(report_to_csv(report)) == []


def test_csv_round_trips_the_decisions_on_the_rows_they_are_about(decided):
    text = report_to_csv(decided)
    assert decisions_from_csv(text) == list(decided.decisions)
    assert records_from_csv(text) == decided.records
    rows = list(csv.DictReader(io.StringIO(text)))
    marked = {(int(r["row"]), r["method"]): r for r in rows if r["educator_decision"]}
    assert set(marked) == {(d.row, d.method) for d in decided.decisions}
    edit = next(d for d in decided.decisions if d.action == "edit")
    row = marked[(edit.row, "nnfb")]
    # The educator's change sits in the educator's columns; the method's columns keep the method's own advice.
    assert json.loads(row["educator_changes"])[0]["to"] == 0.55 and row["educator"] == "Dr. B"
    record = next(r for r in decided.records if r["row"] == edit.row and r["method"] == "nnfb")
    assert json.loads(row["changes"]) == record["changes"] and row["message"] == record["message"]


def test_an_edit_of_no_method_goes_on_the_primary_methods_row(small_bundle, session, run):
    row = next(r.row for r in run.results if r.predicted_novice)
    edit = StrokeDecision(row, "edit", None, changes=(Change("drill_force", 0.3, 0.5),))
    report = build_report(small_bundle, session, run, decisions=[edit])
    rows = [r for r in csv.DictReader(io.StringIO(report_to_csv(report))) if r["educator_decision"]]
    assert [(int(r["row"]), r["method"], r["educator_decision_on"]) for r in rows] == [(row, "nnfb", "")]
    assert decisions_from_csv(report_to_csv(report)) == list(report.decisions)


def test_csv_one_row_per_stroke_and_method_with_values_and_targets(report, session):
    rows = list(csv.DictReader(io.StringIO(report_to_csv(report))))
    assert len(rows) == len(report.results) == 120
    assert Counter(r["method"] for r in rows) == {"nnfb": 60, "exhaustive": 60}
    for raw, result in zip(rows, report.results, strict=True):
        assert int(raw["row"]) == result.row and raw["method"] == result.method
        values = [float(raw[f"value:{n}"]) for n in session.feature_names]
        targets = [float(raw[f"target:{n}"]) for n in session.feature_names]
        assert values == session.X[result.row].tolist()
        assert targets == list(result.target)
        assert float(raw["p_expert_after"]) == result.p_expert_after


def test_csv_records_settings_per_row(report):
    raw = next(csv.DictReader(io.StringIO(report_to_csv(report))))
    assert raw["model_id"] == report.settings["model_id"]
    assert json.loads(raw["params"])["lam"] == 0.07
    assert json.loads(raw["frozen"]) == ["duration"]
    assert json.loads(raw["bounds"]) == {"drill_force": [0.1, 0.9]}
    assert raw["random_state"] == "3" and raw["max_changes"] == "1"
    assert raw["advice_range"] == "experts" and raw["expert_quantile"] == "0.05"


# -- hostile input ----------------------------------------------------------------------------------------------
def _formula_like(cell: str) -> bool:
    if not cell or cell[0] not in "=+-@\t\r\n":
        return False
    try:
        float(cell)
    except ValueError:
        return True
    return False


def test_hostile_csv_cells_are_neutralised_and_round_trip(hostile):
    text = report_to_csv(hostile)
    rows = list(csv.reader(io.StringIO(text)))
    bad = [cell for row in rows for cell in row if _formula_like(cell)]
    assert bad == []
    assert '\'=HYPERLINK("http://x")E' in {cell for row in rows for cell in row} or any(
        cell.startswith("'=HYPERLINK") for row in rows for cell in row
    )
    assert records_from_csv(text) == hostile.records
    assert decisions_from_csv(text) == list(hostile.decisions) and hostile.decisions[0].note == HOSTILE_NOTE


def test_hostile_json_keeps_text_exactly(hostile):
    document = json.loads(report_to_json(hostile))
    assert document["records"] == plain_floats(hostile.records)
    assert {s["participant"][:-1] for s in document["strokes"]} <= set(HOSTILE)
    assert HOSTILE[0] in document["settings"]["effective_bounds"]
    assert document["settings"]["frozen"] == [HOSTILE[2]]
    assert document["debrief"]["note"] == HOSTILE_NOTE and document["decisions"][0]["educator"] == "<b>Dr. X</b>"
