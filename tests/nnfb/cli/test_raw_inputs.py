"""A raw simulator log wherever a session enters: ``feedback``, ``report`` and ``sessions import`` take ``--log``
(instead of the stroke table), ``stream --raw`` answers raw samples stroke by stroke; bad logs exit 2, one line."""

from __future__ import annotations

import io
import json
import shlex
import sys

import numpy as np
import pytest

from nnfb.bundle import ModelBundle
from nnfb.cli import main
from nnfb.trajectory import SegmentationParams, decision_delay, load_raw_log, log_to_strokes
from tests.conftest import SAMPLE, run_cli

LOG = SAMPLE / "raw" / "novice_N02_30hz.csv"
LOG_NO_DRILL = SAMPLE / "raw" / "expert_E05_100hz_nodrill.csv"


@pytest.fixture(scope="module")
def extraction():
    return log_to_strokes(load_raw_log(LOG))


def test_feedback_on_a_raw_log_answers_each_of_its_strokes(saved_bundle, extraction, capsys):
    code, out, err = run_cli(capsys, "feedback", "--model", saved_bundle, "--log", LOG, "--all-strokes")
    assert code == 0, err
    records = json.loads(out)
    assert [r["stroke"] for r in records] == [str(n) for n in extraction.table.frame["stroke"]]
    assert {r["participant"] for r in records} == {"N02"}


def test_feedback_log_and_session_are_mutually_exclusive(saved_bundle, tmp_path, capsys):
    code, _, err = run_cli(capsys, "feedback", "--model", saved_bundle, "--log", LOG, "--session", LOG)
    assert code == 2
    assert err.count("\n") == 1 and "not allowed with argument" in err
    code, _, err = run_cli(capsys, "feedback", "--model", saved_bundle)
    assert code == 2 and err.count("\n") == 1 and "--session" in err and "--log" in err


@pytest.mark.parametrize(
    ("content", "match"),
    [
        ("time,x,y\n0,1,2\n", "column 'z' is missing"),
        ("time,x,y,z\n0,0,0,0\n0,0,0,0\n", "repeats line 2"),
        ("time,x,y,z\n0,0,0,0\n0.1,abc,0,0\n", "line 3"),
        ("time,x,y,z\n" + "".join(f"{i / 30},1,1,1\n" for i in range(90)), "no strokes found"),
    ],
)
def test_bad_logs_exit_2_with_one_line(saved_bundle, tmp_path, capsys, content, match):
    log = tmp_path / "bad.csv"
    log.write_text(content)
    for argv in (
        ["feedback", "--model", saved_bundle, "--log", log],
        ["report", "--model", saved_bundle, "--log", log, "--out", tmp_path / "r.json"],
    ):
        code, out, err = run_cli(capsys, *argv)
        assert code == 2, (argv, err)
        assert err.startswith("error: ") and err.count("\n") == 1 and match in err, err
        assert out == ""
    assert not (tmp_path / "r.json").exists()


def test_a_model_that_needs_force_refuses_a_log_without_it(saved_bundle, tmp_path, capsys):
    text = LOG.read_text().splitlines()
    header = text[0].split(",")
    keep = [i for i, c in enumerate(header) if c != "force"]
    log = tmp_path / "noforce.csv"
    log.write_text("\n".join(",".join(row.split(",")[i] for i in keep) for row in text) + "\n")
    code, _, err = run_cli(capsys, "feedback", "--model", saved_bundle, "--log", log)
    assert code == 2 and "drill_force" in err.splitlines()[-1]


def test_report_on_a_raw_log(saved_bundle, tmp_path, capsys, extraction):
    out = tmp_path / "report.json"
    code, _, err = run_cli(capsys, "report", "--model", saved_bundle, "--log", LOG, "--out", out, "--quiet")
    assert code == 0, err
    report = json.loads(out.read_text())
    text = json.dumps(report)
    assert "N02" in text and "novice_N02_30hz.csv" in text
    assert len(extraction.table) > 40


def test_a_report_on_a_raw_log_prints_a_command_that_reads_the_log(saved_bundle, tmp_path, capsys):
    """The printed command must reproduce the report: it said ``--session LOG.csv``, which reads the raw log as a
    stroke table and fails."""
    out = tmp_path / "report.json"
    assert run_cli(capsys, "report", "--model", saved_bundle, "--log", LOG, "--out", out, "--quiet")[0] == 0
    command = shlex.split(json.loads(out.read_text())["settings"]["command"])
    assert command[command.index("--log") + 1] == str(LOG) and "--session" not in command


def test_report_refuses_to_overwrite_the_log(saved_bundle, tmp_path, capsys):
    log = tmp_path / "log.csv"
    log.write_bytes(LOG.read_bytes())
    code, _, err = run_cli(capsys, "report", "--model", saved_bundle, "--log", log, "--out", log.with_suffix(".csv"))
    assert code == 2 and err.count("\n") == 1
    assert log.read_bytes() == LOG.read_bytes()


