"""``python -m nnfb stream``: every line answered while input is open, bad lines survived, a clean end of input and
a quiet stop when the reader hangs up, CR/LF/CRLF line ends read as the loader reads them, one-line errors."""

from __future__ import annotations

import io
import json
import os
import select
import subprocess
import sys
import time
from pathlib import Path

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from nnfb.data import StrokeTable
from nnfb.results import RECORD_KEYS
from tests.conftest import ROOT, make_table
from tests.nnfb.test_stream import session_lines


@pytest.fixture(scope="module")
def session() -> StrokeTable:
    return make_table(n=120, seed=7)


# -- the command --------------------------------------------------------------------------------------------------


def stream_command(model: Path, *options: str) -> list[str]:
    return [sys.executable, "-m", "nnfb", "stream", "--model", str(model), *options]


def environment() -> dict[str, str]:
    return {**os.environ, "PYTHONPATH": str(ROOT), "NNFB_TORCH_THREADS": "1"}


def stream_process(model: Path) -> subprocess.Popen:
    """``python -m nnfb stream --model model`` with unbuffered pipes to all three standard streams."""
    return subprocess.Popen(
        stream_command(model),
        stdin=subprocess.PIPE,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        cwd=ROOT,
        env=environment(),
        bufsize=0,
    )


def test_command_answers_every_line_survives_bad_ones_and_ends_cleanly(saved_bundle, session):
    lines = session_lines(session, 25)
    bad = ["N01,S1,x,0.3,abc,30,100,0.4,0.9,0.3\n", "1,2\n", "N01,S1,y,0.3,nan,30,100,0.4,0.9,0.3\n"]
    text = "".join(lines[:10] + bad + lines[10:])
    done = subprocess.run(
        stream_command(saved_bundle), input=text.encode(), capture_output=True, cwd=ROOT, env=environment(), timeout=120
    )
    assert done.returncode == 0, done.stderr.decode()
    assert done.stderr == b""
    out = [json.loads(line) for line in done.stdout.decode().splitlines()]
    assert len(out) == 28
    assert [r["line"] for r in out] == list(range(2, 30))
    errors = [r for r in out if "error" in r]
    assert [e["line"] for e in errors] == [11, 12, 13]
    assert "has text 'abc' on line 11" in errors[0]["error"] and "2 fields" in errors[1]["error"]
    assert "NaN value, first on line 13" in errors[2]["error"]
    good = [r for r in out if "error" not in r]
    assert [r["stroke"] for r in good] == session.stroke_ids()[:25]
    for record in good:
        assert set(RECORD_KEYS) <= set(record) and record["method"] == "nnfb"
        assert 0 <= record["latency_ms"] < 1000, "the paper's real-time limit is 1 s"


def test_command_bad_header_exits_2_with_one_line(saved_bundle):
    done = subprocess.run(
        stream_command(saved_bundle),
        input=b"a,b,c\n1,2,3\n",
        capture_output=True,
        cwd=ROOT,
        env=environment(),
        timeout=120,
    )
    assert done.returncode == 2 and done.stdout == b""
    err = done.stderr.decode().strip().splitlines()
    assert len(err) == 1 and err[0].startswith("error: 'standard input': column 'stroke_length' is missing")


@pytest.mark.parametrize("options", [(), ("--raw", "--rate", "30")], ids=["strokes", "raw"])
def test_command_with_standard_input_closed_exits_2_with_one_line(saved_bundle, options):
    """``stream <&-`` (a launcher that closed fd 0): Python's ``sys.stdin`` is None. It said "internal error:
    AttributeError: 'NoneType' object has no attribute 'buffer'" (exit 1), after loading the model."""
    done = subprocess.run(
        stream_command(saved_bundle, *options),
        capture_output=True,
        cwd=ROOT,
        env=environment(),
        timeout=120,
        preexec_fn=lambda: os.close(0),
    )
    err = done.stderr.decode().strip().splitlines()
    assert done.returncode == 2 and done.stdout == b"", err
    assert len(err) == 1 and err[0].startswith("error: Standard input is closed; the stream reads"), err


