"""``python -m nnfb train --data TRAIN.csv --out MODEL_DIR``

The destination is checked before the table is read or anything is trained (a new folder, or an nnfb bundle to
replace); the bundle is written to a temporary folder next to it and renamed into place.
"""

from __future__ import annotations

import argparse
import sys
from typing import Any

from nnfb.cli import warn
from nnfb.cli.inputs import check_inputs, limit_torch_threads, reading_progress, table_inputs
from nnfb.cli.options import INPUT_FILE, OUTPUT_DIR, SEED_MAX, TRAIN_ROWS, TYPICALITY, Whole, add_shared_option
from nnfb.cli.outputs import check_bundle_destination, save_bundle, shown_path, terminal_text, write_stdout
from nnfb.limits import MAX_HIDDEN_SIZE
from nnfb.plausibility import EDGE_LIMIT, chosen_by_user, within_edge_limit

HIDDEN_SIZE = Whole(1, MAX_HIDDEN_SIZE)


DESCRIPTION = __doc__.split("\n\n")[1]


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "--data", required=True, type=INPUT_FILE, metavar="TRAIN.csv", help="labelled strokes (label column)"
    )
    parser.add_argument(
        "--out",
        required=True,
        type=OUTPUT_DIR,
        metavar="MODEL_DIR",
        help="a new folder for the bundle, or an nnfb bundle to replace",
    )
    add_shared_option(parser, "--schema", "feature schema (default: next to the CSV)")
    add_shared_option(parser, "--seed", f"random seed, 0 to {SEED_MAX} (same seed, same model)")
    parser.add_argument(
        "--train-rows",
        type=TRAIN_ROWS,
        default=None,
        metavar="N",
        help="train on a seeded random N of the strokes (the dashboard's subset, as report --train-rows; same --seed)",
    )
    parser.add_argument(
        "--hidden-size",
        type=HIDDEN_SIZE,
        default=None,
        metavar="H",
        help=f"hidden units of the network, 1 to {MAX_HIDDEN_SIZE}",
    )
    add_shared_option(
        parser,
        "--typicality",
        f"fix NNFB's weight for values typical of experts at B, {TYPICALITY.describe()} (0 = none), instead of "
        "choosing it on the training strokes (default: chosen; see BENCHMARKS.md 'β per training table')",
    )


def run(args: argparse.Namespace) -> int:
    check_inputs(args)
    check_bundle_destination(args.out, inputs=table_inputs(args))
    from nnfb.bundle import MODEL_KINDS, majority_words, train_bundle
    from nnfb.data import load_strokes

    table = load_strokes(args.data, schema=args.schema, require_labels=True, progress=reading_progress(args.data))
    if args.train_rows is not None:
        from nnfb.model_cache import training_subset

        table = training_subset(table, args.train_rows, args.seed)
    params = {"nn": {"hidden_size": args.hidden_size}} if args.hidden_size else {}
    limit_torch_threads()
    with _TrainingBars() as bars:
        bundle = train_bundle(
            table,
            kinds=tuple(MODEL_KINDS),
            params=params,
            random_state=args.seed,
            progress=bars.update,
            plausibility=args.plausibility,
        )
    for message in bundle.warnings:
        warn(message)
    save_bundle(bundle, args.out)
    t = bundle.training
    write_stdout(
        f"Trained model {bundle.model_id} ({', '.join(bundle.models)}) on {t['n_strokes']:,} strokes "
        f"({t['n_expert']:,} expert, {t['n_novice']:,} novice) in {t['seconds']:.1f} s; saved to {shown_path(args.out)}\n"
    )
    validation = t.get("validation") or {}
    if validation.get("accuracy") is not None:
        # Participants the network never saw: the accuracy an educator can expect on a new trainee.
        held = [terminal_text(str(p), keep_lines=False) for p in validation.get("participants", [])]
        # Too few participants of a class to hold whole ones out: the split was of strokes, which says less.
        whose = (
            f"of participants not trained on ({', '.join(held)})"
            if held
            else "held out at random (a class has fewer than 3 participants, too few to hold one out whole; expect "
            "lower accuracy on a new trainee)"
        )
        write_stdout(
            f"Held-out accuracy {validation['accuracy']:.2f} on {validation['n_strokes']:,} strokes {whose}; "
            f"confidence calibrated (temperature {validation.get('temperature', 1.0):.2f})."
            # One class with most of the held-out strokes: the accuracy to compare with (as the dashboard says).
            f"{terminal_text(majority_words(table, validation.get('participants') or ()))}\n"
        )
    write_stdout(typicality_line(bundle.advice))
    return 0


def typicality_line(advice: dict[str, Any]) -> str:
    """NNFB's weight of typical expert values in the bundle (nnfb.plausibility): set by the user (``--typicality``),
    or chosen on the training strokes, and why."""
    if "plausibility" not in advice:
        return ""
    if chosen_by_user(advice):
        return (
            f"Advice weight of typical expert values β = {advice['plausibility']:g}: set with --typicality "
            "(not chosen on the training strokes)\n"
        )
    beta, trials = advice["plausibility"], advice["plausibility_trials"]
    shares = ", ".join(f"{b:g}: {share:.0%}" for b, share in trials["on_edge"])
    why = (
        "the smallest that keeps suggestions off the edge of the experts' range"
        if within_edge_limit(advice)
        else f"no β tried brings the share on the edge of the experts' range down to {EDGE_LIMIT:.0%}; this one has "
        "the fewest there"
    )
    return (
        f"Advice weight of typical expert values β = {beta:g}: chosen at training, {why} (share on an edge of "
        f"{trials['strokes']} training novice strokes, by β: {shares})\n"
    )


class _TrainingBars:
    """One tqdm bar per model kind on stderr, when it is a terminal (pipes, logs and tests get none; tqdm is not
    even imported then): the network's epochs (early stopping may end it before its maximum), the forest's trees."""

    LABELS = {"nn": ("training the network", "epoch"), "forest": ("training the random forest", "tree")}

    def __init__(self) -> None:
        self.shown = sys.stderr.isatty()
        self.bars: dict[str, Any] = {}

    def __enter__(self) -> _TrainingBars:
        return self

    def __exit__(self, *exc: object) -> None:
        for bar in self.bars.values():
            bar.close()

    def update(self, kind: str, done: int, total: int) -> None:
        if not self.shown:
            return
        from tqdm import tqdm

        bar = self.bars.get(kind)
        if bar is None:
            desc, unit = self.LABELS.get(kind, (f"training {kind}", "step"))
            bar = self.bars[kind] = tqdm(total=total, desc=desc, unit=unit, file=sys.stderr, leave=True)
        bar.update(max(0, done - bar.n))
