"""``python -m nnfb feedback (--model DIR | --train CSV) --session CSV [--method ...] ...``"""

from __future__ import annotations

import argparse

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
from nnfb.export import frame_to_csv, to_json
from nnfb.feedback import generate_feedback
from nnfb.methods import expand_method_names


def add_parser(subparsers) -> None:
    parser = subparsers.add_parser("feedback", help="generate feedback for every novice stroke of a session")
    add_model_source(parser)
    parser.add_argument("--session", required=True, metavar="SESSION.csv", help="the strokes to give feedback on")
    parser.add_argument("--method", default="nnfb", help="nnfb, exhaustive, ... , a comma list, or all")
    add_constraint_options(parser)
    parser.add_argument("--format", choices=("json", "csv"), default="json")
    parser.add_argument("--out", metavar="FILE", help="write here instead of standard output")
    parser.add_argument("--all-strokes", action="store_true",
                        help="search on strokes the model already rates expert too")
    parser.set_defaults(run=run)


def run(args: argparse.Namespace) -> int:
    methods = expand_method_names(args.method)
    settings = parse_settings(args)
    bundle = get_bundle(args, model_kinds_for(methods))
    session = load_session(args.session, bundle)
    run_ = generate_feedback(
        bundle, session, methods=methods, settings=settings, method_params=nnfb_params(args),
        random_state=args.seed, only_novice=not args.all_strokes,
    )
    for message in run_.warnings:
        warn(message)
    text = to_json(run_.to_records()) if args.format == "json" else frame_to_csv(run_.to_frame())
    write_output(text, args.out)
    return 0
