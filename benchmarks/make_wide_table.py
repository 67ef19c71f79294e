"""A labelled table with many metrics, and one novice's session, for measuring how feedback scales with the metric
count (BENCHMARKS.md "Wide tables").

Usage::

    .venv/bin/python benchmarks/make_wide_table.py --out /tmp/wide --metrics 40     # wide.csv, wide_session.csv
    .venv/bin/python -m nnfb train --data /tmp/wide/wide.csv --out /tmp/wide/model --seed 0

4,000 strokes of seven participants (three experts); metric ``i`` is normal with mean 10 + (i mod 5)·expert and
spread 2, its unit cycling through mm, s, N, deg and mm/s (in the column name). The session is novice ``N7``'s
strokes without labels. The same seed gives the same files; ``--metrics 8`` or ``20`` gives the first metrics of
the 40-metric table (the columns are drawn one after another from one generator).
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np
import pandas as pd

PEOPLE = ["Dr. Müller", "dr o'brien", "E-03", "novice_α", "N 05", "n06", "N7"]
EXPERTS = PEOPLE[:3]
UNITS = ["mm", "s", "N", "deg", "mm_s"]


def wide_table(n_metrics: int, strokes: int = 4000, seed: int = 3) -> pd.DataFrame:
    rng = np.random.default_rng(seed)
    who = rng.choice(PEOPLE, size=strokes)
    expert = np.isin(who, EXPERTS).astype(float)
    columns: dict[str, object] = {
        "participant": who,
        "session": [f"{w}-S{rng.integers(1, 3)}" for w in who],
        "stroke": np.arange(1, strokes + 1),
        "label": np.where(expert > 0, "expert", "novice"),
    }
    for i in range(n_metrics):
        columns[f"m{i:02d}_{UNITS[i % len(UNITS)]}"] = rng.normal(10 + (i % 5) * expert, 2).round(3)
    return pd.DataFrame(columns)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--out", type=Path, required=True, help="folder for wide.csv and wide_session.csv")
    parser.add_argument("--metrics", type=int, default=40)
    parser.add_argument("--seed", type=int, default=3)
    args = parser.parse_args()
    args.out.mkdir(parents=True, exist_ok=True)
    table = wide_table(args.metrics, seed=args.seed)
    table.to_csv(args.out / "wide.csv", index=False)
    table[table.participant == "N7"].drop(columns=["label"]).to_csv(args.out / "wide_session.csv", index=False)
    print(f"{len(table):,} strokes, {args.metrics} metrics -> {args.out}/wide.csv, wide_session.csv")


if __name__ == "__main__":
    main()
