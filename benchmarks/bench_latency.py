"""Time per feedback for the shipped NNFB (and the paper's), one stroke alone and in a batch.

Usage::

    .venv/bin/python benchmarks/bench_latency.py [--data sample_data/mastoidectomy.csv] [--novice N07]

The bundle (network and forest, library defaults) trains on every participant but ``--novice``; that novice's
strokes the network rates novice are the workload. Reported: for one stroke searched alone, the median and 90th
percentile of the whole ``generate_feedback`` call (records, sentences, drivers, alternatives included) and of the
search alone (``method.search``) over ``--single`` strokes; for the batch, strokes per second of the whole call and
of the search alone, wall time and CPU time (the machine is shared; CPU time is what the code costs).

``--records OUT.json`` also writes the records of the batch's first 3,000 strokes by both methods (JSON, timings
left out), so that two checkouts can be compared byte for byte: a change that only makes the records faster must
leave this file as it was.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from nnfb import FeedbackSettings, generate_feedback, load_strokes, train_bundle  # noqa: E402
from nnfb.constraints import FeedbackProblem  # noqa: E402
from nnfb.feedback import method_rng  # noqa: E402
from nnfb.methods import get_method  # noqa: E402


def timed(call, *args, **kwargs) -> tuple[float, float]:
    """Wall and CPU seconds of ``call(*args, **kwargs)``."""
    wall, cpu = time.perf_counter(), time.process_time()
    call(*args, **kwargs)
    return time.perf_counter() - wall, time.process_time() - cpu


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--data", default="sample_data/mastoidectomy.csv")
    ap.add_argument("--novice", default="N07")
    ap.add_argument("--single", type=int, default=200)
    ap.add_argument("--batch", type=int, default=5000)
    ap.add_argument("--records", default=None, help="write the records of 3,000 batch strokes here and stop")
    args = ap.parse_args()
    table = load_strokes(ROOT / args.data, require_labels=True)
    parts = np.asarray(table.column_or_none("participant"), dtype=object)
    bundle = train_bundle(table.subset(np.flatnonzero(parts != args.novice)), kinds=("nn",), random_state=0)
    test = table.subset(np.flatnonzero(parts == args.novice))
    net = bundle.model("nn")
    novice_rows = np.flatnonzero(net.expert_probability(bundle.scale(test.X)) < 0.5)
    if args.records:
        run = generate_feedback(bundle, test, methods=["nnfb", "nnfb-paper"], rows=np.resize(novice_rows, 3000))
        records = [{k: v for k, v in r.to_dict().items() if k != "seconds"} for r in run.results]
        Path(args.records).write_text(json.dumps(records, sort_keys=True), encoding="utf-8")
        print(f"{len(records)} records written to {args.records}")
        return
    print(
        f"{args.data}: {len(novice_rows)} of {len(test)} strokes of {args.novice} rated novice; "
        f"load average {os.getloadavg()[0]:.1f}"
    )
    print(
        "| method | C | one stroke, whole call: median / p90 ms | search alone: median / p90 ms "
        "| batch: strokes/s whole call (CPU) | search alone (CPU) |"
    )
    print("|---|---|---|---|---|---|")
    for name in ("nnfb", "nnfb-paper"):
        for c in (1, 2):
            settings = FeedbackSettings(max_changes=c)
            method = get_method(name)
            constraints = bundle.constraints(settings, advice_range=getattr(method, "advice_range", None))
            generate_feedback(bundle, test, methods=name, settings=settings, rows=novice_rows[:5])  # warm-up
            whole, alone = [], []
            for row in novice_rows[: args.single]:
                whole.append(
                    timed(generate_feedback, bundle, test, methods=name, settings=settings, rows=[int(row)])[0]
                )
                problem = FeedbackProblem(bundle.scale(test.X[row : row + 1]), constraints)
                alone.append(timed(method.search, net, problem, method_rng(0, name))[0])
            rows = np.resize(novice_rows, args.batch)
            wall, cpu = timed(generate_feedback, bundle, test, methods=name, settings=settings, rows=rows)
            problem = FeedbackProblem(bundle.scale(test.X[rows]), constraints)
            s_wall, s_cpu = timed(method.search, net, problem, method_rng(0, name))

            def q(values: list[float], p: float) -> float:
                return 1000 * float(np.quantile(values, p))

            print(
                f"| {name} | {c} | {1000 * statistics.median(whole):.2f} / {q(whole, 0.9):.2f} "
                f"| {1000 * statistics.median(alone):.2f} / {q(alone, 0.9):.2f} "
                f"| {len(rows) / wall:,.0f} ({len(rows) / cpu:,.0f}) | {len(rows) / s_wall:,.0f} "
                f"({len(rows) / s_cpu:,.0f}) |",
                flush=True,
            )
    print(f"load average after: {os.getloadavg()[0]:.1f}")


if __name__ == "__main__":
    main()
