"""The option builders several commands share (nnfb.cli.options, nnfb.cli.benchmark.protocol_options)."""

from __future__ import annotations

import argparse

import pytest

from nnfb.cli import build_parser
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
