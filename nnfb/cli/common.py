"""Options and steps shared by the sub-commands: option types, getting a model, checking and writing outputs.

Importing this module is cheap on purpose (no numpy, pandas or torch at module level): ``python -m nnfb --help``
and every ``<command> --help`` build their parsers from it. What a command needs to run is imported inside the
function that needs it.

For every command (the session library's included):

* **Option types.** :class:`Whole` and :class:`Real` range-check a number while the command line is parsed, so
  ``--seed -5``, ``--lambda nan`` or ``--hidden-size 100000000`` fail in one line before any work;
  :data:`INPUT_FILE`, :data:`MODEL_DIR`, :data:`OUTPUT_FILE` and :data:`OUTPUT_DIR` mark what a path option is
  (the CLI's own tests enumerate every option by these types). A single-valued option given twice is refused
  (:class:`StoreOnce`, installed by the CLI's parser class).
* **Outputs never destroy inputs.** :func:`check_outputs` (a file output) and :func:`check_bundle_destination`
  (``train --out``) refuse, before any work, an output that is an input, lies inside a model bundle, is an SQLite
  database (a session library), a folder, or — for a bundle — a device or a folder nnfb did not write.
  :func:`write_output` writes through :mod:`nnfb.files` (temporary file + rename) and turns a full disk or a
  closed standard output into one line.
* **Terminal text.** :func:`terminal_text` escapes control characters (and bidirectional overrides) in text shown
  on a terminal, so an id such as ``"\\x1b]0;pwned\\x07"`` is printed, not obeyed.
"""

from __future__ import annotations

import argparse
import json
import os
import re
import shutil
import sys
import tempfile
from collections.abc import Iterable, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

from nnfb.errors import InputError
from nnfb.limits import MAX_COLUMNS, MAX_VALUE
from nnfb.text import quote

if TYPE_CHECKING:
    from nnfb.bundle import ModelBundle
    from nnfb.constraints import FeedbackSettings
    from nnfb.data import StrokeTable

SEED_MAX = 2**32 - 1  # numpy, torch and scikit-learn all take seeds in [0, 2**32 - 1]
SQLITE_HEADER = b"SQLite format 3\x00"
_SQLITE_SIDE_FILES = ("-wal", "-shm", "-journal")
_WHOLE = re.compile(r"[+-]?[0-9]+")
# C0 controls except tab and newline, DEL, C1 controls, and the bidirectional overrides that reorder what a
# terminal shows ("Trojan source").
_TERMINAL_ESCAPES = {
    code: f"\\x{code:02x}" if code < 0x100 else f"\\u{code:04x}"
    for code in (
        *range(0x00, 0x09),
        *range(0x0B, 0x20),
        *range(0x7F, 0xA0),
        *range(0x202A, 0x202F),
        *range(0x2066, 0x206A),
    )
}


# -- option types -----------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class Whole:
    """An argparse ``type``: a whole number written in digits, from ``minimum`` to ``maximum`` (or one of
    ``special``, e.g. ``{-1: "one per core"}``). Anything else fails while parsing, in one line."""

    minimum: int
    maximum: int
    special: tuple[tuple[int, str], ...] = ()

    def __call__(self, text: str) -> int:
        value = int(text) if _WHOLE.fullmatch(text.strip()) and len(text.strip()) < 40 else None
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


class StoreOnce(argparse._StoreAction):
    """``store``, except that an option given twice is refused: ``--seed 1 --seed 2`` is a mistake, not a choice."""

    def __call__(self, parser, namespace, values, option_string=None) -> None:  # noqa: ANN001 (argparse's API)
        given = namespace.__dict__.setdefault("_options_given", set())
        if option_string is not None and self.dest in given:
            parser.error(f"{'/'.join(self.option_strings)} is given twice; give it once")
        given.add(self.dest)
        super().__call__(parser, namespace, values, option_string)


# -- options shared by several commands ---------------------------------------------------------------------------


