"""Outputs never destroy inputs (issue 15): every file the command line writes goes to a temporary file that is
renamed into place; an output onto an input (also through a link), into a model bundle, onto a session library
or a folder is refused with exit 2 and one line before any work; ``train --out`` checks its destination before
training; a full disk and a closed standard output are one line, never a traceback."""

from __future__ import annotations

import errno
import os
import re
import shutil
import sqlite3
import subprocess
import sys
from pathlib import Path

import pytest

import nnfb.bundle
import nnfb.files
from nnfb.bundle import ModelBundle
from nnfb.cli import main
from nnfb.cli.outputs import check_bundle_destination, check_outputs, terminal_text, write_output
from nnfb.errors import InputError
from nnfb.schema import Schema
from tests.conftest import ROOT, cli_files, run_cli
from tests.nnfb.cli.helpers import on_session


@pytest.fixture(scope="module")
def inputs(tmp_path_factory, small_table, saved_bundle):
    folder = tmp_path_factory.mktemp("outputs")
    train, session = cli_files(folder, small_table, 30)
    schema = folder / "schema.json"  # found next to train.csv and session.csv by the loader
    Schema.infer(small_table.feature_names).save(schema)
    db = folder / "library.db"
    assert main(["sessions", "--db", str(db), "import", str(session)]) == 0
    return {"train": train, "session": session, "schema": schema, "model": saved_bundle, "db": db, "folder": folder}


def snapshot(paths) -> dict[Path, bytes]:
    out = {}
    for path in paths:
        path = Path(path)
        for file in [path] if path.is_file() else sorted(p for p in path.rglob("*") if p.is_file()):
            out[file] = file.read_bytes()
    return out


@pytest.fixture
def no_training(monkeypatch):
    def refuse(*args, **kwargs):
        raise AssertionError("trained before the output was checked")

    monkeypatch.setattr(nnfb.bundle, "train_bundle", refuse)


# feedback --model {model} --session {session} --out TARGET, by case: (TARGET, the error)
FEEDBACK_ONTO = {
    "session": ("{session}", r"--out '.*session\.csv' is the input --session; writing it would destroy that file"),
    "metadata": ("{model}/metadata.json", r"--out '.*metadata\.json' is inside the model bundle --model"),
    "weights_via_dotdot": ("{model}/../model/nn.pt", r"is inside the model bundle --model"),
    "library": (
        "{db}",
        r"--out '.*library\.db' is a session library \(an SQLite database\); nnfb never writes over one",
    ),
    "library_wal": ("{db}-wal", r"is a session library"),
    "folder": ("{folder}", r"--out '.*' is a folder; give a file name inside it"),
}
FEEDBACK = on_session("feedback", "{model}", "{session}", "--out")

OUTPUT_ON_INPUT = [
    *((f"feedback_onto_{case}", [*FEEDBACK, target], pattern) for case, (target, pattern) in FEEDBACK_ONTO.items()),
    (
        "feedback_train_onto_schema",
        ["feedback", "--train", "{train}", "--session", "{session}", "--out", "{schema}"],
        r"--out '.*schema\.json' is the input the schema next to --train",
    ),
    (
        "feedback_onto_train",
        ["feedback", "--train", "{train}", "--session", "{session}", "--out", "{train}"],
        r"is the input --train",
    ),
    (
        "report_onto_session",
        on_session("report", "{model}", "{session}", "--out", "{session}", "--quiet"),
        r"is the input --session",
    ),
    (
        "report_onto_reference",
        on_session("report", "{model}", "{session}", "--reference", "{train}", "--out", "{train}", "--quiet"),
        r"is the input --reference",
    ),
    ("benchmark_onto_data", ["benchmark", "--data", "{train}", "--out", "{train}"], r"is the input --data"),
    (
        "benchmark_markdown_onto_data",
        ["benchmark", "--data", "{train}", "--markdown", "{train}"],
        r"--markdown '.*' is the input --data",
    ),
    (
        "benchmark_two_outputs_one_file",
        ["benchmark", "--data", "{train}", "--out", "{folder}/x.txt", "--markdown", "{folder}/x.txt"],
        r"--out and --markdown are the same file",
    ),
]


