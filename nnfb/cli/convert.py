"""``python -m nnfb convert-model OLD_DIR --data TRAIN.csv --out NEW_DIR``: a format-1 bundle to format 2.

Read a format-1 model bundle, check it against the table it was trained on, compute what format 1 lacks (the
experts' quantiles, the calibration and validation summary) and write a format-2 bundle signed with this
installation's key. The old folder is left as it is.
"""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import TYPE_CHECKING

from nnfb.cli.options import INPUT_FILE, MODEL_DIR, add_shared_option
from nnfb.errors import BundleError, InputError
from nnfb.text import quote

if TYPE_CHECKING:
    from nnfb.bundle.format1 import Format1Bundle

DESCRIPTION = __doc__.split("\n\n")[1]


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("old_dir", type=MODEL_DIR, metavar="OLD_DIR", help="the format-1 bundle folder")
    parser.add_argument(
        "--data", required=True, type=INPUT_FILE, metavar="TRAIN.csv", help="the table the model was trained on"
    )
    add_shared_option(parser, "--schema", "feature schema of the table (default: next to it)")
    parser.add_argument("--out", required=True, metavar="NEW_DIR", help="a new folder for the converted bundle")


def run(args: argparse.Namespace) -> int:
    from nnfb.bundle import ModelBundle, check_bundle_destination
    from nnfb.bundle.format1 import convert, read_format1
    from nnfb.cli.inputs import reading_progress
    from nnfb.data import load_strokes

    old_dir, out = Path(args.old_dir), check_bundle_destination(args.out)
    for given in (old_dir, Path(args.data)):
        if _overlaps(out, given):
            raise InputError(
                f"--out {quote(args.out)} is (or holds, or is inside) the input {quote(str(given))}; "
                "write the converted model to a new folder."
            )
    old = read_format1(old_dir)
    if args.schema:
        _check_schema(args.schema, old)
    table = load_strokes(args.data, schema=args.schema, require_labels=True, progress=reading_progress(args.data))
    bundle = convert(old, table)
    bundle.save(out)
    ModelBundle.load(out)  # what was written loads back, with every check
    conversion, validation = bundle.training["conversion"], bundle.validation
    network = ""
    if validation is not None:
        accuracy = validation["accuracy"]
        network = (
            f"; calibration {conversion['calibration']} on the {conversion['validation_split']} split "
            f"(T = {validation['temperature']:.3g}"
            + (f", held-out accuracy {accuracy:.3f}" if accuracy is not None else "")
            + ")"
        )
    print(f"Converted model {bundle.model_id} ({', '.join(bundle.models)}) to bundle format 2{network}; saved to {out}")
    return 0


def _check_schema(path: str, old: Format1Bundle) -> None:
    """``--schema`` must say what the format-1 bundle's own schema says of its features: the converted bundle keeps
    that one (the model was trained with it), so a schema that differs would have read the table one way and been
    silently not the model's."""
    from nnfb.cli.inputs import schema_differs
    from nnfb.schema import Schema

    try:
        recorded = Schema.from_dict(
            old.metadata.get("schema"), source=f"{old.where}: metadata.json's schema", stored=True
        )
    except InputError as err:
        raise BundleError(str(err)) from None
    if schema_differs(path, recorded):
        raise InputError(
            f"--schema {quote(path)} differs from the schema the model was trained with (units, ranges, frozen "
            "metrics), which the converted model keeps; leave --schema out, or give the schema it was trained with."
        )


def _overlaps(a: Path, b: Path) -> bool:
    a, b = a.resolve(), b.resolve()
    return a == b or a.is_relative_to(b) or b.is_relative_to(a)
