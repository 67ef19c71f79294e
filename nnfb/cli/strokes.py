"""``python -m nnfb strokes --log RAW.csv --out STROKES.csv [--rate HZ]``: a raw simulator log to a stroke table.

Reads the raw log (time, x, y, z and optionally force, drill, participant, session and context columns; see
:mod:`nnfb.trajectory.log`), cuts the drill trajectory into strokes and writes one row per stroke with the six
skill metrics, a table every other command reads as is. Bad input exits with status 2 and one line on stderr.
"""

from __future__ import annotations

import argparse
import os
from pathlib import Path

from nnfb.cli import warn
from nnfb.cli.options import INPUT_FILE, OUTPUT_FILE, RATE
from nnfb.cli.outputs import check_outputs
from nnfb.errors import InputError
from nnfb.text import count_text, quote

DESCRIPTION = (
    "Segment the drill trajectory of a raw log into strokes (at pauses, drill on/off and abrupt changes of "
    "direction) and write a stroke table: participant, session, stroke, time and the six metrics."
)


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "--log", required=True, type=INPUT_FILE, metavar="RAW.csv", help="the raw log: time (s), x, y, z (mm), ..."
    )
    parser.add_argument(
        "--out", required=True, type=OUTPUT_FILE, metavar="STROKES.csv", help="the stroke table to write"
    )
    parser.add_argument(
        "--rate",
        type=RATE,
        default=None,
        metavar="HZ",
        help="sampling rate (default: from the log's median sample interval)",
    )


def run(args: argparse.Namespace) -> int:
    from nnfb.trajectory import load_raw_log, log_to_strokes

    out = Path(args.out)
    if _same_file(out, Path(args.log)):
        raise InputError(f"--out {quote(args.out)} is the raw log itself; write the strokes to another file.")
    check_outputs({"--out": args.out}, inputs={"--log": args.log})  # nor onto a library, a folder or into a bundle
    log = load_raw_log(args.log)
    extraction = log_to_strokes(log, sample_rate=args.rate)
    for message in extraction.warnings:
        warn(message)
    _write_atomically(out, extraction.to_csv())
    sessions = len({(s.participant, s.session) for s in extraction.strokes})
    found = len(extraction.strokes)
    print(
        f"Found {count_text(found, 'stroke')} in {count_text(sessions, 'session')} of {log.name} ({len(log):,} samples at "
        f"{extraction.sample_rate:.3g} Hz); wrote {out}"
    )
    return 0


def _same_file(a: Path, b: Path) -> bool:
    try:
        return a.exists() and b.exists() and os.path.samefile(a, b)
    except OSError:
        return False


def _write_atomically(path: Path, text: str) -> None:
    """Write to a temporary file next to ``path`` and rename it into place (:mod:`nnfb.files`)."""
    from nnfb.files import write_text_atomic

    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        write_text_atomic(path, text)
    except OSError as err:
        raise InputError(f"Cannot write {quote(str(path))}: {err.strerror or err}; choose another --out.") from err