def test_sessions_import_a_raw_log(tmp_path, capsys, extraction):
    db = tmp_path / "sessions.db"
    code, out, err = run_cli(capsys, "sessions", "import", "--log", LOG, "--db", db)
    assert code == 0, err
    assert "N02" in out
    code, out, _ = run_cli(capsys, "sessions", "list", "--db", db, "--format", "json")
    listed = json.loads(out)
    assert len(listed) == 1 and listed[0]["strokes"] == len(extraction.table)


@pytest.mark.parametrize(
    ("argv", "match"),
    [
        (["sessions", "import"], "neither"),
        (["sessions", "import", str(LOG), "--log", str(LOG)], "both"),
        (["sessions", "import", "--log", "missing.csv"], "missing.csv"),
    ],
)
def test_sessions_import_bad_arguments_exit_2(tmp_path, capsys, argv, match):
    code, _, err = run_cli(capsys, *argv, "--db", tmp_path / "s.db")
    assert code == 2 and err.count("\n") == 1 and match in err, err


# -- stream --raw ---------------------------------------------------------------------------------------------


def stream_raw(monkeypatch, capsys, model, data: bytes, *options):
    monkeypatch.setattr(sys, "stdin", io.TextIOWrapper(io.BytesIO(data)))
    code = main(["stream", "--model", str(model), "--raw", *options])
    out, err = capsys.readouterr()
    return code, [json.loads(line) for line in out.splitlines()], err


@pytest.mark.parametrize("newline", [b"\n", b"\r\n", b"\r"])
def test_stream_raw_answers_every_stroke_of_the_batch_segmentation(monkeypatch, capsys, saved_bundle, newline):
    log = load_raw_log(LOG_NO_DRILL)
    batch = log_to_strokes(log, sample_rate=100.0)
    data = LOG_NO_DRILL.read_bytes().replace(b"\n", newline)
    code, records, err = stream_raw(monkeypatch, capsys, saved_bundle, data, "--rate", "100", "--all-strokes")
    assert code == 0, err
    assert [(r["stroke"], r["start_time"]) for r in records] == [(str(s.number), s.start_time) for s in batch.strokes]
    bundle = ModelBundle.load(saved_bundle)  # the stream rates the metrics unrounded (the table rounds them)
    metrics = np.array([[s.metrics[f] for f in bundle.feature_names] for s in batch.strokes])
    assert [r["p_expert_before"] for r in records] == pytest.approx(list(bundle.expert_probability(metrics)))
    assert all(r["latency_ms"] >= 0 for r in records)
    delay = decision_delay(SegmentationParams(), 100.0)
    # each stroke is answered at the sample that decided its end: after its last sample, within the decision delay
    for r in records[:-1]:
        decided = log.time[r["line"] - 2]
        assert r["end_time"] < decided <= r["end_time"] + delay + 1e-9


def test_stream_raw_survives_bad_sample_lines(monkeypatch, capsys, saved_bundle):
    lines = LOG.read_bytes().splitlines(keepends=True)
    cells = lines[50].split(b",")
    cells[3] = b"abc"  # x
    bad = lines[:50] + [b"oops\n", b",".join(cells), lines[49]] + lines[51:]
    code, records, err = stream_raw(monkeypatch, capsys, saved_bundle, b"".join(bad), "--rate", "30", "--all-strokes")
    assert code == 0, err
    errors = [r for r in records if "error" in r]
    assert [e["line"] for e in errors] == [51, 52, 53]
    assert "fields but the header has" in errors[0]["error"]
    assert "not a finite number" in errors[1]["error"]
    assert "time stamps must increase" in errors[2]["error"]
    assert len(records) - len(errors) == len(log_to_strokes(load_raw_log(LOG), sample_rate=30.0).strokes)


@pytest.mark.parametrize(
    ("data", "options", "match"),
    [
        (b"time,x,y,z\n", [], "--rate is missing"),
        (b"time,x,y,z\n", ["--rate", "0"], "--rate must be"),
        (b"time,x,y\n0,0,0\n", ["--rate", "30"], "column 'z' is missing"),
        (b"", ["--rate", "30"], "is empty"),
        (b"time,x,y,z,stroke\n", ["--rate", "30"], "reserved"),
        (b"time,x,y,z\n0,0,0,0\n", ["--rate", "30"], "drill_force"),
    ],
)
def test_stream_raw_bad_start_exits_2_with_one_line(monkeypatch, capsys, saved_bundle, data, options, match):
    code, records, err = stream_raw(monkeypatch, capsys, saved_bundle, data, *options)
    assert code == 2 and records == []
    assert err.count("\n") == 1 and match in err, err


def test_rate_without_raw_is_refused(monkeypatch, capsys, saved_bundle):
    monkeypatch.setattr(sys, "stdin", io.TextIOWrapper(io.BytesIO(b"")))
    assert main(["stream", "--model", str(saved_bundle), "--rate", "30"]) == 2
    assert "--raw" in capsys.readouterr().err
