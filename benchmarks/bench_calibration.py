"""Is the confidence an educator sees calibrated? Expected calibration error on participants the model never saw.

For each procedure and each of ``--splits`` seeded splits, one expert and two novices are held out entirely; the
bundle trains on everyone else exactly as ``python -m nnfb train`` does (its own validation split — other held-out
participants — fits the temperature); the held-out participants' strokes are then rated. Reported per procedure
(mean over splits): accuracy, expected calibration error (ECE, 10 equal-width bins of the expert probability),
Brier score and log-loss, without the temperature (T = 1) and with it, and the temperature itself.

Usage::

    .venv/bin/python benchmarks/bench_calibration.py [--splits 3] [--rows 20000]
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from nnfb import load_strokes, train_bundle  # noqa: E402
from nnfb.data import EXPERT  # noqa: E402
from nnfb.model_cache import training_subset  # noqa: E402


def ece(p: np.ndarray, y: np.ndarray, bins: int = 10) -> float:
    """Expected calibration error: the stroke-weighted mean |observed expert share − mean confidence| per bin."""
    edges = np.linspace(0.0, 1.0, bins + 1)
    which = np.clip(np.digitize(p, edges[1:-1]), 0, bins - 1)
    total = 0.0
    for b in range(bins):
        inside = which == b
        if inside.any():
            total += inside.sum() * abs(y[inside].mean() - p[inside].mean())
    return float(total / len(p))


def scores(p: np.ndarray, y: np.ndarray) -> dict[str, float]:
    q = np.clip(p, 1e-7, 1 - 1e-7)
    return {
        "accuracy": float(np.mean((p >= 0.5) == (y == 1))),
        "ece": ece(p, y),
        "brier": float(np.mean((p - y) ** 2)),
        "log_loss": float(-np.mean(y * np.log(q) + (1 - y) * np.log(1 - q))),
    }


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--data", nargs="+", default=["sample_data/mastoidectomy.csv", "sample_data/tympanotomy.csv"])
    ap.add_argument("--splits", type=int, default=3)
    ap.add_argument("--rows", type=int, default=20000, help="train on a seeded subset of this many strokes (0: all)")
    args = ap.parse_args()
    print("| procedure | split: held out | T | accuracy | ECE, T = 1 → T | Brier, T = 1 → T | log-loss, T = 1 → T |")
    print("|---|---|---|---|---|---|---|")
    for path in args.data:
        table = load_strokes(ROOT / path, require_labels=True)
        parts = np.asarray(table.column_or_none("participant"), dtype=object)
        experts = sorted({p for p, y in zip(parts, table.labels, strict=True) if y == EXPERT})
        novices = sorted(set(parts) - set(experts))
        rng = np.random.default_rng(2026)
        summary = []
        for split in range(args.splits):
            held = [rng.choice(experts), *rng.choice(novices, size=2, replace=False)]
            test = np.isin(parts, held)
            train = table.subset(np.flatnonzero(~test), name=f"{table.name} without {held}")
            if args.rows:
                train = training_subset(train, args.rows, split)
            started = time.perf_counter()
            bundle = train_bundle(train, kinds=("nn",), random_state=split)
            net = bundle.model("nn")
            X = bundle.scale(table.X[test])
            y = np.asarray(table.labels)[test]
            margin = net.decision_margin(X)
            raw = scores(0.5 * (1 + np.tanh(0.5 * margin)), y)
            cal = scores(net.expert_probability(X), y)
            summary.append((raw, cal, net.temperature))
            print(
                f"| {Path(path).stem} | {split}: {', '.join(held)} | {net.temperature:.2f} | {cal['accuracy']:.3f} "
                f"| {raw['ece']:.3f} → {cal['ece']:.3f} | {raw['brier']:.3f} → {cal['brier']:.3f} "
                f"| {raw['log_loss']:.3f} → {cal['log_loss']:.3f} |  ({time.perf_counter() - started:.0f} s)",
                flush=True,
            )
        mean = {
            k: (np.mean([r[k] for r, _, _ in summary]), np.mean([c[k] for _, c, _ in summary]))
            for k in ("ece", "brier", "log_loss", "accuracy")
        }
        print(
            f"| **{Path(path).stem}, mean** | | {np.mean([t for _, _, t in summary]):.2f} | {mean['accuracy'][1]:.3f} "
            f"| {mean['ece'][0]:.3f} → {mean['ece'][1]:.3f} | {mean['brier'][0]:.3f} → {mean['brier'][1]:.3f} "
            f"| {mean['log_loss'][0]:.3f} → {mean['log_loss'][1]:.3f} |"
        )


if __name__ == "__main__":
    main()
