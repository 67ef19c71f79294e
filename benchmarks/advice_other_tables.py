"""NNFB's advice on tables unlike the sample: the β each bundle chooses for itself against the sample's fixed 0.1.

The sample's tuning folds chose β = 0.1 (BENCHMARKS.md "Advice quality"); on other tables that β put most
suggestions exactly on an edge of the experts' range. Since then each bundle chooses its own β on its training
table (:mod:`nnfb.plausibility`). This script measures both on tables the defaults were never chosen on — the
test suite's unseen tables (``tests/nnfb/unseen_tables.py``: other metrics, units, counts, 3 or 8 metrics, few
participants, 10 % experts, negative values, a metric every expert sets alike) and
``benchmarks/make_other_table.py`` — with the protocol's own fold code: each novice held out in turn (at most
``--novices`` of them, in order), the bundle and the six evaluation classifiers trained on everyone else, C = 1,
every stroke of the held-out novice. Rows: default NNFB (the bundle's β), NNFB with β fixed at 0.1 (the sample's), 0.3 and 1, ILP.

Usage::

    .venv/bin/python benchmarks/advice_other_tables.py --out benchmarks/results/advice_other_tables.json

It prints one line per (table, fold, method) and then the table for BENCHMARKS.md.
"""

from __future__ import annotations

import argparse
import json
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from benchmarks.make_other_table import main as make_other_table  # noqa: E402
from nnfb import FeedbackSettings, load_strokes  # noqa: E402
from nnfb.evaluation import novice_participants  # noqa: E402
from nnfb.evaluation.steps import FoldOptions, evaluate_fold  # noqa: E402
from nnfb.methods.ilp import ILP  # noqa: E402
from nnfb.methods.nnfb import NNFB  # noqa: E402
from tests.nnfb import unseen_tables  # noqa: E402


def fixed(beta: float) -> NNFB:
    """The default NNFB with β fixed (0.1: what the sample's tuning folds chose, before the per-table rule)."""
    name = f"nnfb-beta{beta:g}"
    cls = type(name.replace("-", "_").replace(".", "p"), (NNFB,), {}, name=name, short_name=name, label=name)
    return cls(plausibility=beta)


FIXED_BETAS = (0.1, 0.3, 1.0)


def tables(folder: Path) -> dict[str, Path]:
    out = {}
    for name, build in unseen_tables.ALL.items():
        out[name] = unseen_tables.write(build(), folder)[0]
    other = folder / "other"
    sys.argv, saved = ["make_other_table.py", "--out", str(other)], sys.argv
    try:
        make_other_table()
    finally:
        sys.argv = saved
    out["other"] = other / "train.csv"
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--novices", type=int, default=5, help="at most this many held-out novices per table")
    ap.add_argument("--only", default="", help="comma list of table names (default: all)")
    ap.add_argument("--out", default=None)
    args = ap.parse_args()
    rows = []
    started = time.perf_counter()
    options = FoldOptions(settings=FeedbackSettings(max_changes=1), latency_strokes=0)
    with tempfile.TemporaryDirectory() as tmp:
        for name, path in tables(Path(tmp)).items():
            if args.only and name not in args.only.split(","):
                continue
            table = load_strokes(path, require_labels=True)
            for novice in novice_participants(table)[: args.novices]:
                fold = evaluate_fold(table, novice, [NNFB(), *(fixed(b) for b in FIXED_BETAS), ILP()], options)
                for scores in fold.methods:
                    row = {
                        "table": name,
                        "novice": novice,
                        "method": scores.method,
                        "beta": scores.params.get("plausibility"),
                        "mean": scores.mean_effectiveness,
                        **scores.effectiveness,
                        "inside": scores.share_inside_experts,
                        "edge": scores.share_on_edge,
                        "size": scores.median_change_iqr,
                        "reached": scores.own_share_expert,
                    }
                    rows.append(row)
                    print(json.dumps(row), flush=True)
    print(f"({time.perf_counter() - started:.0f} s)")
    print(markdown(rows))
    if args.out:
        Path(args.out).write_text(json.dumps({"rows": rows}, indent=1), encoding="utf-8")


def markdown(rows: list[dict]) -> str:
    classifiers = ("NN", "RF", "LR", "SVM", "NB", "KNN")
    lines = [
        "| table | folds | method | β (per fold) | mean of 6 | worst column | on an edge | median change (IQR) | "
        "reached expert | − ILP (mean of 6) |",
        "|---|---|---|---|---|---|---|---|---|---|",
    ]
    for name in dict.fromkeys(r["table"] for r in rows):
        at = [r for r in rows if r["table"] == name]
        ilp = {r["novice"]: r["mean"] for r in at if r["method"] == "ilp"}
        for method in dict.fromkeys(r["method"] for r in at):
            mine = [r for r in at if r["method"] == method]
            worst = min(classifiers, key=lambda c: np.mean([r[c] for r in mine]))
            betas = "/".join(f"{r['beta']:g}" for r in mine) if mine[0]["beta"] is not None else "–"
            diff = np.mean([r["mean"] - ilp[r["novice"]] for r in mine])
            lines.append(
                f"| {name} | {len(mine)} | {method} | {betas} | {np.mean([r['mean'] for r in mine]):.2f} | "
                f"{np.mean([r[worst] for r in mine]):.2f} ({worst}) | {np.nanmean([r['edge'] for r in mine]):.2f} | "
                f"{np.nanmean([r['size'] for r in mine]):.2f} | {np.mean([r['reached'] for r in mine]):.2f} | "
                + ("" if method == "ilp" else f"{diff:+.3f}")
                + " |"
            )
    return "\n".join(lines)


if __name__ == "__main__":
    main()
