"""Bad and hostile input at the command line (catalogue: tests/nnfb/bad_inputs; the library's half is
tests/nnfb/test_bad_input.py).

The same files the library refuses give exit status 2 and exactly one line on stderr (no traceback), or exit 0 with
valid output and ``warning:`` lines. Nothing a user hands in is unpickled.
"""

from __future__ import annotations

import csv
import io
import json
import os
import re
import subprocess
import sys

import pytest

from nnfb.bundle import ModelBundle
from nnfb.data import DEFAULT_MAX_BYTES
from tests.conftest import ROOT
from tests.nnfb.bad_inputs import (
    BUNDLES,
    BY_ID,
    FEATURES,
    PICKLE_MARKER,
    SCHEMAS,
    hostile_pickle,
    make_bundle_variant,
    session_frame,
    to_csv,
)
from tests.nnfb.bad_inputs.harness import *  # noqa: F403 (the shared fixtures, for pytest to find here)
from tests.nnfb.bad_inputs.harness import SESSIONS, TRAINING, assert_cli_error, cli, write_case

# -- the command line ------------------------------------------------------------------------------------------


@pytest.mark.parametrize("case", SESSIONS, ids=lambda c: c.id)
def test_cli_session(case, bundle_dir, tmp_path, capsys):
    path = write_case(tmp_path, case)
    code, out, err = cli(capsys, "feedback", "--model", bundle_dir, "--session", path)
    if not case.loads:
        assert_cli_error(code, err, case.error)
        assert out == ""
        return
    assert code == 0, err
    records = json.loads(out)
    assert len({r["stroke"] for r in records}) == 12
    assert all(line.startswith("warning: ") for line in err.splitlines()), err
    if case.warning:
        assert re.search(case.warning, err), err


def test_cli_csv_output_neutralises_formulas(bundle_dir, tmp_path, capsys):
    path = write_case(tmp_path, BY_ID["hostile_ids"])
    code, out, err = cli(
        capsys, "feedback", "--model", bundle_dir, "--session", path, "--format", "csv", "--all-strokes"
    )
    assert code == 0, err
    cells = [cell for row in csv.reader(io.StringIO(out)) for cell in row]
    assert '\'=HYPERLINK("http://evil.example","x")' in cells
    for cell in cells:
        assert not cell.startswith(("=", "+", "@")), cell
        assert not re.match(r"-[^\d.]", cell), cell


def test_cli_csv_output_quotes_unicode_look_alikes_of_formulas(bundle_dir, tmp_path, capsys):
    path = write_case(tmp_path, BY_ID["look_alike_formula_ids"])
    code, out, err = cli(
        capsys, "feedback", "--model", bundle_dir, "--session", path, "--format", "csv", "--all-strokes"
    )
    assert code == 0, err
    cells = {cell for row in csv.reader(io.StringIO(out)) for cell in row}
    assert {"'＝1+1", "'﹢cmd|' /C calc'!A0", "'＠SUM(1+1)", "'\u22122+3"} <= cells  # quoted, original text kept
    assert not cells & {"＝1+1", "＠SUM(1+1)"}


@pytest.mark.parametrize("case", TRAINING, ids=lambda c: c.id)
def test_cli_train(case, tmp_path, capsys):
    path = write_case(tmp_path, case)
    out_dir = tmp_path / "model"
    code, out, err = cli(capsys, "train", "--data", path, "--out", out_dir, "--hidden-size", "8")
    if not case.loads:
        assert_cli_error(code, err, case.error)
        assert not out_dir.exists()
        return
    assert code == 0, err
    assert ModelBundle.load(out_dir).feature_names == FEATURES
    if case.warning:
        assert re.search(case.warning, err), err


@pytest.mark.parametrize("case", [c for c in TRAINING if not c.loads], ids=lambda c: c.id)
def test_cli_feedback_with_a_bad_training_table(case, tmp_path, capsys):
    train = write_case(tmp_path, case)
    session = tmp_path / "session.csv"
    session.write_bytes(to_csv(session_frame()))
    code, out, err = cli(capsys, "feedback", "--train", train, "--session", session)
    assert_cli_error(code, err, case.error)


def test_cli_size_limit(tmp_path, capsys, bundle_dir):
    path = tmp_path / "huge.csv"
    with path.open("wb") as handle:
        handle.truncate(DEFAULT_MAX_BYTES + 1)
    code, _, err = cli(capsys, "feedback", "--model", bundle_dir, "--session", path)
    assert_cli_error(code, err, r"'huge\.csv' is 200\.0 MiB, over the 200\.0 MiB limit; split it")


@pytest.mark.parametrize("case", BUNDLES, ids=lambda c: c.id)
def test_cli_bundle(case, bundle_dir, other_bundle_dir, tmp_path, capsys):
    target = make_bundle_variant(bundle_dir, case, tmp_path / case.id, other_bundle_dir)
    session = tmp_path / "session.csv"
    session.write_bytes(to_csv(session_frame()))
    code, out, err = cli(capsys, "feedback", "--model", target, "--session", session)
    assert_cli_error(code, err, case.error)


