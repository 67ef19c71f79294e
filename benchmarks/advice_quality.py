"""The "Advice quality" tables of BENCHMARKS.md, from the protocol's results files.

Usage (after ``python -m nnfb benchmark ... --out RESULTS.json`` for each procedure)::

    .venv/bin/python benchmarks/advice_quality.py benchmarks/results/protocol_mastoidectomy.json \\
        benchmarks/results/protocol_tympanotomy.json [--against ilp] [--method nnfb]

Per procedure, one row per method: mean and worst-column effectiveness over the six evaluation classifiers,
share of suggested values inside the experts' 5th–95th percentile, share exactly on an edge of the range the
method searched, median |change| in experts' IQRs, plausibility (10 nearest training strokes mostly expert) and
the share its own model rates expert — each the mean over the folds. Then the paired per-fold differences of
``--method`` against ``--against`` (mean effectiveness, every classifier column, median change size).
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from nnfb.errors import InputError  # noqa: E402
from nnfb.evaluation import load_results  # noqa: E402

CLASSIFIERS = ("NN", "RF", "LR", "SVM", "NB", "KNN")


def rows(result) -> list[dict]:
    out = []
    for name in result.folds[0].methods and [m.method for m in result.folds[0].methods]:
        folds = [f.method(name) for f in result.folds]
        columns = {c: float(np.mean([s.effectiveness[c] for s in folds])) for c in CLASSIFIERS}
        out.append(
            {
                "method": name,
                "mean": float(np.mean([s.mean_effectiveness for s in folds])),
                "worst": min(columns.values()),
                "worst_column": min(columns, key=columns.get),
                **columns,
                "inside": float(np.nanmean([s.share_inside_experts for s in folds])),
                "edge": float(np.nanmean([s.share_on_edge for s in folds])),
                "size": float(np.nanmean([s.median_change_iqr for s in folds])),
                "plausibility": float(np.mean([s.plausibility for s in folds])),
                "reached": float(np.mean([s.own_share_expert for s in folds])),
                "violations": int(sum(s.violations for s in folds)),
            }
        )
    return out


def paired(result, method: str, against: str) -> dict:
    diffs = {"mean": [], **{c: [] for c in CLASSIFIERS}, "size": []}
    for fold in result.folds:
        a, b = fold.method(method), fold.method(against)
        diffs["mean"].append(a.mean_effectiveness - b.mean_effectiveness)
        for c in CLASSIFIERS:
            diffs[c].append(a.effectiveness[c] - b.effectiveness[c])
        diffs["size"].append(a.median_change_iqr - b.median_change_iqr)
    return {k: (float(np.mean(v)), float(np.min(v)), float(np.max(v))) for k, v in diffs.items()}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("results", nargs="+")
    ap.add_argument("--method", default="nnfb")
    ap.add_argument("--against", default="ilp")
    args = ap.parse_args()
    for path in args.results:
        for result in load_results(path):
            novices = ", ".join(f.novice for f in result.folds)
            print(f"\n**{result.dataset}** — test novices {novices} (seed {result.config.get('random_state')})\n")
            print(
                "| method | mean of 6 | worst column | inside experts' 5–95 % | on an edge | median change (IQR) "
                "| plausibility | own model: expert | violations |"
            )
            print("|---|---|---|---|---|---|---|---|---|")
            for r in rows(result):
                print(
                    f"| {r['method']} | {r['mean']:.2f} | {r['worst']:.2f} ({r['worst_column']}) | {r['inside']:.2f} "
                    f"| {r['edge']:.2f} | {r['size']:.2f} | {r['plausibility']:.2f} | {r['reached']:.2f} "
                    f"| {r['violations']} |"
                )
            d = paired(result, args.method, args.against)
            print(
                f"\nPaired per-fold differences, {args.method} − {args.against} (mean; min … max over "
                f"{len(result.folds)} folds):\n"
            )
            print("| | mean of 6 | " + " | ".join(CLASSIFIERS) + " | median change (IQR) |")
            print("|---|" + "---|" * (len(CLASSIFIERS) + 2))
            cells = [
                f"{m:+.2f} ({lo:+.2f} … {hi:+.2f})"
                for m, lo, hi in [d["mean"], *[d[c] for c in CLASSIFIERS], d["size"]]
            ]
            print(f"| {args.method} − {args.against} | " + " | ".join(cells) + " |")


if __name__ == "__main__":
    try:
        main()
    except InputError as err:  # a missing or unreadable results file: say which, not a traceback
        sys.exit(f"error: {err}")
