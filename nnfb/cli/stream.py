"""``python -m nnfb stream (--model DIR | --train CSV) [--method ...] [constraints]``: live feedback for a simulator.

Reads strokes as CSV lines on standard input (the header line first; lines may end in LF, CRLF or CR, as in a
file) and writes one JSON line per (stroke, method) on standard output as soon as it is computed, flushed: the
record of ``feedback --format json`` plus ``latency_ms`` (from reading the line to writing its answer). A
malformed line gets ``{"error": ..., "line": N}`` and the stream goes on. A bad header exits with status 2 and one
line on stderr; the end of input exits 0, and so does a reader that hangs up (a closed pipe), quietly. A standard
output that is closed before the start is one line and exit status 2.

With ``--raw --rate HZ`` the lines are raw samples instead (the raw log's header first: time, x, y, z and optionally
force, drill, participant, session); the samples are cut into strokes as they arrive and each stroke is answered
when a sample decides that it has ended, with ``start_time``, ``end_time`` and ``samples`` added to the record and
``latency_ms`` counted from reading that sample (:mod:`nnfb.trajectory.live`).
"""

from __future__ import annotations

import argparse
import json
import sys
from collections.abc import Iterator
from typing import BinaryIO, TextIO

from nnfb.cli import warn
from nnfb.cli.inputs import check_inputs, get_bundle, load_bundle, model_kinds_for, nnfb_params, parse_settings
from nnfb.cli.options import RATE, add_constraint_options, add_model_source
from nnfb.cli.outputs import is_closed, silence_stdout, terminal_text
from nnfb.errors import InputError

# The stream's longest line (nnfb.stream.MAX_LINE_LENGTH; repeated here so that '--help' does not import it).
_READ_SIZE = 64 * 1024


DESCRIPTION = (
    "Read strokes as CSV lines on standard input (header first) and answer each with one JSON line of feedback per "
    "method, as soon as it is computed. Malformed lines get an error line."
)


def add_arguments(parser: argparse.ArgumentParser) -> None:
    add_model_source(parser)
    parser.add_argument("--method", default="nnfb", help="nnfb, rr, ri, sv, ilp, exhaustive, a comma list, or all")
    add_constraint_options(parser)
    parser.add_argument(
        "--all-strokes", action="store_true", help="search on strokes the model already rates expert too"
    )
    raw = parser.add_argument_group("raw samples instead of strokes")
    raw.add_argument(
        "--raw",
        action="store_true",
        help="read raw samples (time, x, y, z, [force], [drill], ...) and answer each stroke as it ends",
    )
    raw.add_argument(
        "--rate",
        type=RATE,
        default=None,
        metavar="HZ",
        help="with --raw: the simulator's sampling rate (required; it sets the segmentation windows)",
    )


