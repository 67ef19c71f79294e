"""``feedback`` in chunks (nnfb/cli/feedback.py): a long session's output equals one library call's."""

from __future__ import annotations

import io
import json

import numpy as np
import pytest

import nnfb.cli.feedback as feedback_cli
from nnfb.bundle import ModelBundle
from nnfb.cli import main
from nnfb.data import load_strokes
from nnfb.methods import get_method
from nnfb.methods.nnfb import NNFB
from nnfb.results import NOVICE_THRESHOLD
from tests.conftest import make_table

BLOCK = 16  # NNFB's chunk, made small so that a 300-stroke session is cut several times


@pytest.fixture
def small_blocks(monkeypatch):
    monkeypatch.setattr(NNFB, "chunk_size", BLOCK)
    monkeypatch.setattr(NNFB, "batch_block", BLOCK)


@pytest.fixture(scope="module")
def session_csv(tmp_path_factory):
    path = tmp_path_factory.mktemp("chunks") / "session.csv"
    make_table(n=300, seed=9).frame.drop(columns=["label"]).to_csv(path, index=False)
    return path


def _feedback(saved_bundle, session_csv, out, *extra):
    assert (
        main(["feedback", "--model", str(saved_bundle), "--session", str(session_csv), "--out", str(out), *extra]) == 0
    )
    return out.read_text(encoding="utf-8")


def _without_seconds(records: list[dict]) -> list[dict]:
    return [{k: v for k, v in r.items() if k != "seconds"} for r in records]


def _rounded(value):
    """Numbers to 10 significant digits: the network's matrix products round the last bits of a stroke's
    probability differently for another number of rows (BLAS blocking); every target and change is the same."""
    if isinstance(value, float):
        return float(f"{value:.10g}")
    if isinstance(value, dict):
        return {k: _rounded(v) for k, v in value.items()}
    if isinstance(value, list):
        return [_rounded(v) for v in value]
    return value


@pytest.mark.parametrize("extra", [(), ("--all-strokes",)])
def test_chunked_json_equals_one_call(saved_bundle, session_csv, tmp_path, monkeypatch, small_blocks, extra):
    whole = _feedback(saved_bundle, session_csv, tmp_path / "whole.json", *extra)
    monkeypatch.setattr(feedback_cli, "CHUNK_STROKES", 40)
    chunked = _feedback(saved_bundle, session_csv, tmp_path / "chunked.json", *extra)
    assert _rounded(_without_seconds(json.loads(chunked))) == _rounded(_without_seconds(json.loads(whole)))
    assert len(json.loads(whole)) == 300


def test_chunked_csv_has_one_header_and_the_rows_of_one_call(
    saved_bundle, session_csv, tmp_path, monkeypatch, small_blocks
):
    import pandas as pd

    _feedback(saved_bundle, session_csv, tmp_path / "w.csv", "--format", "csv")
    whole = pd.read_csv(tmp_path / "w.csv")
    monkeypatch.setattr(feedback_cli, "CHUNK_STROKES", 40)
    _feedback(saved_bundle, session_csv, tmp_path / "c.csv", "--format", "csv")
    chunked = pd.read_csv(tmp_path / "c.csv")
    assert list(chunked["row"]) == list(range(300))
    pd.testing.assert_frame_equal(chunked.drop(columns="seconds"), whole.drop(columns="seconds"), rtol=1e-10)


def _check_cuts(chunks, searched, size):
    """Every cut falls where the searched strokes before it are a multiple of BLOCK; a chunk is longer than
    ``size`` rows only when no such place lies within ``size`` rows of its start, and then ends at the first one."""
    n = len(searched)
    assert np.array_equal(np.concatenate(chunks), np.arange(n))
    before = np.concatenate([[0], np.cumsum(searched)])
    for chunk in chunks:
        start, stop = int(chunk[0]), int(chunk[-1]) + 1
        assert stop == n or before[stop] % BLOCK == 0
        if stop - start > size:
            assert all(before[p] % BLOCK for p in range(start + 1, stop))
        elif stop < n:  # not cut earlier than it could have been
            assert all(before[p] % BLOCK for p in range(stop + 1, min(start + size, n) + 1))


