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
from collections.abc import Sequence
from typing import TYPE_CHECKING, Any

from nnfb.cli.inputs import check_inputs, library_paths, limit_torch_threads, reading_progress, table_inputs
from nnfb.cli.options import INPUT_FILE, LAMBDA, OUTPUT_FILE, TYPICALITY, Whole, add_shared_option
from nnfb.cli.outputs import check_outputs, write_output

if TYPE_CHECKING:
    from tqdm import tqdm

    from nnfb.evaluation import ProtocolResult

TEST_NOVICES = Whole(1, 1000)
MAX_TEST_STROKES = Whole(1, 10_000_000)
SVM_TRAIN_SIZE = Whole(10, 1_000_000)
JOBS = Whole(1, 256, special=((-1, "one per core"),))
CHUNK_STROKES = Whole(1, 10_000_000)


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "--data",
        required=True,
        nargs="+",
        type=INPUT_FILE,
        metavar="DATA.csv",
        help="labelled strokes with a participant column (one or more data sets)",
    )
    add_shared_option(parser, "--schema", "feature schema (default: next to each CSV)")
    parser.add_argument(
        "--test-novices", type=TEST_NOVICES, default=3, metavar="N", help="novices held out, one per fold"
    )
    parser.add_argument(
        "--methods",
        nargs="+",
        default=["all"],
        metavar="METHOD",
        help="methods to compare (names or comma lists; default: all of the paper's)",
    )
    add_shared_option(parser, "--seed", "seed for the choice of novices, models and methods")
    parser.add_argument(
        "--max-test-strokes",
        type=MAX_TEST_STROKES,
        default=None,
        metavar="K",
        help="evaluate a seeded subsample of K strokes per test novice (default: all)",
    )
    parser.add_argument(
        "--svm-train-size",
        type=SVM_TRAIN_SIZE,
        default=None,
        metavar="K",
        help="strokes the SVM evaluation classifier trains on (stratified subsample; default: the protocol's)",
    )
    add_shared_option(parser, "--lambda", f"NNFB's L1 weight λ, {LAMBDA.describe()}")
    add_shared_option(
        parser,
        "--typicality",
        f"NNFB's weight for values typical of experts, {TYPICALITY.describe()}, for nnfb and nnfb-paper on every "
        "fold (0 = none; larger = suggestions nearer the experts' median; default: the model's own, chosen at "
        "training on each fold)",
    )
    add_shared_option(parser, "--max-changes", "most features a feedback changes")
    parser.add_argument("--jobs", type=JOBS, default=1, metavar="J", help="folds run at once (-1: one per core)")
    cluster = parser.add_mutually_exclusive_group()
    cluster.add_argument(
        "--scheduler",
        metavar="tcp://HOST:PORT",
        help="run the folds on this Dask scheduler's workers (see 'dask scheduler', 'dask worker')",
    )
    cluster.add_argument(
        "--cluster",
        metavar="local[:N]",
        help="run the folds on a Dask cluster of N worker processes started for the run",
    )
    parser.add_argument(
        "--chunk-strokes",
        type=CHUNK_STROKES,
        default=None,
        metavar="K",
        help="on a cluster: test strokes per search task (default: the protocol's, 500)",
    )
    parser.add_argument(
        "--out", type=OUTPUT_FILE, metavar="RESULTS.json", help="write every fold's results here as JSON"
    )
    parser.add_argument(
        "--markdown", type=OUTPUT_FILE, metavar="TABLES.md", help="write the tables here instead of standard output"
    )
    parser.add_argument("--no-progress", action="store_true", help="no progress bar on stderr")


