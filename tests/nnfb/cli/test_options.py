"""Every option of every sub-command, read from the argparse parsers themselves, against a catalogue of bad values
for its type: exit status 2, exactly one line on stderr starting "error: ", nothing on stdout, no traceback, and
nothing trained or run. A new option cannot be forgotten: one whose kind this test does not know fails
``test_every_option_has_a_known_kind``.

Kinds: range-checked numbers (:class:`~nnfb.cli.options.Whole`, :class:`~nnfb.cli.options.Real`: NaN, infinities,
out of range, not a number), paths (:class:`~nnfb.cli.options.PathOption`: missing, a folder, an input as an output,
a model bundle's file, a session library, /dev/null as a model folder...), choices, flags, and free text (its bad
values listed in :data:`TEXT`).
"""

from __future__ import annotations

import argparse
import io
import re
import sys
from pathlib import Path

import pytest

import nnfb.bundle
import nnfb.evaluation
from nnfb.cli import build_parser, main
from nnfb.cli.options import PathOption, Real, StoreOnce, Whole
from tests.conftest import ROOT, cli_files

PARSER = build_parser()

SESSION_ACTIONS = (
    "import",
    "list",
    "show",
    "export",
    "delete",
    "restore",
    "purge",
    "erase-trainee",
    "audit",
    "decisions",
)
ACCOUNT_ACTIONS = ("add", "list", "remove", "passwd", "role")
# Commands whose modules other helpers own (the session library, accounts, raw logs, bundle conversion): their
# options are enumerated like the others', but may still use plain argparse types (see UNTYPED_PATHS, GAPS).
OTHERS = ("sessions", "accounts", "strokes", "convert-model", "trust-model")
# Free-text options: the values that must be refused (an empty tuple: every text is valid, said why).
TEXT: dict[tuple[str, str], tuple[str, ...]] = {
    ("feedback", "--method"): ("nope", "", ",", "nnfb,nope"),
    ("report", "--method"): ("nope", ""),
    ("stream", "--method"): ("nope", ""),
    ("benchmark", "--methods"): ("nope",),
    ("benchmark", "--scheduler"): ("", "localhost", "tcp://127.0.0.1:http", "tcp://127.0.0.1:70000", "tcp://a b:1"),
    ("benchmark", "--cluster"): ("", "remote", "local:0", "local:x"),
    ("feedback", "--freeze"): ("nose", "drill_force,nose"),
    ("report", "--freeze"): ("nose",),
    ("stream", "--freeze"): ("nose",),
    ("feedback", "--bound"): (
        "drill_force",
        "drill_force=a:b",
        "drill_force=nan:1",
        "drill_force=0:inf",
        "drill_force=1e300:",
        "drill_force=0.9:0.1",
        "=0:1",
        "nose=0:1",
    ),
    ("report", "--bound"): ("drill_force=nan:1", "drill_force=0.9:0.1"),
    ("stream", "--bound"): ("drill_force=nan:1", "drill_force=0.9:0.1", "drill_force"),
    ("report", "--title"): (),  # any text is a title (the HTML report escapes it)
    ("sessions import", "--trainee"): (),  # any text names a trainee
    ("sessions list", "--trainee"): (),
    ("sessions import", "--date"): ("yesterday", "2024-13-45", ""),
    ("report", "--participant"): ("nobody",),
    ("report", "--session-id"): ("no-such-session",),
    ("report", "--note"): ("x" * 5000,),
    ("report", "--date"): ("yesterday", "2024-13-45"),
    **{(f"sessions {action}", "--educator"): ("",) for action in SESSION_ACTIONS},
    ("sessions erase-trainee", "code"): ("",),
    ("sessions audit", "--action"): (),  # a filter: an action no row has lists nothing
    ("accounts add", "name"): ("bad name!", ""),
    ("accounts add", "--display-name"): (),  # any text names a person
    ("accounts remove", "name"): ("",),
    ("accounts passwd", "name"): ("",),
    ("accounts role", "name"): ("", "bad name!"),
}
# Options of the session library (nnfb/cli/sessions.py, owned by another helper) that do not use the shared option
# types yet, by role, so that their bad values can still be tried.
UNTYPED_PATHS: dict[tuple[str, str], str] = {
    ("sessions import", "files"): "input",
    ("convert-model", "--out"): "bundle_out",
}
# Known gaps in commands other helpers own: each case is expected to fail, strictly, so that the day it passes this
# list is shortened. None is left (issue 15 closed the last: sessions import '' and --date '', strokes --out onto a
# library).
GAPS: dict[tuple[str, str, str], str] = {}


def commands(parser: argparse.ArgumentParser, path: tuple[str, ...] = ()) -> list[tuple[str, argparse.ArgumentParser]]:
    found = [(" ".join(path), parser)] if path else []
    for action in parser._actions:
        if isinstance(action, argparse._SubParsersAction):
            for name, sub in action.choices.items():
                found += commands(sub, (*path, name))
    return found