def run(args: argparse.Namespace) -> int:
    from nnfb.export import plain_floats
    from nnfb.methods import expand_method_names
    from nnfb.stream import FeedbackStream

    if args.raw and args.rate is None:
        raise InputError("--rate is missing: with --raw give the simulator's sampling rate in Hz, e.g. --rate 30.")
    if args.rate is not None and not args.raw:
        raise InputError("--rate applies to raw samples only; add --raw, or leave --rate out for stroke lines.")
    methods = expand_method_names(args.method)
    settings = parse_settings(args)
    out, source = _stdout(), _stdin()
    bundle = load_bundle(args) if args.model else None
    check_inputs(args)
    bundle = bundle or get_bundle(args, model_kinds_for(methods))
    said = set(bundle.warnings)  # a warning is said once: the header's "ignored columns" may repeat the model's
    for message in bundle.warnings:
        warn(message)
    options = {
        "methods": methods,
        "settings": settings,
        "method_params": nnfb_params(args),
        "random_state": args.seed,
        "only_novice": not args.all_strokes,
    }
    if args.raw:
        from nnfb.trajectory.live import RawFeedbackStream

        stream: FeedbackStream | RawFeedbackStream = RawFeedbackStream(bundle, sample_rate=args.rate, **options)
    else:
        stream = FeedbackStream(bundle, **options)
    stream.warm_up()  # before the first stroke arrives, so it is not the slow one
    escape = out.isatty()
    try:
        for answer in stream.run(read_lines(source)):
            for message in answer.warnings:
                if message not in said:
                    warn(message)
                if answer.is_notice:
                    said.add(message)
            if answer.is_notice:
                continue
            # Latency runs to this moment, just before the write (serialising adds some microseconds).
            record = answer.to_dict(stream.latency_ms(answer) if answer.record is not None else None)
            text = json.dumps(plain_floats(record), allow_nan=False, ensure_ascii=False) + "\n"
            out.write((terminal_text(text) if escape else text).encode("utf-8"))
            out.flush()
    except BrokenPipeError:
        silence_stdout()  # the reader hung up (e.g. '| head'): stop quietly
    except OSError as err:
        silence_stdout()
        raise InputError(f"Cannot write to standard output: {err.strerror or err}; the stream stopped.") from err
    return 0


def _stdout() -> BinaryIO:
    # Bytes, UTF-8 whatever the locale: units such as "°" must not fail to encode.
    return _open_stream(
        sys.stdout,
        "Standard output is closed; the stream writes its answers there. Run it with standard output open (a pipe, "
        "a file or a terminal).",
    )


def _stdin() -> BinaryIO:
    # Said before the model is loaded.
    return _open_stream(
        sys.stdin,
        "Standard input is closed; the stream reads its strokes there. Send the header line, then one CSV line per "
        "stroke, on standard input (a pipe or '< SESSION.csv').",
    )


def _open_stream(stream: TextIO | None, closed: str) -> BinaryIO:
    """``stream``'s bytes; ``closed`` says why not when it is closed (:func:`nnfb.cli.outputs.is_closed`)."""
    if stream is None or is_closed(stream):  # (None named too, for the type checker)
        raise InputError(closed)
    return stream.buffer


def read_lines(source: BinaryIO) -> Iterator[bytes]:
    """Lines of ``source`` as they arrive, ending in LF, CRLF or a lone CR (each yielded with one b"\\n").

    A line is yielded as soon as its end arrives (a lone CR too: the LF that may follow is dropped when it comes),
    so a simulator that ends its lines with CR is answered at once. A line over the stream's limit is cut after the
    limit (the stream reports it as too long) and the rest of it is skipped.
    """
    from nnfb.stream import MAX_LINE_LENGTH

    read = getattr(source, "read1", source.read)
    pending = b""
    skip_lf = False  # the previous line ended with CR: an LF right after it belongs to that line end
    cutting = False  # inside a line that was too long: drop bytes up to its end
    while block := read(_READ_SIZE):
        if skip_lf and block.startswith(b"\n"):
            block = block[1:]
        skip_lf = False
        data, pending = pending + block, b""
        n = len(data)
        start, cr, lf = 0, -1, -1
        while start < n:
            # The next CR and LF at or after start (n: none left), each searched once per block and line end.
            if cr < start:
                cr = data.find(b"\r", start) % (n + 1)
            if lf < start:
                lf = data.find(b"\n", start) % (n + 1)
            end = min(cr, lf)
            if end == n:  # no line end in the rest of the data
                rest = data[start:]
                if cutting:
                    pass
                elif len(rest) > MAX_LINE_LENGTH:
                    yield rest[: MAX_LINE_LENGTH + 1]
                    cutting = True
                else:
                    pending = rest
                break
            if not cutting:
                yield data[start:end] + b"\n"
            cutting = False
            if end == cr:
                if end + 1 == n:
                    skip_lf = True
                elif end + 1 == lf:
                    end += 1
            start = end + 1
    if pending and not cutting:
        yield pending
