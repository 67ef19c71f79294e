"""Reading what a command works on: the model, the session, the constraints, and its input files checked first.

What a command needs to run is imported inside the function that needs it, so importing this module stays cheap.

* **The model and the strokes.** :func:`get_bundle` loads ``--model`` or trains on ``--train``;
  :func:`load_session` reads ``--session`` (or cuts ``--log`` into strokes) against the model's features;
  :func:`parse_settings` and :func:`nnfb_params` turn the constraint options into :class:`FeedbackSettings` and the
  method parameters; :func:`read_feedback_inputs` does all of it in the order that fails fastest.
* **Inputs checked before any work.** :func:`table_inputs` lists the files a command reads (with the schemas the
  loader picks up next to them); :func:`check_inputs` checks that each exists and can be read, so a typo in
  ``--session`` does not wait for ``--train`` to finish training.
"""

from __future__ import annotations

import argparse
import os
import sys
from collections.abc import Callable, Mapping
from dataclasses import dataclass, fields
from pathlib import Path
from typing import TYPE_CHECKING, Any

from nnfb.cli.options import WHOLE_NUMBER
from nnfb.cli.outputs import check_outputs, shown_path, terminal_text
from nnfb.errors import InputError
from nnfb.limits import MAX_SCHEMA_BYTES, MAX_VALUE
from nnfb.text import quote

if TYPE_CHECKING:
    from nnfb.bundle import ModelBundle
    from nnfb.constraints import FeedbackSettings
    from nnfb.data import StrokeTable
    from nnfb.schema import Schema


def limit_torch_threads(*, only_if_imported: bool = False) -> None:
    """One torch thread (``NNFB_TORCH_THREADS`` overrides): per stroke the work is tiny, and on a shared 2-core
    machine a second thread only adds synchronisation. The command line is an application, so it may set this
    process-wide knob the library must not. With ``only_if_imported``, torch is not imported for it."""
    if only_if_imported and "torch" not in sys.modules:
        return
    text = os.environ.get("NNFB_TORCH_THREADS", "1")
    if not WHOLE_NUMBER.fullmatch(text.strip()) or not 1 <= int(text) <= 1024:
        raise InputError(
            f"NNFB_TORCH_THREADS must be a whole number from 1 to 1024, got {quote(text)}; fix or unset it."
        )
    import torch

    torch.set_num_threads(int(text))


# The model kinds of a whole bundle, as ``nnfb train`` saves it and the dashboard trains it (``MODEL_KINDS``, whose
# import needs torch: a test ties the two). ``report --train`` trains them whatever ``--method`` asks for: the model
# id covers the kinds, so a report of NNFB alone names the dashboard's model, and its printed command (which names
# the methods, never the kinds) gives that model again.
REPORT_KINDS = ("nn", "forest")


def model_kinds_for(methods: tuple[str, ...]) -> tuple[str, ...]:
    """The model kinds ``methods`` search on (the network when none), in the registry's order (``MODEL_KINDS``):
    what ``feedback`` and ``stream`` train with ``--train``, as little as the methods need."""
    from nnfb.bundle.kinds import MODEL_KINDS
    from nnfb.methods import METHODS

    needed = {METHODS[name].model_kind for name in methods}
    return tuple(kind for kind in MODEL_KINDS if kind in needed) or ("nn",)


def get_bundle(args: argparse.Namespace, kinds: tuple[str, ...] = ("nn",)) -> ModelBundle:
    """The model of ``--model`` (loaded) or ``--train`` (trained on that table, or on a seeded subset of
    ``--train-rows`` strokes, with ``--schema`` and ``--seed``)."""
    if args.model:
        return load_bundle(args)
    from nnfb.bundle import train_bundle
    from nnfb.data import load_strokes

    table = load_strokes(args.train, schema=args.schema, require_labels=True, progress=reading_progress(args.train))
    limit_torch_threads()
    from nnfb.model_cache import training_subset

    return train_bundle(training_subset(table, args.train_rows, args.seed), kinds=kinds, random_state=args.seed)


# A table smaller than this reads in well under a second: no bar for it.
READING_BAR_BYTES = 8 * 2**20