@pytest.mark.parametrize(("case", "argv", "pattern"), OUTPUT_ON_INPUT, ids=[c[0] for c in OUTPUT_ON_INPUT])
def test_an_output_onto_an_input_is_refused_before_any_work(case, argv, pattern, inputs, capsys, no_training):
    before = snapshot([inputs["session"], inputs["train"], inputs["schema"], inputs["model"], inputs["db"]])
    code, out, err = run_cli(capsys, *[a.format(**inputs) for a in argv])
    assert code == 2 and len(err.splitlines()) == 1 and err.startswith("error: "), err
    assert re.search(pattern, err), err
    assert out == ""
    assert snapshot(before) == before  # every input byte for byte as it was


def test_an_output_through_a_symbolic_or_hard_link_to_an_input_is_refused(inputs, tmp_path, capsys):
    soft, hard = tmp_path / "soft.csv", tmp_path / "hard.csv"
    soft.symlink_to(inputs["session"])
    os.link(inputs["session"], hard)
    for link in (soft, hard):
        code, _, err = run_cli(
            capsys, "feedback", "--model", inputs["model"], "--session", inputs["session"], "--out", link
        )
        assert code == 2 and "is the input --session" in err, err


def test_a_file_output_is_written_whole_by_rename_and_its_folder_created(inputs, tmp_path, capsys):
    target = tmp_path / "new" / "deeper" / "feedback.json"
    code, _, err = run_cli(
        capsys, "feedback", "--model", inputs["model"], "--session", inputs["session"], "--out", target
    )
    assert code == 0, err
    assert target.read_text(encoding="utf-8").startswith("[")
    assert sorted(p.name for p in target.parent.iterdir()) == ["feedback.json"]  # no temporary file left


def test_a_failed_write_leaves_the_old_file_and_no_debris(tmp_path, monkeypatch):
    target = tmp_path / "out.json"
    target.write_text("old")

    def full(fd):
        raise OSError(errno.ENOSPC, "No space left on device")

    monkeypatch.setattr(nnfb.files.os, "fsync", full)
    with pytest.raises(InputError, match=r"Cannot write '.*out\.json': No space left on device; free some space"):
        write_output("new text", str(target))
    assert target.read_text() == "old"
    assert [p.name for p in tmp_path.iterdir()] == ["out.json"]


def test_sessions_export_onto_its_own_library_is_refused(inputs, capsys):
    """The headline bug of issue 15: 'sessions export 1 --db v.db --out v.db' replaced the whole library."""
    before = inputs["db"].read_bytes()
    code, _, err = run_cli(capsys, "sessions", "export", "1", "--db", inputs["db"], "--out", inputs["db"])
    assert code == 2 and len(err.splitlines()) == 1 and "session library" in err, err
    assert inputs["db"].read_bytes() == before


def test_a_device_is_written_directly_never_replaced(tmp_path):
    write_output("discarded", os.devnull)  # root may create files in /dev: a rename would replace the device
    assert Path(os.devnull).is_char_device()


@pytest.mark.skipif(not Path("/dev/full").exists(), reason="needs /dev/full")
@pytest.mark.parametrize("where", ["--out", "stdout"])
def test_a_full_disk_is_one_line_and_exit_2(where, inputs):
    argv = [
        sys.executable,
        "-m",
        "nnfb",
        "feedback",
        "--model",
        str(inputs["model"]),
        "--session",
        str(inputs["session"]),
    ]
    with open("/dev/full", "w") as full:
        done = subprocess.run(
            argv + (["--out", "/dev/full"] if where == "--out" else []),
            cwd=ROOT,
            timeout=120,
            stdout=full if where == "stdout" else subprocess.PIPE,
            stderr=subprocess.PIPE,
            env={**os.environ, "PYTHONPATH": str(ROOT)},
        )
    err = done.stderr.decode().strip().splitlines()
    assert done.returncode == 2, done.stderr
    assert len(err) == 1 and "No space left on device" in err[0] and err[0].startswith("error: "), err


