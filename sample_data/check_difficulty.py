#!/usr/bin/env python
"""Measure how hard the synthetic data set is, with the paper's leave-one-novice-out protocol.

For each procedure and every novice: train scikit-learn's ``MLPClassifier(hidden_layer_sizes=(120,),
max_iter=200, random_state=0)`` on all other participants' strokes (min-max scaled, scaler fit on the
training part only, training set subsampled to at most 20,000 rows), and report the share of the held-out
novice's strokes predicted *novice* (recall).  The same is done for every expert (leave-one-expert-out:
share of the held-out expert's strokes predicted *expert*).

Usage::

    python sample_data/check_difficulty.py [--data-dir sample_data] [--procedures mastoidectomy,tympanotomy]
                                           [--max-train 20000] [--jobs 2] [--quick]

``--quick`` (for tuning the generator) uses 5,000 training rows and max_iter=100.
"""

from __future__ import annotations

import argparse
import warnings
from pathlib import Path

import numpy as np
import pandas as pd
from joblib import Parallel, delayed
from sklearn.exceptions import ConvergenceWarning
from sklearn.neural_network import MLPClassifier
from sklearn.preprocessing import MinMaxScaler

FEATURES = ["stroke_length", "drill_speed", "acceleration", "duration", "straightness", "drill_force"]


def hold_out(df: pd.DataFrame, pid: str, max_train: int, max_iter: int) -> tuple[str, str, int, float]:
    """Train on everyone but ``pid``; return the share of ``pid``'s strokes predicted as their own class."""
    warnings.filterwarnings("ignore", category=ConvergenceWarning)
    test = df[df["participant"] == pid]
    train = df[df["participant"] != pid]
    if len(train) > max_train:
        # Fixed seed: the same subsample whatever the order of evaluation.
        train = train.sample(n=max_train, random_state=0)
    scaler = MinMaxScaler().fit(train[FEATURES].to_numpy())
    y = (train["label"].str.lower() == "expert").astype(int).to_numpy()
    clf = MLPClassifier(hidden_layer_sizes=(120,), max_iter=max_iter, random_state=0)
    clf.fit(scaler.transform(train[FEATURES].to_numpy()), y)
    pred = clf.predict(scaler.transform(test[FEATURES].to_numpy()))
    label = test["label"].iloc[0]
    own = 1 if label == "expert" else 0
    return pid, label, len(test), float(np.mean(pred == own))


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--data-dir", type=Path, default=Path(__file__).resolve().parent)
    ap.add_argument("--procedures", default="mastoidectomy,tympanotomy")
    ap.add_argument("--max-train", type=int, default=20_000)
    ap.add_argument("--max-iter", type=int, default=200)
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--quick", action="store_true", help="5,000 training rows, max_iter=100 (for tuning)")
    args = ap.parse_args(argv)
    if args.quick:
        args.max_train, args.max_iter = 5_000, 100

    for proc in args.procedures.split(","):
        df = pd.read_csv(args.data_dir / f"{proc}.csv")
        pids = sorted(df["participant"].unique())
        results = Parallel(n_jobs=args.jobs)(delayed(hold_out)(df, pid, args.max_train, args.max_iter) for pid in pids)
        print(f"\n== {proc}: {len(df)} strokes; MLP(120), train <= {args.max_train} rows, max_iter={args.max_iter}")
        for group, what in (
            ("novice", "recall (held-out novice's strokes predicted novice)"),
            ("expert", "accuracy (held-out expert's strokes predicted expert)"),
        ):
            rows = [r for r in results if r[1] == group]
            print(f"  leave-one-{group}-out {what}:")
            for pid, _, n, score in rows:
                print(f"    {pid}  n={n:5d}  {score:6.1%}")
            scores = np.array([r[3] for r in rows])
            print(
                f"    mean {scores.mean():.1%}  std {scores.std():.1%}  min {scores.min():.1%}  max {scores.max():.1%}"
            )


if __name__ == "__main__":
    main()
