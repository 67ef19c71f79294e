"""``python -m nnfb stream (--model DIR | --train CSV) [--method ...] [constraints]``: live feedback for a simulator.

Reads strokes as CSV lines on standard input (the header line first) and writes one JSON line per (stroke, method)
on standard output as soon as it is computed, flushed: the record of ``feedback --format json`` plus
``latency_ms`` (from reading the line to writing its answer). A malformed line gets ``{"error": ..., "line": N}``
and the stream goes on. A bad header exits with status 2 and one line on stderr; the end of input exits 0, and so
does a reader that hangs up (a closed pipe), quietly.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
from collections.abc import Iterator
from typing import BinaryIO

from nnfb.cli import warn
from nnfb.cli.common import (
    add_constraint_options,
    add_model_source,
    get_bundle,
    model_kinds_for,
    nnfb_params,
    parse_settings,
)
from nnfb.methods import expand_method_names
from nnfb.stream import MAX_LINE_LENGTH, FeedbackStream


def add_parser(subparsers) -> None:
    parser = subparsers.add_parser(
        "stream",
        help="live feedback: CSV strokes on stdin, one JSON line per stroke on stdout",
        description="Read strokes as CSV lines on standard input (header first) and answer each with one JSON "
        "line of feedback per method, as soon as it is computed. Malformed lines get an error line.",
    )
    add_model_source(parser)
    parser.add_argument("--method", default="nnfb", help="nnfb, rr, ri, sv, ilp, exhaustive, a comma list, or all")
    add_constraint_options(parser)
    parser.add_argument("--all-strokes", action="store_true",
                        help="search on strokes the model already rates expert too")
    parser.set_defaults(run=run)


def run(args: argparse.Namespace) -> int:
    methods = expand_method_names(args.method)
    settings = parse_settings(args)
    bundle = get_bundle(args, model_kinds_for(methods))
    for message in bundle.warnings:
        warn(message)
    stream = FeedbackStream(
        bundle, methods=methods, settings=settings, method_params=nnfb_params(args), random_state=args.seed,
        only_novice=not args.all_strokes,
    )
    stream.warm_up()  # before the first stroke arrives, so it is not the slow one
    out = sys.stdout.buffer  # UTF-8 whatever the locale: units such as "°" must not fail to encode
    try:
        for answer in stream.run(read_lines(sys.stdin.buffer)):
            for message in answer.warnings:
                warn(message)
            if answer.is_notice:
                continue
            # Latency runs to this moment, just before the write (serialising adds some microseconds).
            record = answer.to_dict(stream.latency_ms(answer) if answer.record is not None else None)
            out.write((json.dumps(record, allow_nan=False, ensure_ascii=False) + "\n").encode("utf-8"))
            out.flush()
    except BrokenPipeError:
        _hang_up()
    return 0


def read_lines(source: BinaryIO) -> Iterator[bytes]:
    """Lines of ``source`` as they arrive; a line over the limit is cut (the stream reports it) and skipped."""
    while True:
        line = source.readline(MAX_LINE_LENGTH + 1)
        if not line:
            return
        if len(line) > MAX_LINE_LENGTH and not line.endswith(b"\n"):
            rest = line
            while rest and not rest.endswith(b"\n"):  # drop the rest of the long line
                rest = source.readline(MAX_LINE_LENGTH + 1)
        yield line


def _hang_up() -> None:
    # The reader closed the pipe (e.g. '| head'): stop quietly, and point stdout at /dev/null so Python's final
    # flush at exit does not raise again (as the Python documentation on SIGPIPE recommends).
    devnull = os.open(os.devnull, os.O_WRONLY)
    os.dup2(devnull, sys.stdout.fileno())