@pytest.mark.skipif(not Path("/dev/full").exists(), reason="needs /dev/full")
def test_the_train_summary_onto_a_full_disk_is_one_line(inputs, tmp_path):
    with open("/dev/full", "w") as full:
        done = subprocess.run(
            [
                sys.executable,
                "-m",
                "nnfb",
                "train",
                "--data",
                str(inputs["train"]),
                "--out",
                str(tmp_path / "m"),
                "--hidden-size",
                "4",
            ],
            cwd=ROOT,
            timeout=300,
            stdout=full,
            stderr=subprocess.PIPE,
            env={**os.environ, "PYTHONPATH": str(ROOT)},
        )
    err = done.stderr.decode().strip().splitlines()
    assert done.returncode == 2 and len(err) == 1 and "Cannot write to standard output: No space left" in err[0], err


def test_a_closed_standard_output_is_one_line_for_feedback_and_stream(inputs):
    for argv, stdin in (
        (["feedback", "--model", str(inputs["model"]), "--session", str(inputs["session"])], b""),
        (["stream", "--model", str(inputs["model"])], inputs["session"].read_bytes()),
    ):
        done = subprocess.run(
            [sys.executable, "-m", "nnfb", *argv],
            cwd=ROOT,
            timeout=120,
            input=stdin,
            stderr=subprocess.PIPE,
            preexec_fn=lambda: os.close(1),
            env={**os.environ, "PYTHONPATH": str(ROOT)},
        )
        err = done.stderr.decode().strip().splitlines()
        assert done.returncode == 2 and len(err) == 1 and "Standard output is closed" in err[0], (argv, err)


# -- train --out ---------------------------------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("make", "pattern"),
    [
        (lambda d, i: "/dev/null", r"--out '/dev/null' is not a folder \(a device, pipe or broken link\)"),
        (lambda d, i: i["train"], r"--out '.*train\.csv' is a file; give a new folder for the model"),
        (lambda d, i: i["folder"], r"is a folder that is not an nnfb model bundle; nnfb only replaces its own bundles"),
        (lambda d, i: i["model"] / "sub", r"--out '.*sub' is inside the model bundle"),
        (lambda d, i: i["db"], r"is a file; give a new folder"),
        (lambda d, i: i["train"] / "model", r"cannot be created: '.*train\.csv' is a file, not a folder"),
    ],
    ids=["dev_null", "existing_file", "non_bundle_folder", "inside_a_bundle", "session_library", "under_a_file"],
)
def test_train_out_is_checked_before_training(make, pattern, inputs, tmp_path, capsys, no_training):
    before = snapshot([inputs["train"], inputs["db"], inputs["model"]])
    code, out, err = run_cli(capsys, "train", "--data", inputs["train"], "--out", make(tmp_path, inputs))
    assert code == 2 and len(err.splitlines()) == 1 and re.search(pattern, err), err
    assert snapshot(before) == before
    assert Path(os.devnull).is_char_device()


def test_train_out_holding_its_data_is_refused(tmp_path, small_table, saved_bundle, capsys, no_training):
    bundle = tmp_path / "bundle"
    shutil.copytree(saved_bundle, bundle)
    (bundle / "train.csv").write_text(small_table.frame.to_csv(index=False))
    with pytest.raises(InputError, match=r"holds the input --data"):
        check_bundle_destination(str(bundle), inputs={"--data": str(bundle / "train.csv")})


