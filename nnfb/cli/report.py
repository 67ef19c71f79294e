"""``python -m nnfb report (--model DIR | --train CSV) --session CSV --out REPORT.(html|csv|json) [...]``

The format follows the extension of ``--out``. Feedback is generated in chunks of strokes with a progress bar on
standard error (hidden when stderr is not a terminal, or with ``--quiet``).
"""

from __future__ import annotations

import argparse
import sys

from tqdm import tqdm

from nnfb.cli import warn
from nnfb.cli.common import (
    add_constraint_options,
    add_model_source,
    get_bundle,
    load_session,
    model_kinds_for,
    nnfb_params,
    parse_settings,
    write_output,
)
from nnfb.data import load_strokes
from nnfb.errors import InputError
from nnfb.methods import expand_method_names
from nnfb.report import DEFAULT_CHUNK_SIZE, build_report, feedback_in_chunks, format_for_path, render_report


def add_parser(subparsers) -> None:
    parser = subparsers.add_parser(
        "report", help="write a session feedback report (HTML, CSV or JSON, from the --out extension)"
    )
    add_model_source(parser)
    parser.add_argument("--session", required=True, metavar="SESSION.csv", help="the session to report on")
    parser.add_argument("--out", required=True, metavar="REPORT.html",
                        help="where to write the report; .html, .csv or .json decides the format")
    parser.add_argument("--method", default="nnfb", help="nnfb, exhaustive, ... , a comma list, or all")
    add_constraint_options(parser)
    parser.add_argument("--reference", metavar="TRAIN.csv",
                        help="labelled table for the expert ranges in the charts (default: the --train table)")
    parser.add_argument("--title", help="report title (default: participant and session)")
    parser.add_argument("--chunk-size", type=int, default=DEFAULT_CHUNK_SIZE, metavar="N",
                        help=f"strokes per progress step (default {DEFAULT_CHUNK_SIZE})")
    parser.add_argument("--quiet", action="store_true", help="no progress bar")
    parser.set_defaults(run=run)


def run(args: argparse.Namespace) -> int:
    fmt = format_for_path(args.out)  # before any work: a wrong extension should fail at once
    if args.chunk_size < 1:
        raise InputError(f"--chunk-size must be at least 1, got {args.chunk_size}.")
    methods = expand_method_names(args.method)
    settings = parse_settings(args)
    bundle = get_bundle(args, model_kinds_for(methods))
    session = load_session(args.session, bundle)
    reference = None
    if args.reference or args.train:
        reference = load_strokes(args.reference or args.train, schema=args.schema or None,
                                 features=bundle.feature_names, require_labels=True)
    with tqdm(total=len(session) * len(methods), desc="feedback", unit="stroke", file=sys.stderr,
              disable=args.quiet or None, leave=False) as bar:
        run_ = feedback_in_chunks(
            bundle, session, methods=methods, settings=settings, method_params=nnfb_params(args),
            random_state=args.seed, chunk_size=args.chunk_size,
            on_progress=lambda n: bar.update(n * len(methods)),
        )
    report = build_report(bundle, session, run_, reference, title=args.title)
    for message in report.warnings:
        warn(message)
    write_output(render_report(report, fmt), args.out)
    return 0
