"""``python -m nnfb strokes``: a raw log in, a stroke table out; bad input exits 2 with one line on stderr."""

from __future__ import annotations

import os
import stat
from pathlib import Path

import pytest

from nnfb.cli import build_parser
from nnfb.data import load_strokes
from tests.conftest import run_cli

SAMPLE_LOG = Path(__file__).resolve().parents[3] / "sample_data" / "raw" / "expert_E03_30hz.csv"


def test_strokes_writes_a_table_the_other_commands_read(tmp_path, capsys):
    out = tmp_path / "deep" / "strokes.csv"
    code, stdout, err = run_cli(capsys, "strokes", "--log", str(SAMPLE_LOG), "--out", str(out))
    assert code == 0, err
    table = load_strokes(out)
    assert len(table) > 40 and {"participant", "session", "stroke", "time"} <= set(table.frame.columns)
    assert "drill_force" in table.feature_names
    assert stdout.startswith(f"Found {len(table)} strokes in 1 session of expert_E03_30hz.csv")
    assert err == ""
    assert [p.name for p in out.parent.iterdir()] == ["strokes.csv"]  # no temporary file left behind


def test_rate_option_overrides_the_log_rate(tmp_path, capsys):
    code, stdout, _ = run_cli(
        capsys, "strokes", "--log", str(SAMPLE_LOG), "--out", str(tmp_path / "s.csv"), "--rate", "30"
    )
    assert code == 0 and "at 30 Hz" in stdout


@pytest.mark.parametrize(
    ("content", "extra", "match"),
    [
        ("time,x,y\n0,1,2\n", [], "column 'z' is missing"),
        ("time,x,y,z\n0,0,0,0\n0,0,0,0\n", [], "repeats line 2"),
        ("time,x,y,z\n" + "".join(f"{i / 30},1,1,1\n" for i in range(90)), [], "no strokes found"),
        ("time,x,y,z\n0,0,0,0\n0.1,1,0,0\n", ["--rate", "-5"], "must be a number in (0, 100000], got '-5'"),
    ],
)
def test_bad_input_exits_2_with_one_line(tmp_path, capsys, content, extra, match):
    log = tmp_path / "bad.csv"
    log.write_text(content)
    out = tmp_path / "out.csv"
    code, stdout, err = run_cli(capsys, "strokes", "--log", str(log), "--out", str(out), *extra)
    assert code == 2 and stdout == ""
    assert err.count("\n") == 1 and err.startswith("error: ") and match in err
    assert not out.exists()


def test_refuses_to_overwrite_the_log(tmp_path, capsys):
    log = tmp_path / "log.csv"
    log.write_bytes(SAMPLE_LOG.read_bytes())
    code, _, err = run_cli(capsys, "strokes", "--log", str(log), "--out", str(log))
    assert code == 2 and "is the raw log itself" in err
    assert log.read_bytes() == SAMPLE_LOG.read_bytes()


def test_a_missing_option_exits_2_and_help_lists_the_command(capsys):
    code, stdout, err = run_cli(capsys, "strokes", "--log", str(SAMPLE_LOG))
    assert code == 2 and stdout == "" and err.count("\n") == 1 and "--out" in err
    assert "strokes" in build_parser().format_help()


@pytest.mark.parametrize("rate", ["nan", "inf", "1e300", "0", "-5", "fast"])
def test_a_rate_that_is_no_rate_is_refused_as_stream_refuses_it(tmp_path, capsys, rate):
    """strokes --rate takes the values stream --rate takes (a number in (0, 100000] Hz): '--rate inf' said "cannot
    tell the sample rate (fewer than two samples per session)" and '--rate 1e300' was an internal error."""
    code, stdout, err = run_cli(
        capsys, "strokes", "--log", str(SAMPLE_LOG), "--out", str(tmp_path / "s.csv"), f"--rate={rate}"
    )
    assert code == 2 and stdout == "" and err.count("\n") == 1
    assert f"--rate must be a number in (0, 100000], got '{rate}'" in err
    assert not (tmp_path / "s.csv").exists()


def test_a_rate_far_from_the_logs_own_warns(tmp_path, capsys):
    """--rate sets the segmentation's windows in samples; one far from the rate the log's time stamps show (100 Hz
    given for a 30 Hz log) cuts its strokes with windows three times too short, and nothing said so."""
    code, stdout, err = run_cli(
        capsys, "strokes", "--log", str(SAMPLE_LOG), "--out", str(tmp_path / "s.csv"), "--rate", "100"
    )
    assert code == 0 and "at 100 Hz" in stdout
    assert "--rate" not in err  # the library's words: it does not know the option
    assert (
        "is sampled at about 30 Hz, but the segmentation was told 100 Hz: its windows, counted in samples of that rate, last 3.3 times"
        in err
    )
    code, _, err = run_cli(
        capsys, "strokes", "--log", str(SAMPLE_LOG), "--out", str(tmp_path / "t.csv"), "--rate", "31"
    )
    assert code == 0 and err == ""


def test_the_stroke_table_is_written_with_an_ordinary_new_files_mode(tmp_path, capsys):
    """As every other output (nnfb.files): it was 0600, mkstemp's private mode."""
    old = os.umask(0o022)
    try:
        code, _, err = run_cli(capsys, "strokes", "--log", str(SAMPLE_LOG), "--out", str(tmp_path / "s.csv"))
    finally:
        os.umask(old)
    assert code == 0, err
    assert stat.S_IMODE((tmp_path / "s.csv").stat().st_mode) == 0o644


def test_one_stroke_is_counted_as_a_sentence_says_it(tmp_path, capsys):
    """'Found 1 strokes' read as the sidebar's '1 strokes' did before ad49c40."""
    log = tmp_path / "one.csv"
    x = [0.0] * 18 + [15 / 30 * (i + 1) for i in range(12)] + [6.0] * 18  # rest, one 0.4 s sweep at 15 mm/s, rest
    log.write_text("time,x,y,z\n" + "".join(f"{i / 30:.4f},{v:.4f},0,0\n" for i, v in enumerate(x)))
    code, stdout, err = run_cli(capsys, "strokes", "--log", str(log), "--out", str(tmp_path / "s.csv"))
    assert code == 0, err
    assert stdout.startswith("Found 1 stroke in 1 session of one.csv (48 samples at 30 Hz)")