@pytest.mark.parametrize(
    ("argv", "pattern"),
    [
        (["feedback", "--model", "{model}", "--session", "{tmp}/nope.csv"], r"File '.*nope\.csv' does not exist"),
        (["feedback", "--model", "{model}", "--session", "{tmp}"], r"is a folder, not a CSV file"),
        (["feedback", "--model", "{tmp}/nomodel", "--session", "{tmp}/x.csv"], r"Model directory .* does not exist"),
    ],
    ids=["missing_session", "folder_session", "missing_model"],
)
def test_cli_paths(argv, pattern, bundle_dir, tmp_path, capsys):
    code, _, err = cli(capsys, *[a.format(model=bundle_dir, tmp=tmp_path) for a in argv])
    assert_cli_error(code, err, pattern)


# -- a real process: no traceback reaches the terminal ---------------------------------------------------------


@pytest.mark.parametrize("kind", ["png_session", "pickle_session", "pickle_weights"])
def test_subprocess_exit_status_and_single_line(kind, bundle_dir, tmp_path):
    session = tmp_path / "session.csv"
    model = bundle_dir
    if kind == "png_session":
        session = write_case(tmp_path, BY_ID["png"])
    elif kind == "pickle_session":
        session.write_bytes(hostile_pickle())
    else:
        session.write_bytes(to_csv(session_frame()))
        model = make_bundle_variant(
            bundle_dir, next(b for b in BUNDLES if b.id == "weights_pickle"), tmp_path / "m", bundle_dir
        )
    env = {**os.environ, "PYTHONPATH": str(ROOT), "OMP_NUM_THREADS": "1"}
    env.pop("NNFB_DEBUG", None)
    proc = subprocess.run(
        [sys.executable, "-m", "nnfb", "feedback", "--model", str(model), "--session", str(session)],
        capture_output=True,
        text=True,
        cwd=ROOT,
        env=env,
        timeout=120,
    )
    lines = [ln for ln in proc.stderr.splitlines() if ln.strip()]
    assert proc.returncode == 2, proc.stderr
    assert len(lines) == 1 and lines[0].startswith("error: "), proc.stderr
    assert "Traceback" not in proc.stderr and proc.stdout == ""
    assert not PICKLE_MARKER.exists()


# -- the other commands that read files ------------------------------------------------------------------------

FORMAT_ERRORS = [
    "empty",
    "png",
    "pickle",
    "not_cp1252",
    "colon",
    "text_in_number",
    "label_unexpected",
    "unclosed_quote",
]


@pytest.mark.parametrize("case_id", [*FORMAT_ERRORS, "missing_column"])
def test_cli_report_session(case_id, bundle_dir, tmp_path, capsys):
    case = BY_ID[case_id]
    out = tmp_path / "report.html"
    code, _, err = cli(
        capsys, "report", "--model", bundle_dir, "--session", write_case(tmp_path, case), "--out", out, "--quiet"
    )
    assert_cli_error(code, err, case.error)
    assert not out.exists()


def test_cli_report_escapes_hostile_ids(bundle_dir, tmp_path, capsys):
    out = tmp_path / "report.html"
    # The hostile ids split the file into four (participant, session) pairs; a report is about one (issue 14).
    code, _, err = cli(
        capsys,
        "report",
        "--model",
        bundle_dir,
        "--session",
        write_case(tmp_path, BY_ID["hostile_ids"]),
        "--participant",
        "<script>alert(1)</script>",
        "--out",
        out,
        "--quiet",
    )
    assert code == 0, err
    html = out.read_text(encoding="utf-8")
    assert "<script>alert(1)" not in html and "&lt;script&gt;alert(1)" in html


@pytest.mark.parametrize("case_id", FORMAT_ERRORS)
def test_cli_sessions_import(case_id, tmp_path, capsys):
    case = BY_ID[case_id]
    code, _, err = cli(capsys, "sessions", "--db", tmp_path / "library.db", "import", write_case(tmp_path, case))
    assert_cli_error(code, err, case.error)


@pytest.mark.parametrize("case_id", ["empty", "png", "not_cp1252", "text_in_number", "train_no_label"])
def test_cli_benchmark_data(case_id, tmp_path, capsys):
    case = BY_ID[case_id]
    code, _, err = cli(capsys, "benchmark", "--data", write_case(tmp_path, case), "--no-progress")
    assert_cli_error(code, err, case.error)


@pytest.mark.parametrize(
    ("case_id", "pattern"),
    [
        ("missing_column", BY_ID["missing_column"].error),
        ("duplicate_column", BY_ID["duplicate_column"].error),
        ("colon", BY_ID["colon"].error),
        ("png", r"'standard input': line 1 is not UTF-8 text"),  # stream reads line by line: its own wording
        ("empty", r"'standard input' is empty; send a header line"),
    ],
)
def test_cli_stream_header(case_id, pattern, bundle_dir, capsys, monkeypatch):
    monkeypatch.setattr(sys, "stdin", io.TextIOWrapper(io.BytesIO(BY_ID[case_id].make()), encoding="utf-8"))
    code, _, err = cli(capsys, "stream", "--model", bundle_dir)
    assert_cli_error(code, err, pattern)


# -- schema files ------------------------------------------------------------------------------------------------


@pytest.mark.parametrize("case", SCHEMAS, ids=lambda c: c.id)
def test_cli_train_schema(case, tmp_path, capsys):
    schema = tmp_path / f"{case.id}.json"
    schema.write_bytes(case.text)
    data = write_case(tmp_path, BY_ID["train_numeric_labels"])
    code, _, err = cli(capsys, "train", "--data", data, "--schema", schema, "--out", tmp_path / "model")
    assert_cli_error(code, err, case.error)
