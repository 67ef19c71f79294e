"""``python -m nnfb feedback (--model DIR | --train CSV) --session CSV [--method ...] ...``

A long session is given feedback in chunks of about :data:`CHUNK_STROKES` strokes (one library call each, its
records turned into output text and written out — to the temporary file that is renamed into place at the end —
before the next), with a progress bar on stderr when it is a terminal. The
output is the one a single call would give (the same targets and changes; probabilities may differ in their
last bits, as BLAS rounds a product of another number of rows differently): chunks are cut per method, only where
its targets cannot depend on the cut (at multiples of the method's ``batch_block`` of searched strokes; a method
without one is not cut).
"""

from __future__ import annotations

import argparse
import sys
from typing import TYPE_CHECKING, Any

from nnfb.cli import warn
from nnfb.cli.inputs import read_feedback_inputs
from nnfb.cli.options import OUTPUT_FILE, add_method_options, add_session_source
from nnfb.cli.outputs import output_writer

if TYPE_CHECKING:
    import numpy as np

    from nnfb.bundle import ModelBundle
    from nnfb.data import StrokeTable
    from nnfb.methods import FeedbackMethod

# Rows per library call: a call holds its records at once (some 7 KB a stroke with drivers and alternatives).
CHUNK_STROKES = 20_000


def add_arguments(parser: argparse.ArgumentParser) -> None:
    add_session_source(parser, "the strokes to give feedback on")
    add_method_options(parser)
    parser.add_argument("--format", choices=("json", "csv"), default="json")
    parser.add_argument("--out", type=OUTPUT_FILE, metavar="FILE", help="write here instead of standard output")
    parser.add_argument(
        "--all-strokes", action="store_true", help="search on strokes the model already rates expert too"
    )


def run(args: argparse.Namespace) -> int:
    inputs = read_feedback_inputs(args, outputs={"--out": args.out})
    from nnfb.export import frame_to_csv, to_json
    from nnfb.feedback import generate_feedback
    from nnfb.methods import get_method

    kwargs = inputs.feedback_kwargs()
    names, params = kwargs.pop("methods"), kwargs.pop("method_params")
    only_novice = not args.all_strokes
    warnings: dict[str, None] = {}
    n = len(inputs.session)
    written = 0  # chunks with records written so far
    # The bar closes before the output does (a terminal shows the output after the bar, as it always did).
    with output_writer(args.out) as write, _progress_bar(n * len(names)) as bar:
        for name in names:
            method = get_method(name, **params.get(name, {}))
            for rows in chunk_rows(inputs.bundle, inputs.session, method, only_novice, CHUNK_STROKES):
                run_ = generate_feedback(
                    inputs.bundle,
                    inputs.session,
                    methods=(name,),
                    method_params=params,
                    rows=rows.tolist(),
                    only_novice=only_novice,
                    **kwargs,
                )
                warnings.update(dict.fromkeys(run_.warnings))
                if len(run_):
                    if args.format == "json":
                        # The records inside "[\n" ... "\n]", joined by ",\n": one JSON list.
                        write(("[\n" if not written else ",\n") + to_json(run_.to_records())[2:-2])
                    else:
                        text = frame_to_csv(run_.to_frame())
                        write(text if not written else text.split("\n", 1)[1])  # one header
                    written += 1
                bar.update(len(rows))
        if args.format == "json":
            write("\n]" if written else "[]")
        elif not written:
            write(frame_to_csv(_empty_frame()))
    from nnfb.shift import session_fit_warnings

    for message in (*warnings, *session_fit_warnings(inputs.bundle, inputs.session)):
        if message:
            warn(message)
    return 0


def chunk_rows(
    bundle: ModelBundle, session: StrokeTable, method: FeedbackMethod, only_novice: bool, size: int
) -> list[np.ndarray]:
    """The session's rows in consecutive chunks of at most ``size`` rows where possible, cut only where
    ``method``'s targets cannot depend on the cut: where the strokes it searches before the cut (those its model
    rates novice, with ``only_novice``) are a multiple of its ``batch_block``. A chunk is longer than ``size`` only
    when no such place lies within ``size`` rows (it then ends at the first one after), i.e. by at most the rows
    that one block of searched strokes spans. One chunk for a method without a block or a short session.

    Rows, not searched strokes, are counted: every row gets a record (a stroke already rated expert too, some
    7 KB with its drivers), and a stretch of expert-like strokes once made a chunk of 20,000 searched strokes
    168,000 rows long (1.8 GB of records on a 1M-stroke session)."""
    import numpy as np

    from nnfb.results import NOVICE_THRESHOLD

    n = len(session)
    block = method.batch_block
    if block is None or n <= size:
        return [np.arange(n)]
    if block == 1:
        return [np.arange(start, min(start + size, n)) for start in range(0, n, size)]
    if only_novice:
        model = bundle.model(method.model_kind)
        searched = np.concatenate(
            [
                model.expert_probability(bundle.scale(session.X[start : start + size])) < NOVICE_THRESHOLD
                for start in range(0, n, size)
            ]
        )
    else:
        searched = np.ones(n, dtype=bool)
    before = np.concatenate([[0], np.cumsum(searched)])  # searched strokes before each row (and before the end)
    places = np.union1d(np.flatnonzero(before % block == 0), [n])  # where a cut may go, 0 and n included
    cuts: list[int] = []
    start = 0
    while start + size < n:
        i = int(np.searchsorted(places, start + size, side="right")) - 1  # the last place within size rows
        cut = int(places[i] if places[i] > start else places[i + 1])
        if cut >= n:
            break
        cuts.append(cut)
        start = cut
    return [chunk for chunk in np.split(np.arange(n), cuts) if chunk.size]


class _NoBar:
    def __enter__(self) -> _NoBar:
        return self

    def __exit__(self, *exc: object) -> None:
        return None

    def update(self, n: int) -> None:
        return None


def _progress_bar(total: int) -> Any:
    """A tqdm bar on stderr when it is a terminal (tqdm is not even imported otherwise: pipes, logs and tests)."""
    if not sys.stderr.isatty():
        return _NoBar()
    from tqdm import tqdm

    return tqdm(total=total, desc="feedback", unit="stroke", file=sys.stderr)


def _empty_frame() -> Any:
    from nnfb.results import FeedbackRun

    return FeedbackRun(()).to_frame()
