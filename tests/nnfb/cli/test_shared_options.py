"""The option builders several commands share (nnfb.cli.options, nnfb.cli.benchmark.protocol_options)."""

from __future__ import annotations

import argparse
import inspect

import pytest

from nnfb.cli import build_parser
from nnfb.cli.benchmark import protocol_options
from nnfb.cli.options import SHARED_OPTIONS

PARSER = build_parser()


@pytest.mark.parametrize("command", ["sessions", "accounts"])
@pytest.mark.parametrize(
    ("argv", "db"),
    [
        (["--db", "before.db", "list"], "before.db"),
        (["list", "--db", "after.db"], "after.db"),
        (["list"], None),
    ],
)
def test_the_library_commands_take_db_before_and_after_the_action(command, argv, db):
    args = PARSER.parse_args([command, *argv])
    assert (args.action, args.db) == ("list", db)


def commands(parser, path=()):
    for action in parser._actions:
        if isinstance(action, argparse._SubParsersAction):
            for name, sub in action.choices.items():
                yield " ".join((*path, name)), sub
                yield from commands(sub, (*path, name))


# Commands whose --schema is still a plain string (tests/nnfb/cli/test_options.py's UNTYPED_PATHS).
UNTYPED = {("sessions import", "--schema"), ("convert-model", "--schema")}


def test_every_command_declares_a_shared_option_as_the_table_does():
    found = set()
    for command, parser in commands(PARSER):
        for action in parser._actions:
            name = next((o for o in action.option_strings if o in SHARED_OPTIONS), None)
            if name is None or (command, name) in UNTYPED:
                continue
            found.add((command, name))
            declared = SHARED_OPTIONS[name]
            assert action.dest == declared.get("dest", name.lstrip("-").replace("-", "_")), (command, name)
            assert action.type is declared["type"], (command, name)
            assert action.default == declared.get("default"), (command, name)
            assert action.metavar == declared.get("metavar"), (command, name)
            assert action.help, (command, name)
    # Each is shared: the model's source (feedback, report, stream), train and benchmark take them.
    assert {name for _, name in found} == set(SHARED_OPTIONS)
    assert {command for command, _ in found} == {"train", "feedback", "benchmark", "report", "stream"}


def test_protocol_options_are_run_protocols_keywords_from_the_options():
    args = PARSER.parse_args(
        ["benchmark", "--data", "d.csv", "--test-novices", "4", "--max-test-strokes", "7", "--seed", "5", "--jobs", "2"]
        + ["--svm-train-size", "300", "--chunk-strokes", "9"]
    )
    assert protocol_options(args) == {
        "test_novices": 4,
        "max_test_strokes": 7,
        "random_state": 5,
        "n_jobs": 2,
        "svm_train_size": 300,
        "chunk_strokes": 9,
    }


def test_protocol_options_not_given_are_the_protocols_defaults():
    """benchmark without --svm-train-size/--chunk-strokes, and benchmarks/run_protocol.py, which has neither option:
    the keywords are run_protocol's own defaults (the same run as leaving them out)."""
    from nnfb.evaluation import run_protocol

    defaults = {name: p.default for name, p in inspect.signature(run_protocol).parameters.items()}
    given = PARSER.parse_args(["benchmark", "--data", "d.csv"])
    script = argparse.Namespace(test_novices=3, max_test_strokes=None, seed=0, jobs=3)
    for args in (given, script):
        options = protocol_options(args)
        assert set(options) <= set(defaults)
        assert options["svm_train_size"] == defaults["svm_train_size"]
        assert options["chunk_strokes"] == defaults["chunk_strokes"]