def add_model_source(parser: argparse.ArgumentParser) -> None:
    source = parser.add_mutually_exclusive_group(required=True)
    source.add_argument("--model", type=MODEL_DIR, metavar="MODEL_DIR", help="a bundle made by 'python -m nnfb train'")
    source.add_argument(
        "--train", type=INPUT_FILE, metavar="TRAIN.csv", help="train a model on this labelled table first"
    )
    parser.add_argument(
        "--schema", type=INPUT_FILE, metavar="SCHEMA.json", help="feature schema for --train (default: next to it)"
    )
    parser.add_argument(
        "--seed", type=SEED, default=0, help=f"random seed (0 to {SEED_MAX}) for training and seeded methods"
    )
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
    """``--method`` and the constraint options (λ, ε, C, frozen features, bounds)."""
    parser.add_argument(
        "--method",
        default="nnfb",
        help="nnfb (default), nnfb-paper (the paper's NNFB over the whole valid range), exhaustive, rr, ri, sv, ilp, "
        "a comma list, or all",
    )
    add_constraint_options(parser)


LAMBDA = Real(0.0, 1e6)
EPSILON = Real(0.0, 1.0, open_minimum=True, open_maximum=True)
EXPERT_QUANTILE = Real(0.0, 0.5, open_maximum=True)  # nnfb.ranges.check_expert_quantile's range
TRAIN_ROWS = Whole(1, 100_000_000)


def add_constraint_options(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "--lambda",
        dest="lam",
        type=LAMBDA,
        default=None,
        help=f"preference for small changes, {LAMBDA.describe()} (0 = none; larger = smaller suggestions)",
    )
    parser.add_argument(
        "--epsilon", dest="eps", type=EPSILON, default=None, help=f"NNFB's relative step ε, {EPSILON.describe()}"
    )
    parser.add_argument(
        "--max-changes", type=MAX_CHANGES, default=1, metavar="C", help="most features a feedback changes (at least 1)"
    )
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


# -- getting the model and the strokes ------------------------------------------------------------------------------


def limit_torch_threads(*, only_if_imported: bool = False) -> None:
    """One torch thread (``NNFB_TORCH_THREADS`` overrides): per stroke the work is tiny, and on a shared 2-core
    machine a second thread only adds synchronisation. The command line is an application, so it may set this
    process-wide knob the library must not. With ``only_if_imported``, torch is not imported for it."""
    if only_if_imported and "torch" not in sys.modules:
        return
    text = os.environ.get("NNFB_TORCH_THREADS", "1")
    if not _WHOLE.fullmatch(text.strip()) or not 1 <= int(text) <= 1024:
        raise InputError(
            f"NNFB_TORCH_THREADS must be a whole number from 1 to 1024, got {quote(text)}; fix or unset it."
        )
    import torch

    torch.set_num_threads(int(text))


def model_kinds_for(methods: tuple[str, ...]) -> tuple[str, ...]:
    from nnfb.methods import METHODS

    kinds = []
    for name in methods:
        kind = METHODS[name].model_kind
        if kind not in kinds:
            kinds.append(kind)
    return tuple(kinds) or ("nn",)


def get_bundle(args: argparse.Namespace, kinds: tuple[str, ...] = ("nn",)) -> ModelBundle:
    """The model of ``--model`` (loaded) or ``--train`` (trained on that table, or on a seeded subset of
    ``--train-rows`` strokes, with ``--schema`` and ``--seed``)."""
    if args.model:
        return load_bundle(args)
    from nnfb.bundle import train_bundle
    from nnfb.data import load_strokes

    table = load_strokes(args.train, schema=args.schema, require_labels=True)
    limit_torch_threads()
    from nnfb.model_cache import training_subset

    return train_bundle(training_subset(table, args.train_rows, args.seed), kinds=kinds, random_state=args.seed)


def load_bundle(args: argparse.Namespace) -> ModelBundle:
    from nnfb.bundle import ModelBundle

    if getattr(args, "train_rows", None) is not None:
        raise InputError(
            f"--train-rows takes a positive number of strokes and goes with --train, got {args.train_rows}."
        )
    limit_torch_threads(only_if_imported=True)  # a bundle that still needs torch to rate strokes
    return ModelBundle.load(args.model)


def load_session(path: str, bundle: ModelBundle, *, raw: bool = False) -> StrokeTable:
    """The session's strokes: a stroke table, or (``raw``) the strokes cut from a raw simulator log."""
    if raw:
        from nnfb.cli import warn
        from nnfb.trajectory.convert import session_from_log

        extraction = session_from_log(path, features=bundle.feature_names, schema=bundle.schema)
        for message in extraction.warnings:
            warn(message)
        return extraction.table
    from nnfb.data import load_strokes

    return load_strokes(path, features=bundle.feature_names, schema=bundle.schema)


