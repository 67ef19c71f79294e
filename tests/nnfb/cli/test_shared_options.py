"""The option builders several commands share (nnfb.cli.options, nnfb.cli.benchmark.protocol_options)."""

from __future__ import annotations

import pytest

from nnfb.cli import build_parser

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