def reading_progress(path: str | os.PathLike[str] | None) -> Callable[[int, int], None] | None:
    """A bar "reading NAME" on standard error while a large table loads (``load_strokes(progress=)``), when
    standard error is a terminal; None otherwise (pipes, logs and tests get nothing, and tqdm is not imported)."""
    if path is None:
        return None
    try:
        size = os.path.getsize(path) if sys.stderr.isatty() else 0
    except (OSError, ValueError, AttributeError):
        return None
    if size == 0 or size < READING_BAR_BYTES:
        return None
    from tqdm import tqdm

    bar = tqdm(
        total=size,
        desc=f"reading {terminal_text(Path(path).name)}",
        unit="B",
        unit_scale=True,
        file=sys.stderr,
        leave=False,
    )

    def hear(done: int, total: int) -> None:
        bar.update(max(0, done - bar.n))
        if done >= total:
            bar.close()

    return hear


def load_bundle(args: argparse.Namespace) -> ModelBundle:
    from nnfb.bundle import ModelBundle

    if getattr(args, "train_rows", None) is not None:
        raise InputError(
            f"--train-rows takes a positive number of strokes and goes with --train, got {args.train_rows}."
        )
    limit_torch_threads(only_if_imported=True)  # a bundle that still needs torch to rate strokes
    bundle = ModelBundle.load(args.model)
    if getattr(args, "schema", None) and not getattr(args, "reference", None):
        _check_model_schema(args.schema, bundle)
    return bundle


def _check_model_schema(path: str, bundle: ModelBundle) -> None:
    """``--schema`` with ``--model`` (it belongs to ``--train``): taken when it says what the model's own schema
    says of its features, refused otherwise. It was ignored: a user who froze metrics or set advice ranges in it
    got a run without them, and nothing said so."""
    if schema_differs(path, bundle.schema):
        raise InputError(
            f"--schema goes with --train (or report's --reference): the model keeps the schema it was trained with "
            f"(units, ranges, frozen metrics), and {quote(path)} differs from it; given here it would change "
            "nothing. For this run use --freeze and --bound; to change the model's schema, train it again with "
            "--schema."
        )


def schema_differs(path: str, schema: Schema) -> bool:
    """Whether the schema file ``path`` says something else of ``schema``'s features than ``schema`` does (what it
    says of other columns does not count): a ``--schema`` that a model's own schema would silently override."""
    from nnfb.schema import Schema  # imported on use, as the command line imports the library

    return Schema.load(path).restricted_to(schema.names).to_dict() != schema.to_dict()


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

    return load_strokes(path, features=bundle.feature_names, schema=bundle.schema, progress=reading_progress(path))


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
    if args.plausibility is not None:  # --typicality; None: the model's own β (nnfb.plausibility)
        params["plausibility"] = args.plausibility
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
        """The keyword arguments of :func:`nnfb.feedback.generate_feedback` besides the bundle and the session: every
        other field, by its name (methods, settings, method_params, random_state)."""
        return {f.name: getattr(self, f.name) for f in fields(self) if f.name not in ("bundle", "session")}


def read_feedback_inputs(
    args: argparse.Namespace,
    outputs: Mapping[str, str | None] | None = None,
    *,
    kinds: tuple[str, ...] | None = None,
) -> FeedbackInputs:
    """Methods, constraints, the input files and the outputs (``outputs``: option → path) are checked first, so
    that a bad option fails before a model is trained; then the model and the session (checked against the
    model's features). With ``--train`` the model has ``kinds`` (default: what the methods need,
    :func:`model_kinds_for`)."""
    from nnfb.methods import expand_method_names

    methods = expand_method_names(args.method)
    settings = parse_settings(args)
    if outputs:
        check_outputs(outputs, inputs=table_inputs(args), bundles=bundle_inputs(args), databases=library_paths())
    bundle = load_bundle(args) if args.model else None  # quick, and first on the command line
    check_inputs(args)
    bundle = bundle or get_bundle(args, kinds or model_kinds_for(methods))
    session = load_session(args.session or args.log, bundle, raw=not args.session)
    return FeedbackInputs(methods, settings, bundle, session, nnfb_params(args), args.seed)


# -- inputs checked before any work ------------------------------------------------------------------------------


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

    Schema.load(path)  # its own one-line messages: missing, a folder or device, not JSON, an unknown key...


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
