"""``python -m nnfb report``: each format from the --out extension, the same records as ``feedback``, the debrief
(--debrief, --note, --previous, --date, --decisions), one session per report (--participant, --session-id,
--all-sessions), --train-rows, one-line errors with exit status 2 — and the printed command of a report, run as a
process, gives the report's own records."""

from __future__ import annotations

import json
import os
import shlex
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from nnfb.cli import main
from nnfb.constraints import FeedbackSettings
from nnfb.data import StrokeTable, load_strokes
from nnfb.feedback import generate_feedback
from nnfb.model_cache import load_or_train
from nnfb.models.mlp import torch_threads
from nnfb.report import ReportSource, build_report, decisions_from_csv, records_from_csv, report_to_json
from tests.nnfb.cli.helpers import on_session

ROOT = Path(__file__).resolve().parents[3]


def novice_rows(table: StrokeTable, participant: str = "N05", n: int = 60) -> np.ndarray:
    return np.flatnonzero(np.asarray(table.column_or_none("participant")) == participant)[:n]


@pytest.fixture(scope="module")
def session_csv(small_table: StrokeTable, tmp_path_factory: pytest.TempPathFactory) -> Path:
    path = tmp_path_factory.mktemp("report") / "session.csv"
    small_table.subset(novice_rows(small_table), name="session.csv").frame.to_csv(path, index=False)
    return path


@pytest.fixture(scope="module")
def several_csv(small_table: StrokeTable, tmp_path_factory: pytest.TempPathFactory) -> Path:
    """One trainee (P11), three sessions of 20 strokes in one file."""
    frame = small_table.frame.iloc[novice_rows(small_table, "N06")].reset_index(drop=True).copy()
    frame["participant"] = "P11"
    frame["session"] = [f"P11-S{1 + i // 20}" for i in range(60)]
    path = tmp_path_factory.mktemp("several") / "p11_2025-01-05.csv"
    frame.to_csv(path, index=False)
    return path


def strip_seconds(rows):
    return [{k: v for k, v in r.items() if k != "seconds"} for r in rows]


@pytest.mark.parametrize("ext", ["html", "csv", "json"])
def test_cli_writes_each_format(saved_bundle, session_csv, tmp_path, capsys, ext):
    out = tmp_path / f"report.{ext}"
    options = ["--out", out, "--lambda", "0.07", "--freeze", "duration", "--chunk-size", "25"]
    code = main(on_session("report", saved_bundle, session_csv, *options))
    assert code == 0, capsys.readouterr().err
    text = out.read_text(encoding="utf-8")
    if ext == "json":
        document = json.loads(text)
        assert len(document["records"]) == 60 and document["settings"]["lambda"] == 0.07
        assert document["settings"]["chunk_size"] == 25 and document["settings"]["reference"] is None
        assert document["settings"]["source"]["model_dir"] == str(saved_bundle)
    elif ext == "csv":
        assert len(records_from_csv(text)) == 60
    else:
        assert text.startswith("<!DOCTYPE html>") and "Every stroke" in text and "<section class='debrief'" in text


def test_cli_report_records_equal_feedback_json(saved_bundle, session_csv, tmp_path, capsys):
    options = ["--method", "nnfb,exhaustive", "--lambda", "0.07", "--bound", "drill_force=0.1:0.9", "--seed", "4"]
    feedback_json = ["--format", "json", "--out", tmp_path / "f.json"]
    assert main(on_session("feedback", saved_bundle, session_csv, *options, *feedback_json)) == 0
    # One chunk covers the session, so the batch is the same as feedback's and the numbers match exactly.
    report_json = ["--chunk-size", "1000", "--out", tmp_path / "r.json"]
    assert main(on_session("report", saved_bundle, session_csv, *options, *report_json)) == 0
    feedback = json.loads((tmp_path / "f.json").read_text())
    records = json.loads((tmp_path / "r.json").read_text())["records"]
    assert strip_seconds(records) == strip_seconds(feedback)
    assert {"outcome", "drivers", "alternatives", "consequences"} <= set(records[0])


