"""A labelled table unlike the sample data, to try the library on: other metric names and units, and a simulator
setting (``magnification``) that experts never set to 6, so that with it frozen about half the novice strokes of a
session cannot be made expert-like by any single change.

Seven experts and seven novices, two sessions of 250 strokes each, plus one unlabelled novice session (``N99``,
120 strokes). Metrics: ``path_length_mm``, ``mean_velocity_mm_s`` (= path / duration), ``jerk_mm_s3``,
``duration_s``, ``tremor_index`` (0–1), ``grip_force_N``, ``magnification`` (6, 10 or 16). Used in BENCHMARKS.md
("Advice quality": λ on strokes no single change fixes)::

    .venv/bin/python benchmarks/make_other_table.py --out /tmp/other          # train.csv, session.csv
    .venv/bin/python -m nnfb train --data /tmp/other/train.csv --out /tmp/other/model
    .venv/bin/python -m nnfb feedback --model /tmp/other/model --session /tmp/other/session.csv \\
        --freeze magnification --lambda 3
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np
import pandas as pd


def stroke(rng: np.random.Generator, expert: bool, participant: str, session: str, number: int, time: float) -> dict:
    skill = 1.0 if expert else 0.0
    path = rng.lognormal(np.log(8 + 4 * skill), 0.4)
    duration = rng.lognormal(np.log(0.5 - 0.15 * skill), 0.3)
    return {
        "participant": participant,
        "session": session,
        "stroke": number,
        "time": round(time, 3),
        "label": "expert" if expert else "novice",
        "path_length_mm": round(path, 2),
        "mean_velocity_mm_s": round(path / duration, 2),
        "jerk_mm_s3": round(rng.lognormal(np.log(2500 - 1200 * skill), 0.5), 1),
        "duration_s": round(duration, 3),
        "tremor_index": round(float(np.clip(rng.normal(0.4 - 0.2 * skill, 0.12), 0, 1)), 3),
        "grip_force_N": round(rng.normal(1.2 - 0.4 * skill, 0.3), 3),
        "magnification": int(rng.choice([10, 16]) if expert else rng.choice([6, 10, 16])),
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--out", type=Path, required=True, help="folder for train.csv and session.csv")
    parser.add_argument("--seed", type=int, default=7)
    args = parser.parse_args()
    rng = np.random.default_rng(args.seed)
    rows = []
    for k in range(14):
        expert = k < 7
        participant = ("E" if expert else "N") + f"{k:02d}"
        for s in range(2):
            time = 0.0
            for i in range(250):
                time += rng.uniform(0.5, 2)
                rows.append(stroke(rng, expert, participant, f"{participant}-S{s + 1}", i + 1, time))
    args.out.mkdir(parents=True, exist_ok=True)
    pd.DataFrame(rows).to_csv(args.out / "train.csv", index=False)
    session = [stroke(rng, False, "N99", "N99-S1", i + 1, float(i + 1)) for i in range(120)]
    pd.DataFrame(session).drop(columns="label").to_csv(args.out / "session.csv", index=False)
    print(f"wrote {args.out / 'train.csv'} ({len(rows)} strokes) and {args.out / 'session.csv'} (120 strokes)")


if __name__ == "__main__":
    main()