def options(parser: argparse.ArgumentParser) -> list[argparse.Action]:
    return [
        a
        for a in parser._actions
        if not isinstance(a, (argparse._HelpAction, argparse._SubParsersAction, argparse._VersionAction))
    ]


def name_of(action: argparse.Action) -> str:
    return action.option_strings[-1] if action.option_strings else action.dest


def kind_of(command: str, action: argparse.Action) -> str:
    if action.nargs == 0:
        return "flag"
    if isinstance(action.type, (Whole, Real)):
        return "number"
    if isinstance(action.type, PathOption):
        return action.type.role
    if action.choices is not None:
        return "choice"
    if (command, name_of(action)) in UNTYPED_PATHS:
        return UNTYPED_PATHS[(command, name_of(action))]
    if action.type is int:
        return "int"  # an untyped whole number (the session library's ids)
    if action.type is float:
        return "float"  # an untyped number
    if action.type is None and (command, name_of(action)) in TEXT:
        return "text"
    return "unknown"


ALL = [(command, action) for command, parser in commands(PARSER) for action in options(parser)]


def bad_values(command: str, action: argparse.Action) -> list[str]:
    kind = kind_of(command, action)
    if kind == "number" and isinstance(action.type, Whole):
        t = action.type
        below = [str(t.minimum - 1)] if t.minimum - 1 not in dict(t.special) else [str(min(dict(t.special)) - 1)]
        return ["nan", "inf", "-inf", "1e23", "1.5", "abc", "", "9" * 30, *below, str(t.maximum + 1)]
    if kind == "number":
        t = action.type
        return [
            "nan",
            "inf",
            "-inf",
            "abc",
            "",
            "1e400",
            f"{t.minimum - 1:g}" if not t.open_minimum else f"{t.minimum:g}",
            f"{t.maximum * 10 + 1:g}" if not t.open_maximum else f"{t.maximum:g}",
        ]
    if kind == "int":
        return ["nan", "1e23", "abc", "", "-5", "0", "99999999999999999999999"]
    if kind == "float":
        return ["nan", "inf", "-inf", "abc", "", "-1", "0", "1e400"]
    if kind == "choice":
        return ["nope", "", str(sorted(action.choices)[0]).upper() + "X"]
    if kind == "text":
        return list(TEXT[(command, name_of(action))])
    if kind == "input":
        return ["", "{tmp}/missing.csv", "{dir}", "{model}"]
    if kind == "bundle":
        return ["", "{tmp}/missing", "{session}", "{dir}"]
    if kind == "database":
        return ["", "{session}", "{dir}"]
    if kind == "output":
        values = ["", "{dir}", "{db}"]
        if command in ("feedback", "report"):
            values += ["{session}", "{model}/metadata.json", "{model}"]
        if command == "benchmark":
            values += ["{train}"]
        return values
    if kind == "bundle_out":
        return ["", "/dev/null", "{train}", "{dir}", "{model}/inside", "{db}"]
    return []


CASES = [
    pytest.param(
        command,
        name_of(action),
        value,
        marks=[pytest.mark.xfail(strict=True, reason=GAPS[(command, name_of(action), value)])]
        if (command, name_of(action), value) in GAPS
        else [],
        id=f"{command}:{name_of(action)}={value!r}",
    )
    for command, action in ALL
    for value in bad_values(command, action)
]


@pytest.fixture(scope="module")
def files(tmp_path_factory, saved_bundle, small_table):
    folder = tmp_path_factory.mktemp("options")
    train, session = cli_files(folder, small_table, 20)
    full = folder / "full"  # a folder that is neither empty nor a bundle
    full.mkdir()
    (full / "notes.txt").write_text("not a model")
    db = folder / "library.db"
    assert main(["sessions", "--db", str(db), "import", str(session)]) == 0
    raw = next(iter(sorted((ROOT / "sample_data" / "raw").glob("*.csv"))))
    return {"tmp": folder, "train": train, "session": session, "model": saved_bundle, "dir": full, "db": db, "raw": raw}


