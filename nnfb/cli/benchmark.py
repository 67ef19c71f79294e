"""``python -m nnfb benchmark --data DATA.csv [DATA2.csv ...] [--test-novices N] [--methods ...] [--seed S]``

Runs the paper's protocol (:func:`nnfb.evaluation.run_protocol`) on each data set in turn, shows a progress bar
on stderr, writes every result as JSON (``--out``) and prints Tables 1 and 2 as Markdown (or writes them to
``--markdown``). Several ``--data`` files make one column (Table 2) or one block of rows (Table 1) each, like the
paper's D1 and D2. ``--scheduler tcp://HOST:PORT`` runs the folds on a Dask cluster's workers, ``--cluster
local[:N]`` on N worker processes started for the run (:mod:`nnfb.evaluation.cluster`); the tables are the same.
"""

from __future__ import annotations

import argparse
import contextlib
import sys
from typing import TYPE_CHECKING, Any

from nnfb.cli.common import write_output
from nnfb.data import load_strokes
from nnfb.errors import InputError
from nnfb.evaluation import (
    DEFAULT_CHUNK_STROKES,
    FoldOptions,
    ProtocolResult,
    dask_client,
    results_to_json,
    run_protocol,
    tables_markdown,
)
from nnfb.evaluation.cluster import parse_cluster
from nnfb.methods import expand_method_names

if TYPE_CHECKING:
    from tqdm import tqdm


def add_parser(subparsers: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    parser = subparsers.add_parser(
        "benchmark", help="re-run the paper's evaluation protocol (leave-one-novice-out, Tables 1-2)"
    )
    parser.add_argument(
        "--data",
        required=True,
        nargs="+",
        metavar="DATA.csv",
        help="labelled strokes with a participant column (one or more data sets)",
    )
    parser.add_argument("--schema", metavar="SCHEMA.json", help="feature schema (default: next to each CSV)")
    parser.add_argument("--test-novices", type=int, default=3, metavar="N", help="novices held out, one per fold")
    parser.add_argument(
        "--methods",
        nargs="+",
        default=["all"],
        metavar="METHOD",
        help="methods to compare (names or comma lists; default: all of the paper's)",
    )
    parser.add_argument("--seed", type=int, default=0, help="seed for the choice of novices, models and methods")
    parser.add_argument(
        "--max-test-strokes",
        type=int,
        default=None,
        metavar="K",
        help="evaluate a seeded subsample of K strokes per test novice (default: all)",
    )
    parser.add_argument(
        "--svm-train-size",
        type=int,
        default=FoldOptions.svm_train_size,
        metavar="K",
        help="strokes the SVM evaluation classifier trains on (stratified subsample)",
    )
    parser.add_argument("--lambda", dest="lam", type=float, default=None, help="NNFB's L1 weight λ")
    parser.add_argument("--max-changes", type=int, default=1, metavar="C", help="most features a feedback changes")
    parser.add_argument("--jobs", type=int, default=1, metavar="J", help="folds run at once (-1: one per core)")
    cluster = parser.add_mutually_exclusive_group()
    cluster.add_argument("--scheduler", metavar="tcp://HOST:PORT",
                         help="run the folds on this Dask scheduler's workers (see 'dask scheduler', 'dask worker')")
    cluster.add_argument("--cluster", metavar="local[:N]",
                         help="run the folds on a Dask cluster of N worker processes started for the run")
    parser.add_argument("--chunk-strokes", type=int, default=DEFAULT_CHUNK_STROKES, metavar="K",
                        help=f"on a cluster: test strokes per search task (default {DEFAULT_CHUNK_STROKES})")
    parser.add_argument("--out", metavar="RESULTS.json", help="write every fold's results here as JSON")
    parser.add_argument("--markdown", metavar="TABLES.md", help="write the tables here instead of standard output")
    parser.add_argument("--no-progress", action="store_true", help="no progress bar on stderr")
    parser.set_defaults(run=run)


def run(args: argparse.Namespace) -> int:
    from nnfb.constraints import FeedbackSettings

    methods = expand_method_names(",".join(args.methods))
    if args.test_novices < 1:
        raise InputError(f"--test-novices must be at least 1, got {args.test_novices}.")
    if args.jobs == 0:
        raise InputError("--jobs must not be 0; use 1 for one fold at a time or -1 for one per core.")
    settings = FeedbackSettings(max_changes=args.max_changes)
    method_params = {"nnfb": {"lam": args.lam}} if args.lam is not None and "nnfb" in methods else {}
    on_cluster = args.scheduler is not None or args.cluster is not None
    if on_cluster and args.jobs != 1:
        raise InputError("--jobs is for a run on this machine; on a cluster its workers run the folds (drop --jobs).")
    if args.chunk_strokes < 1:
        raise InputError(f"--chunk-strokes must be at least 1, got {args.chunk_strokes}.")
    if args.cluster is not None:
        parse_cluster(args.cluster)  # a typo fails before the files are read
    # Every file is read and checked before the first (long) run starts, so a typo fails in a second.
    tables = [load_strokes(path, schema=args.schema, require_labels=True) for path in args.data]
    results: list[ProtocolResult] = []
    with dask_client(args.scheduler, args.cluster) if on_cluster else contextlib.nullcontext() as client:
        for table in tables:
            with _progress_bar(table.name, disabled=args.no_progress) as progress:
                results.append(
                    run_protocol(
                        table,
                        test_novices=args.test_novices,
                        methods=methods,
                        settings=settings,
                        method_params=method_params,
                        max_test_strokes=args.max_test_strokes,
                        svm_train_size=args.svm_train_size,
                        random_state=args.seed,
                        n_jobs=args.jobs,
                        progress=progress,
                        client=client,
                        chunk_strokes=args.chunk_strokes,
                    )
                )
    if args.out:
        write_output(results_to_json(results), args.out)
    write_output(tables_markdown(results), args.markdown)
    return 0


class _progress_bar:
    """A tqdm bar on stderr driven by the protocol's ``progress(done, total, message)`` callback."""

    def __init__(self, name: str, disabled: bool) -> None:
        self.name = name
        self.disabled = disabled
        self.bar: tqdm[Any] | None = None

    def __enter__(self) -> _progress_bar:
        return self

    def __call__(self, done: int, total: int, message: str) -> None:
        if self.disabled:
            return
        bar = self.bar
        if bar is None:
            from tqdm import tqdm

            # disable=None: no bar when stderr is not a terminal (logs and CI stay clean).
            bar = self.bar = tqdm(total=total, desc=self.name, unit="step", file=sys.stderr, disable=None, leave=True)
        bar.set_postfix_str(message, refresh=False)
        bar.update(done - bar.n)

    def __exit__(self, *exc: object) -> None:
        if self.bar is not None:
            self.bar.close()