def test_command_answers_each_line_while_input_is_open_and_stops_quietly_on_hang_up(saved_bundle, session):
    """A simulator waits for the answer to a stroke: it must come while standard input is still open. A reader
    that goes away (like '| head -3') ends the command quietly with status 0."""
    lines = session_lines(session, 120)
    process = stream_process(saved_bundle)
    try:
        process.stdin.write(lines[0].encode())
        for number, line in enumerate(lines[1:4], start=2):
            process.stdin.write(line.encode())
            record = json.loads(read_line(process.stdout.fileno(), timeout=60))  # while stdin stays open
            assert record["line"] == number and record["latency_ms"] >= 0
        process.stdout.close()  # the reader hangs up
        try:
            process.stdin.write("".join(lines[4:]).encode())
            process.stdin.close()
        except BrokenPipeError:  # the command already ended: nothing more to feed
            pass
        assert process.wait(timeout=60) == 0
        assert process.stderr.read() == b""
    finally:
        if process.poll() is None:
            process.kill()


def read_line(fd: int, timeout: float) -> bytes:
    """One line from a pipe, failing (not hanging) if it does not come within ``timeout`` seconds."""
    data = b""
    deadline = time.monotonic() + timeout
    while not data.endswith(b"\n"):
        ready, _, _ = select.select([fd], [], [], max(0.0, deadline - time.monotonic()))
        assert ready, f"no answer within {timeout} s (got {data!r}): the command did not flush its line"
        chunk = os.read(fd, 65536)
        assert chunk, "the command ended before answering"
        data += chunk
    return data


def test_command_applies_constraint_options_and_rejects_bad_ones_before_reading(
    saved_bundle, session, capsys, monkeypatch
):
    from nnfb.cli import main

    text = "".join(session_lines(session, 30)).encode()
    monkeypatch.setattr(sys, "stdin", io.TextIOWrapper(io.BytesIO(text)))
    assert main(["stream", "--model", str(saved_bundle), "--freeze", "acceleration,drill_speed"]) == 0
    out = [json.loads(line) for line in capsys.readouterr().out.splitlines()]
    assert len(out) == 30 and any(r["changes"] for r in out)
    assert all(c["feature"] not in ("acceleration", "drill_speed") for r in out for c in r["changes"])
    monkeypatch.setattr(sys, "stdin", io.TextIOWrapper(io.BytesIO(text)))
    assert main(["stream", "--model", str(saved_bundle), "--bound", "drill_force=0.9:0.1"]) == 2
    captured = capsys.readouterr()
    assert captured.out == "" and len(captured.err.strip().splitlines()) == 1


# -- line ends and terminals ----------------------------------------------------------------------------------


@pytest.mark.parametrize("ending", ["\r", "\r\n", "mixed"])
def test_command_reads_cr_and_crlf_line_ends_like_the_loader(saved_bundle, session, ending):
    """CR-only input used to lose every stroke silently; every line end the loader reads, the stream reads."""
    from nnfb.data import load_strokes

    lines = [line.rstrip("\n") for line in session_lines(session, 20)]
    ends = ["\r", "\n", "\r\n"] * 7 if ending == "mixed" else [ending] * 21
    data = "".join(line + end for line, end in zip(lines, ends, strict=False)).encode()
    done = subprocess.run(
        stream_command(saved_bundle), input=data, capture_output=True, cwd=ROOT, env=environment(), timeout=120
    )
    assert done.returncode == 0 and done.stderr == b"", done.stderr.decode()
    out = [json.loads(line) for line in done.stdout.decode().splitlines()]
    assert [r["stroke"] for r in out] == session.stroke_ids()[:20]
    assert [r["line"] for r in out] == list(range(2, 22))
    assert len(load_strokes(data, name="same.csv")) == len(out)


