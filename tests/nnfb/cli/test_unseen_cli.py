"""The command line on stroke tables unlike the sample (``tests/nnfb/unseen_tables.py``), read as a user would."""

from __future__ import annotations

import json

import pytest

from tests.conftest import run_cli
from tests.nnfb import unseen_tables


@pytest.fixture(scope="module")
def files(tmp_path_factory):
    """Every unseen table on disk: name → (training CSV, session CSV)."""
    folder = tmp_path_factory.mktemp("unseen_cli")
    return {name: unseen_tables.write(build(), folder) for name, build in unseen_tables.ALL.items()}


def test_train_on_few_participants_says_how_the_accuracy_was_held_out(files, tmp_path, capsys):
    """4 participants, one expert: no participant can be held out whole, and the line must not claim one was
    (it printed 'strokes of participants not trained on ()')."""
    train, _ = files["imbalanced"]
    code, out, err = run_cli(capsys, "train", "--data", train, "--out", tmp_path / "model")
    assert code == 0, err
    line = next(line for line in out.splitlines() if line.startswith("Held-out accuracy"))
    assert "()" not in line and "not trained on" not in line
    assert "at random" in line and "fewer than 3 participants" in line


def test_train_on_imbalanced_classes_says_what_always_naming_the_majority_would_score(files, tmp_path, capsys):
    """About 90 % of the strokes are novice: 'Held-out accuracy 0.99' reads as a good model, but saying 'novice'
    every time would be right about 90 % of the time. The dashboard's sidebar says so (ui.sidebar.majority_words);
    the command line said nothing."""
    train, _ = files["imbalanced"]
    code, out, err = run_cli(capsys, "train", "--data", train, "--out", tmp_path / "model")
    assert code == 0, err
    line = next(line for line in out.splitlines() if line.startswith("Held-out accuracy"))
    assert "every time would be right" in line, line


def test_train_on_enough_participants_names_them(files, tmp_path, capsys):
    train, _ = files["three"]
    code, out, err = run_cli(capsys, "train", "--data", train, "--out", tmp_path / "model")
    assert code == 0, err
    line = next(line for line in out.splitlines() if line.startswith("Held-out accuracy"))
    assert "participants not trained on (E" in line and "at random" not in line
    beta_line = next(line for line in out.splitlines() if line.startswith("Advice weight of typical expert values"))
    advice = json.loads((tmp_path / "model" / "metadata.json").read_text())["advice"]
    assert f"β = {advice['plausibility']:g}:" in beta_line
    for beta, share in advice["plausibility_trials"]["on_edge"]:  # the evidence the choice was made on
        assert f"{beta:g}: {share:.0%}" in beta_line


@pytest.fixture(scope="module")
def wide_model(files, tmp_path_factory):
    from nnfb.cli import main

    out = tmp_path_factory.mktemp("wide_model") / "model"
    assert main(["train", "--data", str(files["wide"][0]), "--out", str(out)]) == 0
    return out


def test_stream_says_a_warning_once(files, wide_model, capsys, monkeypatch):
    """The model's training table and the streamed session both have 'trial_id' and 'notes' columns: the
    'Ignored column' warning was printed twice, identically, before the first answer."""
    import io
    import sys

    _, session = files["wide"]
    lines = session.read_text(encoding="utf-8").splitlines(keepends=True)[:6]
    monkeypatch.setattr(sys, "stdin", io.TextIOWrapper(io.BytesIO("".join(lines).encode())))
    code, out, err = run_cli(capsys, "stream", "--model", wide_model)
    assert code == 0, err
    lines = err.splitlines()
    assert len(lines) == len(set(lines)), err  # the model's table and the session each say theirs, once
    assert err.count("Ignored columns 'trial_id' and 'notes': they are not features of this model.") == 1, err
    assert len([json.loads(line) for line in out.splitlines()]) == 5


def test_sessions_import_takes_a_session_with_text_columns(files, tmp_path, capsys):
    """No model is involved in an import, so every column but the ids is a candidate feature: 'trial_id' and
    'notes' were refused as 'text where a number is expected'."""
    _, session = files["wide"]
    db = tmp_path / "library.db"
    code, out, err = run_cli(capsys, "sessions", "--db", db, "import", session)
    assert code == 0, err
    assert "Stored" in out and "trial_id" in err
    code, out, err = run_cli(capsys, "sessions", "--db", db, "export", "1", "--out", tmp_path / "back.csv")
    assert code == 0, err
    header = (tmp_path / "back.csv").read_text(encoding="utf-8").splitlines()[0]
    assert "n_corrections" in header and "notes" not in header


def test_feedback_and_report_on_eight_other_metrics_read_well(files, wide_model, tmp_path, capsys):
    """The 8-metric table end to end: units from the schema in every sentence, the count written as a count, the
    frozen metric never changed, and the report's HTML and JSON agree with the feedback records."""
    import re

    _, session = files["wide"]
    code, out, err = run_cli(capsys, "feedback", "--model", wide_model, "--session", session, "--max-changes", "2")
    assert code == 0, err
    records = json.loads(out)
    messages = [r["message"] for r in records]
    assert any("°" in m for m in messages) and any(" m/s³" in m or "µm" in m for m in messages)
    assert not any(c["feature"] == "magnification" for r in records for c in r["changes"])
    for message in messages:
        for fragment in re.findall(r"n corrections (?:from -?[\d.]+ )?to -?[\d.]+", message):
            assert "." not in fragment, message
    report = tmp_path / "report.json"
    code, _, err = run_cli(
        capsys, "report", "--model", wide_model, "--session", session, "--all-sessions", "--quiet", "--out", report
    )
    assert code == 0, err
    document = json.loads(report.read_text(encoding="utf-8"))
    assert len(document["records"]) == len(
        json.loads(run_cli(capsys, "feedback", "--model", wide_model, "--session", session)[1])
    )
    html = tmp_path / "report.html"
    code, _, err = run_cli(
        capsys, "report", "--model", wide_model, "--session", session, "--all-sessions", "--quiet", "--out", html
    )
    assert code == 0, err
    text = html.read_text(encoding="utf-8")
    assert "n corrections" in text and "0.0–4.0" not in text


def test_held_out_participants_with_line_breaks_in_their_ids_stay_on_the_accuracy_line(files, tmp_path, capsys):
    """Ids are the data's text: one with a line break or a tab ("E05\\nline2") broke the "Held-out accuracy" line
    in two; on one line it is written escaped, as every one-line value the command line prints."""
    import pandas as pd

    train, _ = files["three"]
    table = pd.read_csv(train)
    table["participant"] = table["participant"].astype(str) + "\nline2\tend"
    odd = tmp_path / "odd_ids.csv"
    table.to_csv(odd, index=False)
    code, out, err = run_cli(capsys, "train", "--data", odd, "--out", tmp_path / "model")
    assert code == 0, err
    line = next(line for line in out.splitlines() if line.startswith("Held-out accuracy"))
    assert "participants not trained on (E" in line and "\\x0aline2\\x09end" in line, line
    assert not any(line.startswith("line2") for line in out.splitlines())
