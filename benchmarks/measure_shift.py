"""How well the procedure check (nnfb.shift) tells one sample procedure's sessions from the other's.

For each procedure A and each of its participants p: fit the check (with its own held-out calibration) on A
without p, then score p's sessions (a warning there is a false alarm) and every session of the other procedure
(a warning there is a hit). Prints the false-alarm and hit rates, both directions, also for sessions cut to their
first N strokes::

    .venv/bin/python benchmarks/measure_shift.py [--first N]
"""

from __future__ import annotations

import argparse
import time

import numpy as np
import pandas as pd

from nnfb.shift import fit_stroke_distribution

FEATURES = ["stroke_length", "drill_speed", "acceleration", "duration", "straightness", "drill_force"]


def sessions(frame: pd.DataFrame, first: int | None) -> list[np.ndarray]:
    return [g[FEATURES].to_numpy()[:first] for _, g in frame.groupby("session", sort=False)]


def measure(a: pd.DataFrame, b: pd.DataFrame, first: int | None) -> tuple[int, int, int, int]:
    alarms = hits = n_same = n_other = 0
    other = sessions(b, first)
    for person in sorted(a["participant"].unique()):
        train = a[a["participant"] != person]
        model = fit_stroke_distribution(train[FEATURES].to_numpy(), train["participant"], train["session"])
        assert model is not None
        same = sessions(a[a["participant"] == person], first)
        alarms += sum(model.flags(x) for x in same)
        hits += sum(model.flags(x) for x in other)
        n_same, n_other = n_same + len(same), n_other + len(other)
    return alarms, n_same, hits, n_other


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--first", type=int, default=None, help="cut every session to its first N strokes")
    args = parser.parse_args()
    data = {name: pd.read_csv(f"sample_data/{name}.csv") for name in ("mastoidectomy", "tympanotomy")}
    for a, b in (("mastoidectomy", "tympanotomy"), ("tympanotomy", "mastoidectomy")):
        started = time.perf_counter()
        alarms, n_same, hits, n_other = measure(data[a], data[b], args.first)
        print(
            f"model of {a} (each participant held out in turn): false alarms {alarms}/{n_same} = "
            f"{alarms / n_same:.1%} of held-out {a} sessions; hits {hits}/{n_other} = {hits / n_other:.1%} of "
            f"{b} sessions ({time.perf_counter() - started:.0f} s)"
        )


if __name__ == "__main__":
    main()