def test_a_line_ended_by_cr_is_answered_at_once(saved_bundle, session):
    """A simulator that ends its lines with CR must not wait for an LF that never comes."""
    lines = [line.rstrip("\n") + "\r" for line in session_lines(session, 5)]
    process = stream_process(saved_bundle)
    try:
        process.stdin.write(lines[0].encode())
        for number, line in enumerate(lines[1:], start=2):
            process.stdin.write(line.encode())
            assert json.loads(read_line(process.stdout.fileno(), timeout=60))["line"] == number
        process.stdin.close()
        assert process.wait(timeout=60) == 0
    finally:
        if process.poll() is None:
            process.kill()


class _Chunks(io.RawIOBase):
    """A pipe that hands out its bytes in the given sizes (as a pipe does when the writer is slow)."""

    def __init__(self, data: bytes, sizes: list[int]) -> None:
        self.data, self.position, self.sizes = data, 0, iter(sizes)

    def read1(self, size: int = -1) -> bytes:
        step = min(size, next(self.sizes, 1 << 16))
        out = self.data[self.position : self.position + step]
        self.position += len(out)
        return out


def universal_lines(data: bytes) -> list[bytes]:
    parts = data.replace(b"\r\n", b"\n").replace(b"\r", b"\n").split(b"\n")
    return [part + b"\n" for part in parts[:-1]] + ([parts[-1]] if parts[-1] else [])


@settings(max_examples=300, derandomize=True, deadline=None)
@given(
    st.lists(st.sampled_from([b"a", b"1.5", b",", b"\r", b"\n", b"\r\n", b"\xc3\xa9"]), max_size=40),
    st.lists(st.integers(1, 6), min_size=40, max_size=40),
)
def test_read_lines_splits_at_cr_lf_and_crlf_whatever_the_reads(parts, sizes):
    from nnfb.cli.stream import read_lines

    data = b"".join(parts)
    assert list(read_lines(_Chunks(data, sizes))) == universal_lines(data)


def test_read_lines_cuts_a_line_over_the_limit_and_goes_on():
    from nnfb.cli.stream import read_lines
    from nnfb.stream import MAX_LINE_LENGTH

    data = b"h\n" + b"x" * (3 * MAX_LINE_LENGTH) + b"\rok\r\n"
    got = list(read_lines(io.BytesIO(data)))
    assert got[0] == b"h\n" and got[-1] == b"ok\n" and len(got) == 3
    assert len(got[1]) > MAX_LINE_LENGTH  # reported by the stream as too long


class _TerminalBytes(io.BytesIO):
    def isatty(self) -> bool:
        return True


class _Terminal(io.TextIOWrapper):
    def isatty(self) -> bool:
        return True


def test_ids_with_control_characters_are_escaped_on_a_terminal(saved_bundle, session, monkeypatch, tmp_path):
    """JSON escapes C0 controls but not C1 (\\x9b is a CSI to some terminals), CSV escapes none: on a terminal
    the command line escapes them all (in a file or a pipe the data stays as it is)."""
    from nnfb.cli import main

    frame = session.frame.drop(columns=["label"]).iloc[:6].astype({"participant": object})
    frame.loc[0, "participant"] = "N07\x1b]0;owned\x07\x1b[2J\x9b1m"
    text = frame.to_csv(index=False).encode()
    (tmp_path / "s.csv").write_bytes(text)
    for argv in (
        ["stream", "--model", str(saved_bundle), "--all-strokes"],
        [
            "feedback",
            "--model",
            str(saved_bundle),
            "--session",
            str(tmp_path / "s.csv"),
            "--format",
            "csv",
            "--all-strokes",
        ],
    ):
        terminal = _Terminal(_TerminalBytes(), encoding="utf-8")
        monkeypatch.setattr(sys, "stdin", io.TextIOWrapper(io.BytesIO(text)))
        monkeypatch.setattr(sys, "stdout", terminal)
        assert main(argv) == 0
        terminal.flush()
        shown = terminal.buffer.getvalue().decode()
        assert "\x1b" not in shown and "\x07" not in shown and "\x9b" not in shown
        assert "\\u001b]0;owned" in shown or "\\x1b]0;owned" in shown