def base_arguments(command: str, files: dict) -> dict[str, str | None]:
    """A valid command line (option -> value, None for a flag; positionals by dest), small and quick."""
    model, session, tmp = str(files["model"]), str(files["session"]), files["tmp"]
    db = str(files["db"])
    return {
        "train": {"--data": str(files["train"]), "--out": str(tmp / "new-model"), "--hidden-size": "4"},
        "feedback": {"--model": model, "--session": session},
        "report": {"--model": model, "--session": session, "--out": str(tmp / "report.json"), "--quiet": None},
        "stream": {"--model": model},
        "benchmark": {
            "--data": str(files["train"]),
            "--test-novices": "1",
            "--methods": "rr",
            "--max-test-strokes": "5",
            "--svm-train-size": "20",
            "--no-progress": None,
        },
        "sessions": {"list": None, "--db": db},
        "sessions import": {"files": session, "--db": db},
        "sessions list": {"--db": db},
        "sessions show": {"session_id": "1", "--db": db},
        "sessions export": {"session_id": "1", "--out": str(tmp / "export.csv"), "--db": db},
        "sessions delete": {"session_id": "1", "--db": db},
        "sessions restore": {"session_id": "1", "--db": db},
        "sessions purge": {"session_ids": "1", "--db": db},
        "sessions erase-trainee": {"code": "N00", "--db": db},
        "sessions audit": {"--db": db},
        "sessions decisions": {"session_id": "1", "--db": db},
        "accounts": {"list": None, "--db": db},
        "accounts add": {"name": "alice", "--db": db},
        "accounts list": {"--db": db},
        "accounts remove": {"name": "alice", "--db": db},
        "accounts passwd": {"name": "alice", "--db": db},
        "accounts role": {"name": "alice", "role": "admin", "--db": db},
        "strokes": {"--log": str(files["raw"]), "--out": str(tmp / "strokes.csv")},
        "convert-model": {"old_dir": model, "--data": str(files["train"]), "--out": str(tmp / "converted")},
        "trust-model": {"directory": model},
    }[command]


def argv_for(command: str, option: str, value: str, files: dict) -> list[str]:
    parser = dict(commands(PARSER))[command]
    base = base_arguments(command, files)
    action = next(a for a in options(parser) if name_of(a) == option)
    for group in parser._mutually_exclusive_groups:  # --model and --train: one of them
        if action in group._group_actions:
            for other in group._group_actions:
                base.pop(name_of(other), None)
    base[option] = value.format(**{k: str(v) for k, v in files.items()})
    if command in ("sessions", "accounts"):  # the group's own option, before an action
        return [command, f"--db={base['--db']}", "list"]
    positionals = [name_of(a) for a in options(parser) if not a.option_strings]
    args = [base[p] for p in positionals if p in base]
    for key, val in base.items():
        if key not in positionals:
            args += [key] if val is None else [f"{key}={val}"]
    return [*command.split(), *args]


@pytest.fixture
def nothing_runs(monkeypatch):
    """A bad option must fail before any model is trained or any protocol run."""

    def refuse(*args, **kwargs):
        raise AssertionError("a bad option reached training")

    monkeypatch.setattr(nnfb.bundle, "train_bundle", refuse)
    monkeypatch.setattr(nnfb.evaluation, "run_protocol", refuse)


@pytest.fixture
def session_on_stdin(files, monkeypatch):
    """A valid session on standard input: a stream that wrongly accepted an option would answer it (exit 0)."""
    monkeypatch.setattr(sys, "stdin", io.TextIOWrapper(io.BytesIO(files["session"].read_bytes())))


def test_every_option_has_a_known_kind():
    unknown = [(command, name_of(a)) for command, a in ALL if kind_of(command, a) == "unknown"]
    assert not unknown, f"add these options to a kind (or their bad values to TEXT): {unknown}"
    plain_numbers = [(c, name_of(a)) for c, a in ALL if a.type in (int, float) and c.split()[0] not in OTHERS]
    assert not plain_numbers, f"number options must be range-checked (Whole/Real): {plain_numbers}"
    for _, action in ALL:
        if isinstance(action.type, (Whole, Real)):
            assert abs(action.type.maximum) < 1e12, f"{name_of(action)}: document a sane maximum"


def test_the_catalogue_covers_every_option():
    covered = {(c, o) for c, o, _ in (p.values for p in CASES)}
    every = {(c, name_of(a)) for c, a in ALL if kind_of(c, a) not in ("flag",)}
    silent = {key for key, values in TEXT.items() if not values}
    assert every - covered - silent == set()


@pytest.mark.parametrize(("command", "option", "value"), CASES)
def test_a_bad_value_exits_2_with_one_line(
    command, option, value, files, capsys, nothing_runs, session_on_stdin, tmp_path, monkeypatch
):
    monkeypatch.chdir(tmp_path)
    argv = argv_for(command, option, value, files)
    capsys.readouterr()
    code = main(argv)
    out, err = capsys.readouterr()
    lines = err.splitlines()
    assert code == 2, (argv, err)
    assert len(lines) == 1 and lines[0].startswith("error: "), (argv, err)
    assert "Traceback" not in err and "Warning" not in err
    assert out == "", (argv, out)
    assert not (files["tmp"] / "new-model").exists(), "train wrote a model for a bad option"


