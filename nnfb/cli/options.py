"""The command line's option types and the options several commands share.

Importing this module is cheap on purpose (no numpy, pandas or torch): ``python -m nnfb --help`` and every
``<command> --help`` build their parsers from it.

* **Option types.** :class:`Whole` and :class:`Real` range-check a number while the command line is parsed, so
  ``--seed -5``, ``--lambda nan`` or ``--hidden-size 100000000`` fail in one line before any work;
  :data:`INPUT_FILE`, :data:`MODEL_DIR`, :data:`OUTPUT_FILE` and :data:`OUTPUT_DIR` mark what a path option is
  (the CLI's own tests enumerate every option by these types). A single-valued option given twice is refused
  (:class:`StoreOnce`, installed by the CLI's parser class).
* **Shared options.** An option several commands take is declared once in :data:`SHARED_OPTIONS` (its type,
  default, metavar) and added with the command's own help (:func:`add_shared_option`). Where the model comes from
  (:func:`add_model_source`), the session too (:func:`add_session_source`), the methods and the constraints
  (:func:`add_method_options`, :func:`add_constraint_options`); :mod:`nnfb.cli.inputs` reads what they give. The
  session library's commands take ``--db`` before and after their action (:func:`add_library_actions`).
"""

from __future__ import annotations

import argparse
import re
from dataclasses import dataclass
from typing import Any

from nnfb.limits import MAX_COLUMNS
from nnfb.text import quote

SEED_MAX = 2**32 - 1  # numpy, torch and scikit-learn all take seeds in [0, 2**32 - 1]
WHOLE_NUMBER = re.compile(r"[+-]?[0-9]+")  # a whole number written in digits (what Whole and the environment take)


# -- option types -----------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class Whole:
    """An argparse ``type``: a whole number written in digits, from ``minimum`` to ``maximum`` (or one of
    ``special``, e.g. ``{-1: "one per core"}``). Anything else fails while parsing, in one line."""

    minimum: int
    maximum: int
    special: tuple[tuple[int, str], ...] = ()

    def __call__(self, text: str) -> int:
        value = int(text) if WHOLE_NUMBER.fullmatch(text.strip()) and len(text.strip()) < 40 else None
        if value is not None and (self.minimum <= value <= self.maximum or value in dict(self.special)):
            return value
        extra = "".join(f"{v} ({meaning}) or " for v, meaning in self.special)
        if value is None:
            requirement = f"{extra}a whole number from {self.minimum:,} to {self.maximum:,}"
        elif value < self.minimum:
            requirement = f"{extra}at least {self.minimum:,}"
        else:
            requirement = f"at most {self.maximum:,}"
        raise argparse.ArgumentTypeError(f"must be {requirement}, got {quote(text)}")


@dataclass(frozen=True)
class Real:
    """An argparse ``type``: a finite number in ``[minimum, maximum]`` (an open end with ``open_minimum`` /
    ``open_maximum``). NaN, infinities and anything out of range fail while parsing, in one line."""

    minimum: float
    maximum: float
    open_minimum: bool = False
    open_maximum: bool = False

    def __call__(self, text: str) -> float:
        try:
            value = float(text)
        except ValueError:
            value = float("nan")
        above = value > self.minimum if self.open_minimum else value >= self.minimum
        below = value < self.maximum if self.open_maximum else value <= self.maximum
        if above and below:  # NaN fails both
            return value
        raise argparse.ArgumentTypeError(f"must be a number {self.describe()}, got {quote(text)}")

    def describe(self) -> str:
        left = "(" if self.open_minimum else "["
        right = ")" if self.open_maximum else "]"
        return f"in {left}{self.minimum:g}, {self.maximum:g}{right}"


@dataclass(frozen=True)
class PathOption:
    """An argparse ``type`` for a path: the text unchanged, unless it is empty. ``role`` says what the command does
    with it: ``"input"`` (a file it reads), ``"bundle"`` (a model folder it reads), ``"output"`` (a file it
    writes), ``"bundle_out"`` (the model folder ``train`` writes), ``"database"`` (a session library)."""

    role: str

    def __call__(self, text: str) -> str:
        if not text.strip():
            raise argparse.ArgumentTypeError("needs a path, got an empty one")
        if "\x00" in text:
            raise argparse.ArgumentTypeError(f"is not a usable path (it holds a NUL character): {quote(text)}")
        return text


INPUT_FILE = PathOption("input")
MODEL_DIR = PathOption("bundle")
OUTPUT_FILE = PathOption("output")
OUTPUT_DIR = PathOption("bundle_out")
DATABASE = PathOption("database")
SEED = Whole(0, SEED_MAX)
MAX_CHANGES = Whole(1, MAX_COLUMNS)  # a stroke has at most MAX_COLUMNS features to change
LAMBDA = Real(0.0, 1e6)
TYPICALITY = Real(0.0, 1e6)  # β, NNFB's weight of values typical of experts (nnfb.plausibility); any finite one
EPSILON = Real(0.0, 1.0, open_minimum=True, open_maximum=True)
EXPERT_QUANTILE = Real(0.0, 0.5, open_maximum=True)  # nnfb.ranges.check_expert_quantile's range
TRAIN_ROWS = Whole(1, 100_000_000)
RATE = Real(0.0, 100_000.0, open_minimum=True)  # Hz: nnfb.trajectory.windows.MAX_RATE (so that --help imports no numpy)


class StoreOnce(argparse._StoreAction):
    """``store``, except that an option given twice is refused: ``--seed 1 --seed 2`` is a mistake, not a choice."""

    def __call__(self, parser, namespace, values, option_string=None) -> None:  # noqa: ANN001 (argparse's API)
        given = namespace.__dict__.setdefault("_options_given", set())
        if option_string is not None and self.dest in given:
            parser.error(f"{'/'.join(self.option_strings)} is given twice; give it once")
        given.add(self.dest)
        super().__call__(parser, namespace, values, option_string)