def parse_settings(args: argparse.Namespace) -> FeedbackSettings:
    from nnfb.constraints import FeedbackSettings
    from nnfb.ranges import DEFAULT_EXPERT_QUANTILE

    frozen = [f.strip() for f in args.freeze.split(",") if f.strip()]
    bounds: dict[str, tuple[float | None, float | None]] = {}
    for text in args.bound:
        name, sep, rest = text.partition("=")
        lo_text, colon, hi_text = rest.partition(":")
        name = name.strip()
        if not sep or not colon or not name:
            raise InputError(f"--bound {quote(text)} is not FEATURE=LO:HI, e.g. --bound drill_force=0.2:0.9.")
        if name in bounds:
            raise InputError(f"--bound is given twice for {quote(name)}; give one range per feature.")
        lo, hi = (_bound_value(part, text) for part in (lo_text, hi_text))
        if lo is not None and hi is not None and lo > hi:
            raise InputError(f"--bound {quote(text)}: LO {lo:g} is above HI {hi:g}; swap them.")
        bounds[name] = (lo, hi)
    quantile = getattr(args, "expert_range", None)
    return FeedbackSettings.create(
        max_changes=args.max_changes,
        bounds=bounds,
        frozen=frozen,
        advice_range="data" if getattr(args, "data_range", False) else "experts",
        expert_quantile=DEFAULT_EXPERT_QUANTILE if quantile is None else quantile,
    )


def _bound_value(part: str, text: str) -> float | None:
    if not part.strip():
        return None
    try:
        value = float(part)
    except ValueError:
        raise InputError(f"--bound {quote(text)}: LO and HI must be numbers, e.g. drill_force=0.2:0.9.") from None
    if not abs(value) <= MAX_VALUE:  # NaN fails too
        raise InputError(
            f"--bound {quote(text)}: LO and HI must be finite numbers within ±{MAX_VALUE:.2g}, "
            f"got {quote(part.strip())}."
        )
    return value


def nnfb_params(args: argparse.Namespace) -> dict[str, dict[str, float]]:
    params = {}
    if args.lam is not None:
        params["lam"] = args.lam
    if args.eps is not None:
        params["eps"] = args.eps
    return {"nnfb": params} if params else {}


@dataclass(frozen=True)
class FeedbackInputs:
    """What a command that generates feedback for a session works on, read from the options of
    :func:`add_session_source` and :func:`add_method_options` by :func:`read_feedback_inputs`."""

    methods: tuple[str, ...]
    settings: FeedbackSettings
    bundle: ModelBundle
    session: StrokeTable
    method_params: dict[str, dict[str, float]]
    random_state: int

    def feedback_kwargs(self) -> dict[str, Any]:
        """The keyword arguments of :func:`nnfb.feedback.generate_feedback` besides the bundle and the session."""
        return {
            "methods": self.methods,
            "settings": self.settings,
            "method_params": self.method_params,
            "random_state": self.random_state,
        }


def read_feedback_inputs(args: argparse.Namespace, outputs: Mapping[str, str | None] | None = None) -> FeedbackInputs:
    """Methods, constraints, the input files and the outputs (``outputs``: option → path) are checked first, so
    that a bad option fails before a model is trained; then the model and the session (checked against the
    model's features)."""
    from nnfb.methods import expand_method_names

    methods = expand_method_names(args.method)
    settings = parse_settings(args)
    if outputs:
        check_outputs(outputs, inputs=table_inputs(args), bundles=bundle_inputs(args), databases=library_paths())
    bundle = load_bundle(args) if args.model else None  # quick, and first on the command line
    check_inputs(args)
    bundle = bundle or get_bundle(args, model_kinds_for(methods))
    session = load_session(args.session or args.log, bundle, raw=not args.session)
    return FeedbackInputs(methods, settings, bundle, session, nnfb_params(args), args.seed)


# -- outputs never destroy inputs --------------------------------------------------------------------------------


