"""How NNFB's advice defaults were chosen: on tuning folds only, never on the protocol's test novices.

The protocol (``python -m nnfb benchmark --test-novices 5 --seed 0``) holds out N03, N04, N06, N07 and N10 of each
sample procedure. The defaults are chosen on three *other* novices (N02, N05, N11 by default): each is held out in
turn, the bundle and a panel of six classifiers train on everyone else (the protocol's own fold code), and the
candidates below are scored on the held-out novice's strokes — the same effectiveness, edge share and change
size the protocol reports. The rule, applied to the mean over both procedures' tuning folds:

1. network weight decay: the value with the highest mean effectiveness;
2. plausibility weight β: the smallest value whose share of suggestions on an edge of the advice range is at most
   5 % on every tuning fold, among those within 0.01 of the best mean effectiveness;
3. λ: the largest value whose mean effectiveness is within 0.005 of λ = 0 (a smaller change when it costs
   nothing), else 0.

Usage::

    .venv/bin/python benchmarks/tune_advice.py --out benchmarks/results/tune_advice.json       # ~40 min, 2 cores

It prints one table row per (candidate, fold) and the values the rule chooses.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from nnfb import FeedbackSettings, load_strokes  # noqa: E402
from nnfb.evaluation.steps import FoldOptions, evaluate_fold  # noqa: E402
from nnfb.methods.nnfb import NNFB  # noqa: E402

WEIGHT_DECAYS = (1e-5, 1e-4, 1e-3, 3e-3)
BETAS = (0.1, 0.2, 0.3)
LAMBDAS = (0.0, 0.01, 0.03, 0.1)


def variant(beta: float, lam: float) -> NNFB:
    """NNFB with (β, λ) under a name of its own, so that one fold scores every variant side by side."""
    name = f"nnfb-b{beta:g}-l{lam:g}"
    cls = type(name.replace("-", "_").replace(".", "p"), (NNFB,), {}, name=name, short_name=name, label=name)
    return cls(plausibility=beta, lam=lam)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--data", nargs="+", default=["sample_data/mastoidectomy.csv", "sample_data/tympanotomy.csv"])
    ap.add_argument("--novices", default="N02,N05,N11", help="tuning novices (never the protocol's test novices)")
    ap.add_argument("--weight-decays", default=",".join(f"{w:g}" for w in WEIGHT_DECAYS))
    ap.add_argument("--betas", default=",".join(f"{b:g}" for b in BETAS))
    ap.add_argument("--lambdas", default=",".join(f"{v:g}" for v in LAMBDAS))
    ap.add_argument("--out", default=None)
    args = ap.parse_args()
    weight_decays = tuple(float(v) for v in args.weight_decays.split(","))
    betas = tuple(float(v) for v in args.betas.split(","))
    lambdas = tuple(float(v) for v in args.lambdas.split(","))
    rows = []
    started = time.perf_counter()
    for path in args.data:
        table = load_strokes(ROOT / path, require_labels=True)
        for wd in weight_decays:
            methods = [variant(b, lam) for b in betas for lam in (lambdas if wd == weight_decays[0] else (0.0,))]
            options = FoldOptions(
                settings=FeedbackSettings(max_changes=1), model_params={"nn": {"weight_decay": wd}}, latency_strokes=0
            )
            for novice in args.novices.split(","):
                fold = evaluate_fold(table, novice, methods, options)
                for scores in fold.methods:
                    row = {
                        "data": Path(path).stem,
                        "novice": novice,
                        "weight_decay": wd,
                        "beta": scores.params["plausibility"],
                        "lam": scores.params["lam"],
                        "mean": scores.mean_effectiveness,
                        **scores.effectiveness,
                        "edge": scores.share_on_edge,
                        "size": scores.median_change_iqr,
                    }
                    rows.append(row)
                    print(json.dumps(row), flush=True)
    choice = choose(rows, weight_decays, betas, lambdas)
    print("chosen:", json.dumps(choice), f"({time.perf_counter() - started:.0f} s)")
    if args.out:
        Path(args.out).write_text(json.dumps({"rows": rows, "chosen": choice}, indent=1), encoding="utf-8")


def choose(rows: list[dict], weight_decays=WEIGHT_DECAYS, betas=BETAS, lambdas=LAMBDAS) -> dict:
    def mean(select) -> float:
        return float(np.mean([r["mean"] for r in rows if select(r)]))

    wd = max(weight_decays, key=lambda w: mean(lambda r: r["weight_decay"] == w and r["lam"] == 0))
    at = [r for r in rows if r["weight_decay"] == wd]
    best = max(mean(lambda r, b=b: r["beta"] == b and r["lam"] == 0) for b in betas)
    beta = next(
        (
            b
            for b in betas
            if mean(lambda r, b=b: r["beta"] == b and r["lam"] == 0) >= best - 0.01
            and max(r["edge"] for r in at if r["beta"] == b and r["lam"] == 0) <= 0.05
        ),
        betas[-1],
    )
    base = mean(lambda r: r["weight_decay"] == wd and r["beta"] == beta and r["lam"] == 0)
    lam = max(
        (
            lam
            for lam in lambdas
            if mean(lambda r, lam=lam: r["weight_decay"] == wd and r["beta"] == beta and r["lam"] == lam)
            >= base - 0.005
        ),
        default=0.0,
    )
    return {"weight_decay": wd, "plausibility": beta, "lam": lam}


if __name__ == "__main__":
    main()