def test_cli_reference_table_gives_the_charts_median(saved_bundle, session_csv, small_table, tmp_path):
    reference = tmp_path / "train.csv"
    small_table.frame.to_csv(reference, index=False)
    out = tmp_path / "r.json"
    assert main(on_session("report", saved_bundle, session_csv, "--reference", reference, "--out", out, "--quiet")) == 0
    document = json.loads(out.read_text())
    assert len(document["expert_ranges"]) == 6 and document["settings"]["reference"]["n_strokes"] == 1200
    assert f"--reference {reference}" in document["settings"]["command"]


def test_cli_debrief_note_history_date_and_decisions(saved_bundle, session_csv, small_table, tmp_path, capsys):
    earlier = tmp_path / "n05_2024-12-01.csv"
    small_table.subset(novice_rows(small_table, "N05", 120)[60:]).frame.to_csv(earlier, index=False)
    first = json.loads(
        json.dumps(
            {
                "row": 0,
                "action": "edit",
                "changes": [{"feature": "drill_force", "from": 0.3, "to": 0.5}],
                "note": "Press harder.",
                "educator": "Dr. A",
            }
        )
    )
    (tmp_path / "decisions.json").write_text(json.dumps([first]), encoding="utf-8")
    outputs = [
        "--out",
        tmp_path / "r.csv",
        "--debrief",
        tmp_path / "d.html",
        "--decisions",
        tmp_path / "decisions.json",
    ]
    notes = ["--note", "<b>Slow down</b>", "--previous", earlier, "--date", "2025-01-02"]
    code = main(on_session("report", saved_bundle, session_csv, *outputs, *notes))
    assert code == 0, capsys.readouterr().err
    debrief = (tmp_path / "d.html").read_text(encoding="utf-8")
    assert "&lt;b&gt;Slow down&lt;/b&gt;</textarea>" in debrief and "<dt>Date</dt><dd>2025-01-02</dd>" in debrief
    assert "the previous session (S3, 2024-12-01: " in debrief
    (decision,) = decisions_from_csv((tmp_path / "r.csv").read_text(encoding="utf-8"))
    assert decision.action == "edit" and decision.suggested_by == "educator" and decision.note == "Press harder."


def test_cli_previous_must_be_another_session_of_the_same_trainee(
    saved_bundle, session_csv, small_table, tmp_path, capsys
):
    """The debrief's trend compares a trainee with their own earlier sessions. A --previous holding this very session
    (its file, or a copy) said "change from previous: 0.0", and another trainee's session (an expert's, at 12 %
    novice) was drawn in the trainee's trend; both without a word."""
    copy = tmp_path / "copy.csv"
    copy.write_bytes(session_csv.read_bytes())
    other = tmp_path / "n06.csv"
    small_table.subset(novice_rows(small_table, "N06")).frame.to_csv(other, index=False)
    out = ["--out", str(tmp_path / "r.json"), "--quiet"]
    for previous, message in (
        (session_csv, "holds the strokes of the session this report is about (N05"),
        (copy, "holds the strokes of the session this report is about (N05"),
        (other, "is a session of 'N06', and this report is about 'N05'"),
    ):
        assert main(on_session("report", saved_bundle, session_csv, "--previous", previous, *out)) == 2
        *warnings, error = capsys.readouterr().err.splitlines()  # the session's warnings (N05 trained the model)
        assert all(w.startswith("warning: ") for w in warnings), warnings
        assert error.startswith("error: --previous '") and f"{previous.name}' " in error and message in error, error
    assert not (tmp_path / "r.json").exists()
    # An earlier file without a participant column is the user's word that it is this trainee's.
    anonymous = tmp_path / "earlier.csv"
    small_table.subset(novice_rows(small_table, "N05", 120)[60:]).frame.drop(columns="participant").to_csv(
        anonymous, index=False
    )
    assert main(on_session("report", saved_bundle, session_csv, "--previous", anonymous, *out)) == 0
    history = json.loads((tmp_path / "r.json").read_text())["debrief"]["history"]
    assert len(history) == 1