def table_inputs(args: argparse.Namespace, *, implicit: bool = True) -> dict[str, str]:
    """The files a command reads, by option (``--data``, ``--train``, ``--session``, ``--reference``, ``--schema``),
    with (``implicit``) the schema file the loader picks up next to each table when no ``--schema`` is given."""
    from nnfb.schema import find_schema_file

    found: dict[str, str] = {}
    for dest in ("data", "train", "session", "log", "reference", "previous", "decisions", "schema"):
        value = getattr(args, dest, None)
        for i, path in enumerate(value if isinstance(value, list) else [value]):
            if path:
                found[f"--{dest}" + (f" #{i + 1}" if isinstance(value, list) and len(value) > 1 else "")] = path
    for option, path in list(found.items()) if implicit else []:
        if option != "--schema" and not getattr(args, "schema", None):
            schema = find_schema_file(path)
            if schema is not None:
                found.setdefault(f"the schema next to {option}", str(schema))
    return found


MAX_SCHEMA_BYTES = 16 * 2**20  # a schema is a few kilobytes of JSON


def check_inputs(args: argparse.Namespace) -> None:
    """Every table and schema the command will read exists and can be read (with the loader's wording), before
    any work: a typo in ``--session`` must not wait for ``--train`` to finish training."""
    from nnfb.data import check_table_path

    for option, path in table_inputs(args, implicit=False).items():
        if option == "--schema":
            check_schema_path(path)
        elif not option.startswith("--decisions"):  # read (and checked) by the report itself
            check_table_path(path)


def check_schema_path(path: str) -> None:
    from nnfb.schema import Schema

    check_small_file(path, "Schema file", "the schema's .json file")
    Schema.load(path)  # its own one-line messages: missing, not JSON, an unknown key...


def check_small_file(path: str, what: str, give: str) -> None:
    """Refuse a small JSON input (a schema, decisions) that is a folder, a device such as /dev/zero, or over
    :data:`MAX_SCHEMA_BYTES`, before it is read whole. A missing file is left to the reader's own message."""
    file = Path(path)
    if file.exists() and (not file.is_file() or file.stat().st_size > MAX_SCHEMA_BYTES):
        raise InputError(
            f"{what} {shown_path(file)} is not a JSON file of at most {MAX_SCHEMA_BYTES // 2**20} MiB "
            f"(it is a folder, a device or too big); give {give}."
        )


def library_paths() -> list[Path]:
    """The session library this installation uses (``$NNFB_DB`` or the default): never an output, even before the
    file exists (an existing library is recognised by its SQLite header wherever it is)."""
    from nnfb.store.location import resolve_db_path

    return [resolve_db_path()]


def bundle_inputs(args: argparse.Namespace) -> dict[str, str]:
    return {"--model": args.model} if getattr(args, "model", None) else {}


def check_outputs(
    outputs: Mapping[str, str | None],
    *,
    inputs: Mapping[str, str] | None = None,
    bundles: Mapping[str, str] | None = None,
    databases: Iterable[str | os.PathLike[str]] = (),
) -> None:
    """Refuse (``InputError``, before any work) a file output that would destroy something: an input (the same
    file, also through a link), a file inside a model bundle, a session library (any SQLite file, its ``-wal``/
    ``-shm``/``-journal`` files, or one of ``databases``), an existing folder, or another output of the same run.

    ``outputs`` maps an option (``"--out"``) to its path (None: not given, e.g. standard output).
    """
    given = {option: Path(path) for option, path in outputs.items() if path is not None}
    seen: dict[Path, str] = {}
    for option, path in given.items():
        shown = shown_path(path)
        if path.is_dir():
            raise InputError(
                f"{option} {shown} is a folder; give a file name inside it, e.g. {shown_path(path / 'feedback.json')}."
            )
        for input_option, input_path in (inputs or {}).items():
            if _same_file(path, Path(input_path)):
                raise InputError(
                    f"{option} {shown} is the input {input_option}; writing it would destroy that file. "
                    f"Choose another {option}."
                )
        for bundle_option, bundle_dir in (bundles or {}).items():
            if _inside(path, Path(bundle_dir)):
                raise InputError(
                    f"{option} {shown} is inside the model bundle {bundle_option} "
                    f"{shown_path(bundle_dir)}; writing there would break the model. Choose a file "
                    "outside it."
                )
        if _is_library(path, databases):
            raise InputError(
                f"{option} {shown} is a session library (an SQLite database); nnfb never writes over "
                f"one. Choose another {option}."
            )
        key = _resolved(path)
        if key in seen:
            raise InputError(f"{seen[key]} and {option} are the same file {shown}; give two different files.")
        seen[key] = option