def test_cuts_fall_after_whole_blocks_of_searched_strokes(saved_bundle, session_csv, small_blocks):
    bundle = ModelBundle.load(saved_bundle)
    session = load_strokes(session_csv, features=bundle.feature_names, schema=bundle.schema)
    chunks = feedback_cli.chunk_rows(bundle, session, get_method("nnfb"), True, 40)
    assert len(chunks) > 2
    searched = bundle.model("nn").expert_probability(bundle.scale(session.X)) < NOVICE_THRESHOLD
    _check_cuts(chunks, searched, 40)


def test_a_stretch_of_expert_like_strokes_is_cut_by_rows(saved_bundle, session_csv, tmp_path, small_blocks):
    """The bug at 1M strokes: a chunk held 20,000 *searched* strokes, and a stretch of strokes the model rates
    expert (each still a record) made it 168,000 rows long. Here the expert-like strokes come first."""
    bundle = ModelBundle.load(saved_bundle)
    session = load_strokes(session_csv, features=bundle.feature_names, schema=bundle.schema)
    p = bundle.model("nn").expert_probability(bundle.scale(session.X))
    n_expert = int((p >= NOVICE_THRESHOLD).sum())
    assert n_expert > 3 * 40
    sorted_csv = tmp_path / "experts_first.csv"
    session.frame.iloc[np.argsort(-p, kind="stable")].to_csv(sorted_csv, index=False)
    session = load_strokes(sorted_csv, features=bundle.feature_names, schema=bundle.schema)
    searched = bundle.model("nn").expert_probability(bundle.scale(session.X)) < NOVICE_THRESHOLD
    chunks = feedback_cli.chunk_rows(bundle, session, get_method("nnfb"), True, 40)
    _check_cuts(chunks, searched, 40)
    assert [len(c) for c in chunks[: n_expert // 40]] == [40] * (n_expert // 40)
    assert max(len(c) for c in chunks) <= 40 + BLOCK


def test_methods_cut_anywhere_and_uncut_methods(saved_bundle, session_csv, monkeypatch):
    bundle = ModelBundle.load(saved_bundle)
    session = load_strokes(session_csv, features=bundle.feature_names, schema=bundle.schema)
    rr = get_method("rr")  # batch_block 1: plain chunks of the size
    assert [len(c) for c in feedback_cli.chunk_rows(bundle, session, rr, True, 128)] == [128, 128, 44]
    monkeypatch.setattr(type(rr), "batch_block", None)  # a method whose targets depend on the whole batch
    assert [len(c) for c in feedback_cli.chunk_rows(bundle, session, rr, True, 128)] == [300]


def _whole_text(runs, fmt: str) -> str:
    """What ``feedback`` wrote before it streamed: the chunks' texts assembled whole (the code it replaced)."""
    from nnfb.export import frame_to_csv, to_json
    from nnfb.results import FeedbackRun

    parts: list[str] = []
    for run_ in runs:
        if len(run_):
            if fmt == "json":
                parts.append(to_json(run_.to_records())[2:-2])
            else:
                text = frame_to_csv(run_.to_frame())
                parts.append(text if not parts else text.split("\n", 1)[1])
    if fmt == "json":
        return "[\n" + ",\n".join(parts) + "\n]" if parts else "[]"
    return "".join(parts) if parts else frame_to_csv(FeedbackRun(()).to_frame())


@pytest.fixture
def recorded_runs(monkeypatch):
    """Every FeedbackRun the command computes, in order (so that the old text can be built from the same ones)."""
    import nnfb.feedback

    runs: list = []
    real = nnfb.feedback.generate_feedback

    def recording(*args, **kwargs):
        runs.append(real(*args, **kwargs))
        return runs[-1]

    monkeypatch.setattr(nnfb.feedback, "generate_feedback", recording)
    return runs


@pytest.mark.parametrize("fmt", ["json", "csv"])
@pytest.mark.parametrize("methods", [("nnfb",), ("nnfb", "nnfb-paper")])
def test_streamed_output_has_the_bytes_of_the_whole_text(
    saved_bundle, session_csv, tmp_path, monkeypatch, small_blocks, recorded_runs, fmt, methods, capsys
):
    monkeypatch.setattr(feedback_cli, "CHUNK_STROKES", 40)
    out = tmp_path / f"out.{fmt}"
    out.write_text("an older output")
    args = ["--format", fmt, "--method", ",".join(methods)]
    _feedback(saved_bundle, session_csv, out, *args)
    assert len(recorded_runs) > 2 * len(methods)  # several chunks per method, each written on its own
    assert out.read_bytes() == _whole_text(recorded_runs, fmt).encode("utf-8")
    assert [p.name for p in tmp_path.iterdir()] == [out.name]  # the temporary file was renamed into place

    recorded_runs.clear()
    capsys.readouterr()
    assert main(["feedback", "--model", str(saved_bundle), "--session", str(session_csv), *args]) == 0
    text = _whole_text(recorded_runs, fmt)
    assert capsys.readouterr().out == (text if text.endswith("\n") else text + "\n")


def test_a_failure_after_some_chunks_leaves_the_old_file_and_no_debris(
    saved_bundle, session_csv, tmp_path, monkeypatch, small_blocks, recorded_runs, capsys
):
    import nnfb.feedback
    from nnfb.errors import InputError

    monkeypatch.setattr(feedback_cli, "CHUNK_STROKES", 40)
    recording = nnfb.feedback.generate_feedback

    def failing(*args, **kwargs):
        if len(recorded_runs) == 3:
            raise InputError("a failure in the fourth chunk")
        return recording(*args, **kwargs)

    monkeypatch.setattr(nnfb.feedback, "generate_feedback", failing)
    out = tmp_path / "out.json"
    out.write_text("the previous output")
    assert main(["feedback", "--model", str(saved_bundle), "--session", str(session_csv), "--out", str(out)]) == 2
    assert "a failure in the fourth chunk" in capsys.readouterr().err
    assert out.read_text() == "the previous output"
    assert [p.name for p in tmp_path.iterdir()] == ["out.json"]


class _Terminal(io.StringIO):
    def isatty(self) -> bool:
        return True


def test_a_bar_on_a_terminal_only_and_a_terminal_gets_the_output_after_it(
    saved_bundle, session_csv, tmp_path, monkeypatch, recorded_runs
):
    """On a terminal, stderr shows the strokes done; the output, streamed to a file or a pipe, comes whole after
    the bar on a terminal standard output (never interleaved with the bar's redraws)."""
    monkeypatch.setattr(feedback_cli, "CHUNK_STROKES", 100)
    terminal_err, terminal_out = _Terminal(), _Terminal()
    monkeypatch.setattr("sys.stderr", terminal_err)
    monkeypatch.setattr("sys.stdout", terminal_out)
    assert main(["feedback", "--model", str(saved_bundle), "--session", str(session_csv), "--format", "csv"]) == 0
    assert "feedback" in terminal_err.getvalue() and "300/300" in terminal_err.getvalue()
    assert terminal_out.getvalue() == _whole_text(recorded_runs, "csv")

    piped = io.StringIO()  # not a terminal: no bar at all
    monkeypatch.setattr("sys.stderr", piped)
    assert (
        main(["feedback", "--model", str(saved_bundle), "--session", str(session_csv), "--out", str(tmp_path / "f")])
        == 0
    )
    assert "300/300" not in piped.getvalue() and "stroke/s" not in piped.getvalue()


@pytest.mark.parametrize("terminal", [True, False])
def test_a_large_session_shows_a_reading_bar_on_a_terminal_only(
    saved_bundle, session_csv, tmp_path, monkeypatch, terminal
):
    import nnfb.cli.inputs

    monkeypatch.setattr(nnfb.cli.inputs, "READING_BAR_BYTES", 0)  # this small session counts as large
    err = _Terminal() if terminal else io.StringIO()
    monkeypatch.setattr("sys.stderr", err)
    out = tmp_path / "fb.json"
    assert main(["feedback", "--model", str(saved_bundle), "--session", str(session_csv), "--out", str(out)]) == 0
    assert (f"reading {session_csv.name}" in err.getvalue()) is terminal, err.getvalue()
    assert json.loads(out.read_text(encoding="utf-8"))  # the feedback itself is unchanged by the bar
