"""``python -m nnfb``: the command line (a contract: see DESIGN §5 and the README).

Each sub-command lives in its own module with ``add_arguments(parser)``, ``run(args) -> int`` and, optionally, a
``DESCRIPTION`` for its ``--help``; :func:`add_command` makes its parser (the summary from :data:`COMMANDS`) and
sets ``run``. A module imports what it needs to run inside ``run``: a command pays only for its own imports (torch
to train, plotly for a report, scipy for the ILP), and ``--help`` for none of them. :func:`main` imports the module
of the command it was given and no other; the other commands appear in the top-level help by their one-line
summary in :data:`COMMANDS`.

Bad input exits with status 2 and one line on stderr; no traceback unless ``NNFB_DEBUG=1``.
"""

from __future__ import annotations

import argparse
import importlib
import importlib.util
import os
import re
import sys
import warnings
from collections.abc import Sequence
from typing import NoReturn

from nnfb.cli.options import StoreOnce
from nnfb.cli.outputs import silence_stdout, terminal_text
from nnfb.errors import InputError, NNFBError
from nnfb.version import __version__

# Sub-command -> its one-line summary, in the order ``--help`` lists them; add_command gives it to the command's
# parser as its help. Each lives in the module nnfb.cli.<name> (or the one MODULES names); one that does not exist
# (yet) is left out.
COMMANDS: dict[str, str] = {
    "train": "train the models on a labelled stroke table",
    "feedback": "generate feedback for every novice stroke of a session",
    "benchmark": "re-run the paper's evaluation protocol (leave-one-novice-out, Tables 1-2)",
    "report": "write a session feedback report (HTML, CSV or JSON, from the --out extension)",
    "stream": "live feedback: CSV strokes on stdin, one JSON line per stroke on stdout",
    "sessions": "the session library: import, list, show, export, delete, ...",
    "accounts": "local accounts for the dashboard: add, list, remove, passwd, role",
    "strokes": "cut a raw simulator log (time, x, y, z, ...) into strokes and write their metrics",
    "convert-model": "convert a model saved by an older nnfb (bundle format 1) to the current format",
    "trust-model": "check a model bundle from another nnfb installation and sign it with this installation's key",
}
MODULES = {"convert-model": "convert", "trust-model": "trust"}
EXIT_OK, EXIT_INTERNAL, EXIT_USAGE = 0, 1, 2


class UsageError(InputError):
    """A command-line usage mistake (unknown option, missing argument, an option given twice)."""


class _Parser(argparse.ArgumentParser):
    def __init__(self, *args, **kwargs) -> None:  # noqa: ANN002, ANN003 (argparse's signature)
        super().__init__(*args, **kwargs)
        self.register("action", None, StoreOnce)
        self.register("action", "store", StoreOnce)

    def error(self, message: str) -> NoReturn:  # one line, exit 2, like every other bad input
        # "argument --seed: must be at least 0, got '-5'" reads better as "--seed must be at least 0, got '-5'".
        message = re.sub(r"^argument (--?[\w-]+): (must|needs|is) ", r"\1 \2 ", message)
        raise UsageError(f"{self.prog}: {message} (see '{self.prog} --help')")


def module_of(command: str) -> str:
    return f"nnfb.cli.{MODULES.get(command, command)}"


def available_commands() -> list[str]:
    return [name for name in COMMANDS if importlib.util.find_spec(module_of(name)) is not None]


def build_parser(only: Sequence[str] | None = None) -> argparse.ArgumentParser:
    """The whole command line (every sub-command's module imported), or with ``only`` the commands whose modules
    are imported for their options; the others are there by name and summary only (``only=()`` for the top-level
    ``--help``)."""
    parser = _Parser(prog="python -m nnfb", description="Real-time feedback for simulation-based training.")
    parser.add_argument("--version", action="version", version=f"nnfb {__version__}")
    subparsers = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=_Parser)
    for name in available_commands():
        if only is None or name in only:
            add_command(subparsers, name)
        else:
            subparsers.add_parser(name, help=COMMANDS[name], add_help=False)
    return parser


def add_command(subparsers: argparse._SubParsersAction[_Parser], name: str) -> None:
    """The parser of the command ``name``, from its module: the summary in :data:`COMMANDS` as its help, the
    module's ``DESCRIPTION`` (if any), the options its ``add_arguments(parser)`` declares, and its ``run``."""
    module = importlib.import_module(module_of(name))
    parser = subparsers.add_parser(name, help=COMMANDS[name], description=getattr(module, "DESCRIPTION", None))
    module.add_arguments(parser)
    parser.set_defaults(run=module.run)


def main(argv: Sequence[str] | None = None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    with warnings.catch_warnings():
        if not os.environ.get("NNFB_DEBUG"):
            warnings.showwarning = _one_line_warning  # a library's warning is one "warning:" line, not two
        code = _run(argv)
    return _flush_stdout(code)


def _run(argv: list[str]) -> int:
    try:
        command = next((a for a in argv if not a.startswith("-")), None)
        parser = build_parser(only=[command] if command in COMMANDS else [])
        args = parser.parse_args(argv)
        if args.command is None:
            parser.print_help(sys.stderr)
            return EXIT_USAGE
        return int(args.run(args) or EXIT_OK)
    except InputError as err:
        _error(str(err))
        return EXIT_USAGE
    except KeyboardInterrupt:
        _error("interrupted")
        return 130
    except OSError as err:  # the machine said no (disk full, permissions, a device): the user can act on it
        if os.environ.get("NNFB_DEBUG"):
            raise
        where = f" {err.filename!r}" if getattr(err, "filename", None) else ""
        _error(f"cannot use{where}: {err.strerror or err}; check the path, the permissions and the free space.")
        return EXIT_USAGE
    except (NNFBError, Exception) as err:  # anything else is our bug: say so in one line
        if os.environ.get("NNFB_DEBUG"):
            raise
        print(
            terminal_text(f"internal error: {type(err).__name__}: {_one_line(err)} (set NNFB_DEBUG=1 for details)"),
            file=sys.stderr,
        )
        return EXIT_INTERNAL


def _flush_stdout(code: int) -> int:
    """Flush what the command printed; a full disk or a closed pipe is one line (or, for a hang-up, nothing)."""
    stream = sys.stdout
    if stream is None:
        return code
    try:
        stream.flush()
    except BrokenPipeError:
        silence_stdout()
    except (OSError, ValueError) as err:
        silence_stdout()
        if code == EXIT_OK:
            _error(
                f"Cannot write to standard output: {getattr(err, 'strerror', None) or err}; give --out FILE instead."
            )
            return EXIT_USAGE
    return code


def warn(message: str) -> None:
    print(terminal_text(f"warning: {_one_line(message)}"), file=sys.stderr)


def _error(message: str) -> None:
    print(terminal_text(f"error: {_one_line(message)}"), file=sys.stderr)


def _one_line_warning(message, category, filename, lineno, file=None, line=None) -> None:  # noqa: ANN001
    warn(f"{category.__name__}: {message}")


def _one_line(message: object) -> str:
    return " ".join(str(message).split())