def check_bundle_destination(out: str, *, inputs: Mapping[str, str] | None = None) -> Path:
    """Refuse (``InputError``, before training) a ``train --out`` that is not a new folder or an nnfb bundle to
    replace: a file, a device such as ``/dev/null``, a folder nnfb did not write, a folder inside a bundle, a
    folder that holds an input, or one that cannot be created. Returns the destination."""
    path = Path(out)
    shown = shown_path(path)
    if path.exists() or path.is_symlink():
        if not path.is_dir():
            kind = "a file" if path.is_file() else "not a folder (a device, pipe or broken link)"
            raise InputError(
                f"--out {shown} is {kind}; give a new folder for the model (or an nnfb model bundle to replace)."
            )
        if not is_bundle_dir(path) and any(path.iterdir()):
            raise InputError(
                f"--out {shown} is a folder that is not an nnfb model bundle; nnfb only replaces its own "
                "bundles. Give a new folder for the model."
            )
    for input_option, input_path in (inputs or {}).items():
        if _inside(Path(input_path), path):
            raise InputError(
                f"--out {shown} holds the input {input_option} {shown_path(input_path)}; writing the model "
                "there would destroy it. Give a new folder for the model."
            )
    ancestor = _resolved(path).parent
    while not ancestor.exists():
        ancestor = ancestor.parent
    for folder in (ancestor, *ancestor.parents):
        if is_bundle_dir(folder):
            raise InputError(
                f"--out {shown} is inside the model bundle {shown_path(folder)}; give a folder outside it."
            )
    if not ancestor.is_dir():
        raise InputError(f"--out {shown} cannot be created: {shown_path(ancestor)} is a file, not a folder.")
    if not os.access(ancestor, os.W_OK | os.X_OK):
        raise InputError(f"--out {shown} cannot be created: no permission to write in {shown_path(ancestor)}.")
    return path


def is_bundle_dir(path: Path) -> bool:
    """Whether ``path`` is a folder nnfb wrote a model bundle to (its ``metadata.json`` carries nnfb's format tag)."""
    meta = path / "metadata.json"
    try:
        if not meta.is_file() or meta.stat().st_size > 64 * 2**20:
            return False
        document = json.loads(meta.read_text(encoding="utf-8"))
    except (OSError, ValueError, RecursionError):
        return False
    return isinstance(document, dict) and document.get("format") == "nnfb-model-bundle"


def save_bundle(bundle: ModelBundle, out: str | Path) -> Path:
    """Save ``bundle`` to a temporary folder next to ``out`` and rename it into place (replacing an old bundle
    there), so that a failure (a full disk) leaves the old bundle, or nothing, never half a bundle."""
    destination = Path(out)
    parent = destination.parent
    try:
        parent.mkdir(parents=True, exist_ok=True)
        staging = Path(tempfile.mkdtemp(prefix=f".{destination.name}.", suffix=".tmp", dir=parent))
    except OSError as err:
        raise InputError(f"Cannot write the model to {shown_path(destination)}: {err.strerror or err}.") from err
    old: Path | None = None
    try:
        bundle.save(staging)
        if destination.exists():
            old = Path(tempfile.mkdtemp(prefix=f".{destination.name}.", suffix=".old", dir=parent))
            os.replace(destination, old / "bundle")
        os.replace(staging, destination)
    except OSError as err:
        shutil.rmtree(staging, ignore_errors=True)
        if old is not None and (old / "bundle").exists() and not destination.exists():
            os.replace(old / "bundle", destination)  # put the previous bundle back
        raise InputError(
            f"Cannot write the model to {shown_path(destination)}: {err.strerror or err}; free some "
            "space or choose another --out."
        ) from err
    except BaseException:
        shutil.rmtree(staging, ignore_errors=True)
        raise
    finally:
        if old is not None:
            shutil.rmtree(old, ignore_errors=True)
    return destination


