"""Imports on demand (issue 16): each sub-command imports only what it uses. ``--help`` (top level and every
command's) imports none of torch, scikit-learn, scipy, plotly or streamlit; ``feedback --method nnfb`` and ``stream``
with a saved model (bundle format 2: the network in nn.npz, rated with numpy) import none of torch, scikit-learn,
plotly or streamlit, and should not need scipy either."""

from __future__ import annotations

import json
import os
import subprocess
import sys

import pytest

from nnfb.cli import available_commands
from tests.conftest import ROOT
from tests.nnfb.cli.helpers import on_session

HEAVY = ("torch", "sklearn", "scipy", "plotly", "streamlit")
# Runs the command line in-process, then records which of HEAVY it imported (a command's own output is untouched).
PROBE = f"""
import json, os, sys
from nnfb.cli import main
try:
    main(sys.argv[1:])
except SystemExit:
    pass
with open(os.environ["NNFB_IMPORT_PROBE"], "w") as handle:
    json.dump(sorted(m for m in {HEAVY!r} if m in sys.modules), handle)
"""


def imported(tmp_path, *argv: str, stdin: bytes = b"") -> list[str]:
    probe = tmp_path / "imported.json"
    done = subprocess.run(
        [sys.executable, "-c", PROBE, *argv],
        input=stdin,
        capture_output=True,
        cwd=ROOT,
        timeout=300,
        env={**os.environ, "PYTHONPATH": str(ROOT), "NNFB_IMPORT_PROBE": str(probe)},
    )
    assert probe.exists(), done.stderr.decode()
    return json.loads(probe.read_text())


@pytest.mark.parametrize(
    "argv",
    [
        [],
        ["--help"],
        ["--version"],
        *([c, "--help"] for c in available_commands()),
        ["sessions", "import", "--help"],
        ["frobnicate"],
    ],
    ids=" ".join,
)
def test_help_imports_none_of_the_heavy_libraries(argv, tmp_path):
    assert imported(tmp_path, *argv) == []


@pytest.fixture(scope="module")
def session_csv(small_table, tmp_path_factory):
    """One trainee's session (a report is about one session)."""
    path = tmp_path_factory.mktemp("imports") / "session.csv"
    frame = small_table.frame.drop(columns=["label"])
    frame[frame["participant"] == frame["participant"].iloc[0]].iloc[:40].to_csv(path, index=False)
    return path


def feedback_imports(saved_bundle, session_csv, tmp_path) -> list[str]:
    argv = on_session("feedback", saved_bundle, session_csv, "--method", "nnfb", "--out", tmp_path / "f.json")
    found = imported(tmp_path, *argv)
    assert (tmp_path / "f.json").is_file()
    return found


def stream_imports(saved_bundle, session_csv, tmp_path) -> list[str]:
    return imported(tmp_path, "stream", "--model", str(saved_bundle), stdin=session_csv.read_bytes())


@pytest.mark.parametrize("command", [feedback_imports, stream_imports], ids=["feedback", "stream"])
def test_inference_with_a_saved_model_never_imports_torch_sklearn_plotly_or_streamlit(
    command, saved_bundle, session_csv, tmp_path
):
    found = command(saved_bundle, session_csv, tmp_path)
    assert not set(found) & {"torch", "sklearn", "plotly", "streamlit"}, found


@pytest.mark.parametrize("command", [feedback_imports, stream_imports], ids=["feedback", "stream"])
def test_inference_with_nnfb_imports_no_scipy(command, saved_bundle, session_csv, tmp_path):
    assert "scipy" not in command(saved_bundle, session_csv, tmp_path)


def test_the_probe_sees_what_a_command_imports(saved_bundle, session_csv, tmp_path):
    """The report renders plotly figures: the probe must see plotly there (else the tests above prove nothing)."""
    argv = on_session("report", saved_bundle, session_csv, "--out", tmp_path / "r.html", "--quiet")
    found = imported(tmp_path, *argv)
    assert (tmp_path / "r.html").is_file() and "plotly" in found