def run(args: argparse.Namespace) -> int:
    from nnfb.constraints import FeedbackSettings
    from nnfb.data import load_strokes
    from nnfb.errors import InputError
    from nnfb.evaluation import dask_client, results_to_json, run_protocol, tables_markdown
    from nnfb.evaluation.cluster import parse_cluster, parse_scheduler
    from nnfb.methods import expand_method_names

    methods = expand_method_names(",".join(args.methods))
    settings = FeedbackSettings(max_changes=args.max_changes)
    # An option no method of the run takes would change nothing the run prints: say so, as --rate without --raw.
    if args.lam is not None and "nnfb" not in methods:
        raise InputError("--lambda applies to nnfb; add nnfb to --methods, or leave --lambda out.")
    if getattr(args, "plausibility", None) is not None and not set(TYPICALITY_METHODS) & set(methods):
        raise InputError(
            "--typicality applies to nnfb and nnfb-paper; add one of them to --methods, or leave --typicality out."
        )
    method_params = benchmark_method_params(args, methods)
    on_cluster = args.scheduler is not None or args.cluster is not None
    if on_cluster and args.jobs != 1:
        raise InputError("--jobs is for a run on this machine; on a cluster its workers run the folds (drop --jobs).")
    if args.cluster is not None:
        parse_cluster(args.cluster)  # a typo fails before the files are read
    if args.scheduler is not None:
        parse_scheduler(args.scheduler)
    check_inputs(args)
    check_outputs(
        {"--out": args.out, "--markdown": args.markdown}, inputs=table_inputs(args), databases=library_paths()
    )
    # Every file is read and checked before the first (long) run starts, so a typo fails in a second.
    tables = [
        load_strokes(path, schema=args.schema, require_labels=True, progress=reading_progress(path))
        for path in args.data
    ]
    limit_torch_threads()
    results: list[ProtocolResult] = []
    with dask_client(args.scheduler, args.cluster) if on_cluster else contextlib.nullcontext() as client:
        for table in tables:
            with _progress_bar(table.name, disabled=args.no_progress) as progress:
                results.append(
                    run_protocol(
                        table,
                        methods=methods,
                        settings=settings,
                        method_params=method_params,
                        progress=progress,
                        client=client,
                        **protocol_options(args),
                    )
                )
    if args.out:
        write_output(results_to_json(results), args.out)
    write_output(tables_markdown(results), args.markdown)
    return 0


# The methods --typicality sets β for: those that take it (NNFB's two selections; nnfb-paper records it, though
# its post-selection rates confidence alone).
TYPICALITY_METHODS = ("nnfb", "nnfb-paper")


def benchmark_method_params(args: argparse.Namespace, methods: Sequence[str]) -> dict[str, dict[str, Any]]:
    """The method options the command's options give: ``--lambda`` for ``nnfb``, ``--typicality`` (β, instead of
    each fold model's own) for ``nnfb`` and ``nnfb-paper``; only for the methods that run."""
    params: dict[str, dict[str, Any]] = {}
    if args.lam is not None and "nnfb" in methods:
        params["nnfb"] = {"lam": args.lam}
    beta = getattr(args, "plausibility", None)
    if beta is not None:
        for name in TYPICALITY_METHODS:
            if name in methods:
                params.setdefault(name, {})["plausibility"] = beta
    return params


def protocol_options(args: argparse.Namespace) -> dict[str, Any]:
    """The keywords of :func:`~nnfb.evaluation.run_protocol` that options give: ``--test-novices``,
    ``--max-test-strokes``, ``--seed`` and ``--jobs`` (this command's, and ``benchmarks/run_protocol.py``'s), and
    this command's ``--svm-train-size`` and ``--chunk-strokes`` (the protocol's defaults where not given)."""
    from nnfb.evaluation import DEFAULT_CHUNK_STROKES, FoldOptions

    svm_train_size = getattr(args, "svm_train_size", None)
    chunk_strokes = getattr(args, "chunk_strokes", None)
    return {
        "test_novices": args.test_novices,
        "max_test_strokes": args.max_test_strokes,
        "random_state": args.seed,
        "n_jobs": args.jobs,
        "svm_train_size": FoldOptions.svm_train_size if svm_train_size is None else svm_train_size,
        "chunk_strokes": DEFAULT_CHUNK_STROKES if chunk_strokes is None else chunk_strokes,
    }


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