def test_the_printed_command_names_the_debrief_inputs_too(saved_bundle, session_csv, small_table, tmp_path):
    """A report's printed command makes the report again: the trend (--previous), the educator's note, the date,
    the title and the decisions are part of it (the command named only what the records depend on)."""
    earlier = tmp_path / "n05 2024-12-01.csv"
    small_table.subset(novice_rows(small_table, "N05", 120)[60:]).frame.to_csv(earlier, index=False)
    decisions = tmp_path / "decisions.json"
    decisions.write_text(json.dumps([{"row": 0, "action": "accept", "method": "nnfb"}]), encoding="utf-8")
    given = {
        "--previous": str(earlier),
        "--note": "Steadier force; don't rush.\nNext: 'paint-brush' strokes.",
        "--date": "2025-01-02",
        "--title": "N05 <week 2>",
        "--decisions": str(decisions),
    }
    out = tmp_path / "r.json"
    argv = on_session("report", saved_bundle, session_csv, "--out", out, "--quiet")
    assert main([*argv, *(str(a) for pair in given.items() for a in pair)]) == 0
    command = shlex.split(json.loads(out.read_text())["settings"]["command"])
    assert {option: command[command.index(option) + 1] for option in given} == given
    without = tmp_path / "plain.json"
    assert main(on_session("report", saved_bundle, session_csv, "--out", without, "--quiet")) == 0
    plain = shlex.split(json.loads(without.read_text())["settings"]["command"])
    assert not set(given) & set(plain)