def test_train_replaces_a_bundle_whole_and_keeps_it_when_saving_fails(inputs, tmp_path, capsys, monkeypatch):
    out = tmp_path / "model"
    assert run_cli(capsys, "train", "--data", inputs["train"], "--out", out, "--hidden-size", "4")[0] == 0
    first = ModelBundle.load(out).model_id
    assert (
        run_cli(capsys, "train", "--data", inputs["train"], "--out", out, "--hidden-size", "5", "--seed", "1")[0] == 0
    )
    second = ModelBundle.load(out).model_id
    assert second != first
    assert sorted(p.name for p in tmp_path.iterdir()) == ["model"]  # no staging or old folder left

    real_save = ModelBundle.save

    def save_then_fail(self, directory):
        real_save(self, directory)
        raise OSError(errno.ENOSPC, "No space left on device")

    monkeypatch.setattr(ModelBundle, "save", save_then_fail)
    code, _, err = run_cli(capsys, "train", "--data", inputs["train"], "--out", out, "--hidden-size", "6")
    assert code == 2 and err.startswith("error: Cannot write the model to") and "No space left" in err, err
    assert ModelBundle.load(out).model_id == second  # the previous bundle, untouched
    assert sorted(p.name for p in tmp_path.iterdir()) == ["model"]


def test_an_empty_folder_is_a_fine_destination(inputs, tmp_path, capsys):
    out = tmp_path / "empty"
    out.mkdir()
    assert run_cli(capsys, "train", "--data", inputs["train"], "--out", out, "--hidden-size", "4")[0] == 0
    assert (out / "metadata.json").is_file()


# -- the helpers the session library's command adopts --------------------------------------------------------------


def test_the_configured_library_is_never_an_output_even_before_it_exists(inputs, tmp_path, capsys, monkeypatch):
    future = tmp_path / "library-to-be.db"
    monkeypatch.setenv("NNFB_DB", str(future))
    code, _, err = run_cli(
        capsys, "feedback", "--model", inputs["model"], "--session", inputs["session"], "--out", future
    )
    assert code == 2 and "is a session library" in err and not future.exists()


def test_check_outputs_refuses_any_sqlite_file_and_named_databases(tmp_path):
    db = tmp_path / "any-name.bin"
    sqlite3.connect(db).execute("create table t (x)").connection.commit()
    with pytest.raises(InputError, match="is a session library"):
        check_outputs({"--out": str(db)})
    future = tmp_path / "not-yet.db"  # a --db that does not exist yet is still the library's path
    with pytest.raises(InputError, match="is a session library"):
        check_outputs({"--out": str(future)}, databases=[future])
    check_outputs({"--out": str(tmp_path / "fine.csv")}, databases=[future])


def test_terminal_text_escapes_control_characters_but_keeps_text():
    hostile = "N07\x1b]0;owned\x07 \x1b[2J\r\u202egnp.exe\x9b31m\ttab\nnext"
    shown = terminal_text(hostile)
    assert not any(c in shown for c in "\x1b\x07\r\u202e\x9b")
    assert shown == "N07\\x1b]0;owned\\x07 \\x1b[2J\\x0d\\u202egnp.exe\\x9b31m\ttab\nnext"
    assert terminal_text("Müller ° ✓") == "Müller ° ✓"


def test_the_library_commands_refuse_a_closed_standard_output_before_any_work(tmp_path):
    """'sessions list' (and show, audit, accounts list …) with standard output closed exited 0 having printed
    nothing (probe's finding): Python drops writes to a closed standard output silently. An import is refused
    before it stores anything."""
    db = tmp_path / "lib.db"
    session = ROOT / "sample_data" / "sessions" / "novice13_session1.csv"
    for argv in (
        ["sessions", "--db", str(db), "list"],
        ["sessions", "--db", str(db), "import", str(session)],
        ["accounts", "--db", str(db), "list"],
    ):
        done = subprocess.run(
            [sys.executable, "-m", "nnfb", *argv],
            cwd=ROOT,
            timeout=120,
            stderr=subprocess.PIPE,
            preexec_fn=lambda: os.close(1),
            env={**os.environ, "PYTHONPATH": str(ROOT)},
        )
        err = done.stderr.decode().strip().splitlines()
        assert done.returncode == 2 and len(err) == 1 and "Standard output is closed" in err[0], (argv, err)
    assert not db.exists()  # nothing was opened, let alone stored