@pytest.mark.parametrize(
    ("argv", "option"),
    [
        (["trust-model", ""], "DIR"),
        (["convert-model", "", "--data", "t.csv", "--out", "new"], "OLD_DIR"),
        (["strokes", "--log", "", "--out", "s.csv"], "--log"),
        (["strokes", "--log", "t.csv", "--out", ""], "--out"),
        (["sessions", "export", "1", "--out", ""], "--out"),
        (["sessions", "audit", "--out", ""], "--out"),
        (["sessions", "decisions", "1", "--out", ""], "--out"),
    ],
    ids=["trust-model", "convert-model", "strokes --log", "strokes --out", "export", "audit", "decisions"],
)
def test_an_empty_path_needs_a_path(argv, option, capsys, tmp_path, monkeypatch):
    """'' was the current folder: `trust-model ""` in a checkout said "'.': '.ci' is not a plain file", and
    `strokes --log ''` "'.' is not a usable file path"."""
    monkeypatch.chdir(tmp_path)
    (tmp_path / "t.csv").write_text("a,label\n1,expert\n")
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and re.search(rf" {option}:? needs a path, got an empty one", err), err


SINGLE = [(c, a) for c, a in ALL if isinstance(a, argparse._StoreAction) and a.option_strings]


def valid_value(action: argparse.Action) -> str:
    if action.type in (int, float):
        return "1"
    if isinstance(action.type, Whole):
        return str(action.type.minimum)
    if isinstance(action.type, Real):
        return f"{(action.type.minimum + action.type.maximum) / 2:g}"
    if action.choices is not None:
        return str(next(iter(action.choices)))
    return "x"


@pytest.mark.parametrize(
    ("command", "option"),
    [pytest.param(c, name_of(a), id=f"{c}:{name_of(a)}") for c, a in SINGLE],
)
def test_an_option_given_twice_is_refused(command, option, capsys, nothing_runs, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)  # a command that wrongly ran writes its relative paths ("x") here, not in the checkout
    action = next(a for c, a in SINGLE if c == command and name_of(a) == option)
    assert isinstance(action, StoreOnce), "made by a plain argparse parser: use the CLI's parser class"
    value = valid_value(action)
    capsys.readouterr()
    code = main([*command.split(), option, value, option, value])
    err = capsys.readouterr().err
    assert code == 2 and len(err.splitlines()) == 1
    assert f"{option} is given twice; give it once" in err or "given twice" in err, err


def test_the_same_bound_twice_is_refused(files, capsys):
    code = main(
        [
            "feedback",
            "--model",
            str(files["model"]),
            "--session",
            str(files["session"]),
            "--bound",
            "drill_force=0.1:0.5",
            "--bound",
            "drill_force=0.2:0.6",
        ]
    )
    err = capsys.readouterr().err
    assert code == 2 and err.strip() == "error: --bound is given twice for 'drill_force'; give one range per feature."


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (["train", "--seed", "-5"], "--seed must be at least 0, got '-5'"),
        (["train", "--seed", "1e23"], "--seed must be a whole number from 0 to 4,294,967,295, got '1e23'"),
        (["train", "--hidden-size", "100000000"], "--hidden-size must be at most 4,096, got '100000000'"),
        (["train", "--hidden-size", "-3"], "--hidden-size must be at least 1, got '-3'"),
        (["feedback", "--lambda", "nan"], "--lambda must be a number in [0, 1e+06], got 'nan'"),
        (["feedback", "--lambda", "inf"], "--lambda must be a number in [0, 1e+06], got 'inf'"),
        (["feedback", "--lambda", "-1"], "--lambda must be a number in [0, 1e+06], got '-1'"),
        (["feedback", "--epsilon", "1"], "--epsilon must be a number in (0, 1), got '1'"),
        (["feedback", "--max-changes", "0"], "--max-changes must be at least 1, got '0'"),
        (["feedback", "--max-changes", "1e9"], "--max-changes must be a whole number from 1 to 10,000, got '1e9'"),
        (["benchmark", "--jobs", "0"], "--jobs must be -1 (one per core) or at least 1, got '0'"),
    ],
)
def test_number_messages_name_the_option_the_rule_and_the_value(argv, message, capsys):
    assert main(argv) == 2
    assert message in capsys.readouterr().err


def test_the_summaries_are_those_of_the_commands():
    """``--help`` lists the commands from nnfb.cli.COMMANDS without importing them: the summaries must be the
    ones the commands register."""
    from nnfb.cli import COMMANDS

    sub = next(a for a in PARSER._actions if isinstance(a, argparse._SubParsersAction))
    registered = {choice.dest: choice.help for choice in sub._choices_actions}
    assert registered == {name: COMMANDS[name] for name in registered}
    assert set(registered) == set(sub.choices)


def test_paths_in_this_test_exist(files):
    assert all(Path(v).exists() for k, v in files.items())