def write_output(text: str, out: str | None) -> None:
    """Write ``text`` to the file ``out`` (temporary file + rename; a device or pipe such as ``/dev/stdout`` is
    written directly), or to standard output when ``out`` is None. A session library (an SQLite file) is never
    written over; a full disk, a missing permission or a closed standard output raise one-line
    :class:`InputError`."""
    if out is None:
        write_stdout(text if text.endswith("\n") else text + "\n")
        return
    from nnfb.files import write_text_atomic

    path = Path(out)
    if _is_library(path, ()):  # the last line of defence, whatever the command checked before
        raise InputError(
            f"{shown_path(path)} is a session library (an SQLite database); nnfb never writes over one. "
            "Choose another --out."
        )
    try:
        if path.exists() and not path.is_file() and not path.is_dir():
            with path.open("w", encoding="utf-8") as handle:  # /dev/stdout, a named pipe: nothing to rename
                handle.write(text)
        else:
            path.parent.mkdir(parents=True, exist_ok=True)
            write_text_atomic(path, text)
    except OSError as err:
        raise InputError(
            f"Cannot write {shown_path(path)}: {err.strerror or err}; free some space or choose another --out."
        ) from err


def write_stdout(text: str) -> None:
    """Write ``text`` to standard output and flush it (control characters escaped when it is a terminal).

    A reader that hung up (``| head``) ends the output quietly; any other failure (``> /dev/full``, a closed
    standard output) raises one-line :class:`InputError`.
    """
    stream = sys.stdout
    if stream is None or getattr(stream, "closed", False):
        raise InputError("Standard output is closed; give --out FILE or let the command write to a terminal or pipe.")
    try:
        stream.write(terminal_text(text) if _isatty(stream) else text)
        stream.flush()
    except BrokenPipeError:
        silence_stdout()
    except OSError as err:
        silence_stdout()
        raise InputError(f"Cannot write to standard output: {err.strerror or err}; give --out FILE instead.") from err


def silence_stdout() -> None:
    """Point standard output at /dev/null, so that Python's final flush at exit cannot fail (and print) again."""
    try:
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
        os.close(devnull)
    except (OSError, ValueError, AttributeError):
        pass


def terminal_text(text: str) -> str:
    r"""``text`` with control characters (except tab and newline) and bidirectional overrides escaped.

    >>> terminal_text("N07\x1b[2J")
    'N07\\x1b[2J'
    """
    return text.translate(_TERMINAL_ESCAPES)


def shown_path(path: str | os.PathLike[str]) -> str:
    """A path quoted for a message, keeping its end (the file name) when it is long; control characters escaped."""
    text = str(path)
    return repr(text) if len(text) <= 60 else repr("…" + text[-59:])


def _isatty(stream: Any) -> bool:
    try:
        return bool(stream.isatty())
    except (AttributeError, ValueError, OSError):
        return False


def _resolved(path: Path) -> Path:
    try:
        return path.expanduser().resolve()
    except (OSError, RuntimeError):  # a symlink loop
        return path.expanduser().absolute()


def _same_file(a: Path, b: Path) -> bool:
    if _resolved(a) == _resolved(b):
        return True
    try:
        return a.exists() and b.exists() and os.path.samefile(a, b)  # a hard link
    except OSError:
        return False


def _inside(path: Path, folder: Path) -> bool:
    return _resolved(path).is_relative_to(_resolved(folder))


def _is_library(path: Path, databases: Iterable[str | os.PathLike[str]]) -> bool:
    candidates = [path]
    for suffix in _SQLITE_SIDE_FILES:
        if path.name.endswith(suffix):
            candidates.append(path.with_name(path.name[: -len(suffix)]))
    for database in databases:
        database = Path(database)
        if any(_same_file(path, database.with_name(database.name + s)) for s in ("", *_SQLITE_SIDE_FILES)):
            return True
    return any(is_sqlite_file(c) for c in candidates)


def is_sqlite_file(path: Path) -> bool:
    """Whether ``path`` is a regular file that starts with SQLite's header (what a session library is)."""
    try:
        if not path.is_file():
            return False
        with path.open("rb") as handle:
            return handle.read(len(SQLITE_HEADER)) == SQLITE_HEADER
    except OSError:
        return False