# -- options shared by several commands ---------------------------------------------------------------------------

# An option several commands take, declared once (its type, default, metavar, dest); its help is the command's,
# which says what it means there (what a seed seeds, where the schema is looked for by default).
SHARED_OPTIONS: dict[str, dict[str, Any]] = {
    "--schema": {"type": INPUT_FILE, "metavar": "SCHEMA.json"},
    "--seed": {"type": SEED, "default": 0},
    "--lambda": {"dest": "lam", "type": LAMBDA, "default": None},
    "--typicality": {"dest": "plausibility", "type": TYPICALITY, "default": None, "metavar": "B"},
    "--max-changes": {"type": MAX_CHANGES, "default": 1, "metavar": "C"},
}


def add_shared_option(parser: argparse.ArgumentParser, name: str, help: str) -> None:
    """The option ``name`` of :data:`SHARED_OPTIONS`, with this command's ``help``."""
    parser.add_argument(name, **SHARED_OPTIONS[name], help=help)


def add_library_actions(
    parser: argparse.ArgumentParser,
) -> tuple[argparse._SubParsersAction[argparse.ArgumentParser], argparse.ArgumentParser]:
    """The actions of a command on the session library (``sessions``, ``accounts``) and the parent parser every
    action is made with: ``--db PATH`` is taken before the action and after it."""
    from nnfb.store import DB_ENV, default_db_path  # here: it loads pandas, and every --help reads this module

    actions = parser.add_subparsers(dest="action", metavar="ACTION", parser_class=type(parser))
    db_help = f"the library's SQLite file (default: ${DB_ENV}, else {default_db_path()})"
    # DATABASE refuses an empty path: '--db ""' (an unset variable in a script) would otherwise fall back to
    # $NNFB_DB or the default library, and an import, delete or erase would act on a library nobody named.
    parser.add_argument("--db", type=DATABASE, metavar="PATH", default=None, help=db_help)
    # Also accepted after the action; SUPPRESS keeps a --db given before the action when none follows it.
    common = type(parser)(add_help=False)  # the CLI's parser class: an option given twice is refused
    common.add_argument("--db", type=DATABASE, metavar="PATH", default=argparse.SUPPRESS, help=db_help)
    return actions, common


def add_model_source(parser: argparse.ArgumentParser) -> None:
    source = parser.add_mutually_exclusive_group(required=True)
    source.add_argument("--model", type=MODEL_DIR, metavar="MODEL_DIR", help="a bundle made by 'python -m nnfb train'")
    source.add_argument(
        "--train", type=INPUT_FILE, metavar="TRAIN.csv", help="train a model on this labelled table first"
    )
    add_shared_option(parser, "--schema", "feature schema for --train (default: next to it)")
    add_shared_option(parser, "--seed", f"random seed (0 to {SEED_MAX}) for training and seeded methods")
    parser.add_argument(
        "--train-rows",
        type=TRAIN_ROWS,
        default=None,
        metavar="N",
        help="with --train: train on a seeded random N of its strokes (the dashboard's default subset, same --seed)",
    )


def add_session_source(parser: argparse.ArgumentParser, session_help: str) -> None:
    """Where the model (``--model`` or ``--train``, with ``--schema`` and ``--seed``) and the strokes come from."""
    add_model_source(parser)
    source = parser.add_mutually_exclusive_group(required=True)
    source.add_argument("--session", type=INPUT_FILE, metavar="SESSION.csv", help=session_help)
    source.add_argument(
        "--log",
        type=INPUT_FILE,
        metavar="RAW.csv",
        help="instead of --session: a raw simulator log (time, x, y, z, ...), cut into strokes",
    )


def add_method_options(parser: argparse.ArgumentParser) -> None:
    """``--method`` and the constraint options (λ, β, ε, C, frozen features, bounds)."""
    parser.add_argument(
        "--method",
        default="nnfb",
        help="nnfb (default), nnfb-paper (the paper's NNFB over the whole valid range), exhaustive, rr, ri, sv, ilp, "
        "a comma list, or all",
    )
    add_constraint_options(parser)


def add_constraint_options(parser: argparse.ArgumentParser) -> None:
    add_shared_option(
        parser,
        "--lambda",
        f"preference for small changes, {LAMBDA.describe()} (0 = none; larger = smaller suggestions)",
    )
    add_shared_option(
        parser,
        "--typicality",
        f"NNFB's weight for values typical of experts, {TYPICALITY.describe()} (0 = none; larger = suggestions "
        "nearer the experts' median; default: the model's own, chosen at training)",
    )
    parser.add_argument(
        "--epsilon", dest="eps", type=EPSILON, default=None, help=f"NNFB's relative step ε, {EPSILON.describe()}"
    )
    add_shared_option(parser, "--max-changes", "most features a feedback changes (at least 1)")
    parser.add_argument("--freeze", default="", metavar="F1,F2", help="features that must not change")
    ranges = parser.add_mutually_exclusive_group()
    ranges.add_argument(
        "--expert-range",
        type=EXPERT_QUANTILE,
        default=None,
        metavar="Q",
        help="suggestions stay within the experts' Q-(1-Q) quantiles of the training data (default 0.05; "
        "--bound and the schema's advice range take precedence)",
    )
    ranges.add_argument(
        "--data-range",
        action="store_true",
        help="suggestions may go anywhere in the valid range (the paper's behaviour) instead of where experts are",
    )
    parser.add_argument(
        "--bound",
        action="append",
        default=[],
        metavar="FEATURE=LO:HI",
        help="allowed range in original units (repeatable, once per feature; LO or HI may be empty)",
    )