def test_cli_refuses_a_file_with_several_sessions_and_picks_one(saved_bundle, several_csv, tmp_path, capsys):
    base = on_session("report", saved_bundle, several_csv)
    assert main([*base, "--out", str(tmp_path / "r.json")]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "holds 3 sessions" in err and "--participant/--session-id" in err
    assert main([*base, "--session-id", "P11-S2", "--out", str(tmp_path / "one.json")]) == 0
    one = json.loads((tmp_path / "one.json").read_text())
    assert one["summary"]["sessions"] == ["P11-S2"] and len(one["records"]) == 20
    assert "--participant P11 --session-id P11-S2" in one["settings"]["command"]
    assert main([*base, "--all-sessions", "--out", str(tmp_path / "all.json")]) == 0
    every = json.loads((tmp_path / "all.json").read_text())
    assert every["summary"]["scope"] == "trainee" and len(every["summary"]["session_list"]) == 3
    assert "--all-sessions" in every["settings"]["command"]


def test_cli_train_rows_trains_on_the_dashboards_subset(small_table, session_csv, tmp_path, capsys):
    train = tmp_path / "train.csv"
    small_table.frame.to_csv(train, index=False)
    out = tmp_path / "r.json"
    trained = ["--train", str(train), "--train-rows", "700", "--seed", "2"]
    assert main(["report", *trained, "--session", str(session_csv), "--out", str(out), "--quiet"]) == 0, (
        capsys.readouterr().err
    )
    document = json.loads(out.read_text())
    # The dashboard's model: the network and the forest (a report trains both whatever its methods).
    expected = load_or_train(
        load_strokes(train, require_labels=True), None, limit=700, random_state=2, kinds=("nn", "forest")
    )
    assert document["settings"]["model_training"]["n_strokes"] == 700
    assert document["settings"]["model_id"] == expected.model_id
    assert "--train-rows 700" in document["settings"]["command"] and "--seed 2" in document["settings"]["command"]


@pytest.mark.parametrize(
    ("extra", "message"),
    [
        (["--out", "r.txt"], "end the file name with .html, .csv or .json"),
        (["--out", "r.html", "--chunk-size", "0"], "--chunk-size must be at least 1"),
        (["--out", "r.html", "--method", "nope"], "Unknown method 'nope'"),
        (["--out", "r.html", "--freeze", "nosuch"], "Unknown feature 'nosuch'"),
        (["--out", "r.html", "--train-rows", "10"], "--train-rows takes a positive number"),
        (["--out", "r.html", "--debrief", "d.pdf"], "end the file name with .html"),
        (["--out", "r.html", "--note", "x" * 801], "keep it to 800"),
        (["--out", "r.html", "--decisions", "none.json"], "does not exist"),
        (["--out", "r.html", "--date", "soon"], "write it as YYYY-MM-DD"),
        (["--out", "r.html", "--participant", "P9"], "has no participant 'P9'"),
    ],
)
def test_cli_bad_input_exits_2_with_one_line(saved_bundle, session_csv, tmp_path, capsys, extra, message, monkeypatch):
    monkeypatch.chdir(tmp_path)
    code = main(on_session("report", saved_bundle, session_csv, *extra))
    err = capsys.readouterr().err
    assert code == 2
    assert err.startswith("error: ") and err.count("\n") == 1 and message in err


def test_cli_bad_decisions_file_exits_2(saved_bundle, session_csv, tmp_path, capsys):
    options = ["--out", tmp_path / "r.html", "--decisions", tmp_path / "d.json"]
    for content, message in (
        ("{", "is not a JSON file"),
        ('{"a": 1}', "JSON list of decision objects"),
        ('[{"row": 0}]', "is not one of"),
        ('[{"row": 0, "action": "accept", "method": "sv"}]', "'sv' suggestion"),
    ):
        (tmp_path / "d.json").write_text(content, encoding="utf-8")
        code = main(on_session("report", saved_bundle, session_csv, *options))
        err = capsys.readouterr().err
        assert code == 2 and err.count("\n") == 1 and message in err, err


def test_cli_missing_session_exits_2(saved_bundle, tmp_path, capsys):
    code = main(on_session("report", saved_bundle, tmp_path / "none.csv", "--out", tmp_path / "r.html"))
    assert code == 2 and "does not exist" in capsys.readouterr().err


def test_the_printed_command_reproduces_the_reports_records(small_table, tmp_path):
    """Issue 14, bug 2: a report made as the dashboard makes it — a model trained on a seeded subset of the
    training table, suggestions kept within a narrowed experts' range plus an educator's bound — prints a command
    that, run as a process, gives the very same records (all but the seconds)."""
    train, session_path = tmp_path / "train.csv", tmp_path / "session.csv"
    small_table.frame.to_csv(train, index=False)
    small_table.subset(novice_rows(small_table, "N07")).frame.to_csv(session_path, index=False)
    table = load_strokes(train, require_labels=True)
    with torch_threads(1):
        bundle = load_or_train(table, None, limit=800, random_state=2, kinds=("nn", "forest"))  # the dashboard's
        session = load_strokes(session_path, features=bundle.feature_names, schema=bundle.schema)
        settings = FeedbackSettings.create(
            bounds={"drill_force": (0.2, None)}, frozen=["duration"], expert_quantile=0.1
        )
        run = generate_feedback(
            bundle, session, methods=["nnfb"], settings=settings, method_params={"nnfb": {"lam": 0.05}}, random_state=2
        )
    source = ReportSource(training=str(train), train_rows=800, model_seed=2, session=str(session_path))
    report = build_report(bundle, session, run, table, source=source)
    assert json.loads(report_to_json(report))["settings"]["effective_bounds"]["drill_speed"]["source"] == "experts"
    command = shlex.split(report.settings["command"])
    assert command[:4] == ["python", "-m", "nnfb", "report"] and command[-2] == "--out"
    assert {"--expert-range", "--bound", "--train-rows", "--freeze"} <= set(command)
    out = tmp_path / "again.json"
    env = {**os.environ, "PYTHONPATH": str(ROOT), "NNFB_TORCH_THREADS": "1"}
    done = subprocess.run(
        [sys.executable, *command[1:-1], str(out)], cwd=tmp_path, env=env, capture_output=True, text=True, timeout=600
    )
    assert done.returncode == 0, done.stderr
    # The same JSON (floats as report_to_json writes them), all but the seconds.
    again, first = json.loads(out.read_text(encoding="utf-8")), json.loads(report_to_json(report))
    assert strip_seconds(again["records"]) == strip_seconds(first["records"])
    assert again["settings"]["effective_bounds"] == first["settings"]["effective_bounds"]
    assert again["settings"]["model_id"] == report.settings["model_id"]


def test_report_shows_a_bar_on_a_terminal_only(saved_bundle, session_csv, tmp_path, monkeypatch):
    import io

    class Terminal(io.StringIO):
        def isatty(self) -> bool:
            return True

    for stream, shown in ((Terminal(), True), (io.StringIO(), False)):
        monkeypatch.setattr("sys.stderr", stream)
        out = tmp_path / "r.json"
        assert main(on_session("report", saved_bundle, session_csv, "--out", out)) == 0
        # the bar with its total (tqdm may redraw it only at the start and clear it, when the work is that quick)
        assert ("feedback" in stream.getvalue() and "/60 [" in stream.getvalue()) is shown, stream.getvalue()
