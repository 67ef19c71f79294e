"""``python -m nnfb feedback (--model DIR | --train CSV) --session CSV [--method ...] ...``"""

from __future__ import annotations

import argparse

from nnfb.cli import COMMANDS, warn
from nnfb.cli.common import OUTPUT_FILE, add_method_options, add_session_source, read_feedback_inputs, write_output


def add_parser(subparsers: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    parser = subparsers.add_parser("feedback", help=COMMANDS["feedback"])
    add_session_source(parser, "the strokes to give feedback on")
    add_method_options(parser)
    parser.add_argument("--format", choices=("json", "csv"), default="json")
    parser.add_argument("--out", type=OUTPUT_FILE, metavar="FILE", help="write here instead of standard output")
    parser.add_argument("--all-strokes", action="store_true",
                        help="search on strokes the model already rates expert too")
    parser.set_defaults(run=run)


def run(args: argparse.Namespace) -> int:
    inputs = read_feedback_inputs(args, outputs={"--out": args.out})
    from nnfb.export import frame_to_csv, to_json
    from nnfb.feedback import generate_feedback

    run_ = generate_feedback(inputs.bundle, inputs.session, **inputs.feedback_kwargs(), only_novice=not args.all_strokes)
    for message in run_.warnings:
        warn(message)
    text = to_json(run_.to_records()) if args.format == "json" else frame_to_csv(run_.to_frame())
    write_output(text, args.out)
    return 0
