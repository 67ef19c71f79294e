"""Raw logs to strokes: segmentation quality, speed, streaming cost and decision delay, and how a model rates them.

    .venv/bin/python benchmarks/bench_trajectory.py f1          # F1 table at 15/30/100 Hz, with and without drill
    .venv/bin/python benchmarks/bench_trajectory.py speed       # batch throughput, stream per-sample cost, delay
    .venv/bin/python benchmarks/bench_trajectory.py metrics     # metrics on true boundaries vs the stroke targets
    .venv/bin/python benchmarks/bench_trajectory.py rating      # a bundle trained on mastoidectomy.csv rates them
    .venv/bin/python benchmarks/bench_trajectory.py tune        # how the segmentation defaults were chosen

Logs come from ``sample_data/generate_raw.py``. **Tuning** uses the cohorts of seeds 11 and 23 only; the **F1**
table, the tests (``tests/nnfb/trajectory``) and the committed sample logs use the cohort of seed 2017 (the
shipped stroke tables) with other session streams, so no figure reported is measured on the logs the defaults
were tuned on. A boundary (a stroke's first or last sample) counts as found when a detected stroke has the same
boundary within one sample; F1 pools the boundaries of all logs of a row. Prints Markdown; ``--out`` writes JSON.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import sys
import time
from dataclasses import asdict
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "sample_data"))

import generate_raw as R  # noqa: E402

from nnfb.trajectory import (  # noqa: E402
    SegmentationParams,
    StreamSegmenter,
    boundary_scores,
    decision_delay,
    segment_log,
    smoothing_samples,
    validate_raw_frame,
)

TUNING_SEEDS = (11, 23)
TEST_SEED = 2017
# One of each kind: experts, and the four novice behaviour types of generate.py (hesitant, aggressive,
# inconsistent, near-expert), in the cohort's proportions roughly (7 experts, 12 novices).
PARTICIPANTS = ("E01", "E04", "E06", "N01", "N02", "N03", "N04", "N05", "N09")
RATES = (15.0, 30.0, 100.0)


def make_log(seed: int, participant: str, rate: float, drill: bool, n: int, stream: int):
    log, truth = R.raw_session(seed, participant, n, R.RawSettings(rate=rate, drill_column=drill), stream=stream)
    return validate_raw_frame(log, name=f"{participant}-{rate:g}Hz"), truth


def f1_row(logs, params: SegmentationParams) -> dict:
    found = detected = true = 0
    short = missed_short = 0
    for raw, truth in logs:
        strokes = segment_log(raw, params)
        scores = boundary_scores(truth[["start_row", "end_row"]].to_numpy(), [(s.start, s.end) for s in strokes])
        found, detected, true = found + scores.found, detected + scores.detected, true + scores.true
        rows = truth["end_row"] - truth["start_row"] + 1
        short += int((rows < 3).sum())
        missed_short += int(((rows < 3) & ~scores.stroke_found).sum())
    precision, recall = found / max(detected, 1), found / max(true, 1)
    return {
        "f1": 2 * precision * recall / max(precision + recall, 1e-12),
        "precision": precision,
        "recall": recall,
        "boundaries": true,
        "short_strokes": short,
        "short_missed": missed_short,
    }


def cmd_f1(args) -> dict:
    params = SegmentationParams()
    out = {}
    print("| rate | drill column | F1 | precision | recall | true boundaries | strokes < 3 samples (missed) |")
    print("|---|---|---|---|---|---|---|")
    for rate in RATES:
        for drill in (True, False):
            logs = [
                make_log(TEST_SEED, p, rate, drill, args.strokes, stream=100 + i) for i, p in enumerate(PARTICIPANTS)
            ]
            row = f1_row(logs, params)
            out[f"{rate:g}Hz_{'drill' if drill else 'nodrill'}"] = row
            print(
                f"| {rate:g} Hz | {'yes' if drill else 'no'} | {row['f1']:.3f} | {row['precision']:.3f} | "
                f"{row['recall']:.3f} | {row['boundaries']} | {row['short_strokes']} ({row['short_missed']}) |"
            )
        by_kind = {}
        for p in PARTICIPANTS:
            logs = [make_log(TEST_SEED, p, rate, True, args.strokes, stream=100 + PARTICIPANTS.index(p))]
            by_kind[p] = round(f1_row(logs, params)["f1"], 3)
        out[f"{rate:g}Hz_by_participant"] = by_kind
        print(f"per participant at {rate:g} Hz (drill column): {by_kind}")
    return out


def cmd_speed(args) -> dict:
    params = SegmentationParams()
    out = {}
    print(
        "| rate | samples | batch samples/s wall (CPU) | × real time (CPU) | stream µs/sample median | p99 | "
        "CPU median | decision delay: bound | measured median | max |"
    )
    print("|---|---|---|---|---|---|---|---|---|---|")
    for rate in RATES:
        raw, _ = make_log(TEST_SEED, "E04", rate, True, args.strokes, stream=200)
        times, cpu_times = [], []
        for _ in range(5):
            started, started_cpu = time.perf_counter(), time.process_time()
            strokes = segment_log(raw, params)
            times.append(time.perf_counter() - started)
            cpu_times.append(time.process_time() - started_cpu)
        per_second = len(raw) / float(np.median(times))
        per_cpu_second = len(raw) / float(np.median(cpu_times))
        seg = StreamSegmenter(params, sample_rate=raw.sample_rate, has_force=True, has_drill=True)
        cost, cpu, delay = [], [], []
        for i in range(len(raw)):
            started, started_cpu = time.perf_counter(), time.thread_time()
            done = seg.push(float(raw.time[i]), raw.position[i], force=float(raw.force[i]), drill=bool(raw.drill[i]))
            cost.append(time.perf_counter() - started)
            cpu.append(time.thread_time() - started_cpu)
            delay += [float(raw.time[i]) - s.end_time for s in done]
        seg.close()
        bound = decision_delay(params, raw.sample_rate)
        row = {
            "samples": len(raw),
            "strokes": len(strokes),
            "batch_samples_per_s": per_second,
            "batch_samples_per_cpu_s": per_cpu_second,
            "stream_us_median": float(np.median(cost) * 1e6),
            "stream_us_p99": float(np.percentile(cost, 99) * 1e6),
            "stream_cpu_us_median": float(np.median(cpu) * 1e6),
            "delay_bound_s": bound,
            "delay_median_s": float(np.median(delay)),
            "delay_max_s": float(np.max(delay)),
        }
        out[f"{rate:g}Hz"] = row
        print(
            f"| {rate:g} Hz | {len(raw)} | {per_second:,.0f} ({per_cpu_second:,.0f}) | {per_second / rate:,.0f} "
            f"({per_cpu_second / rate:,.0f}) | {row['stream_us_median']:.0f} | {row['stream_us_p99']:.0f} | "
            f"{row['stream_cpu_us_median']:.0f} | {bound:.2f} s | {row['delay_median_s']:.2f} s | "
            f"{row['delay_max_s']:.2f} s |"
        )
    return out


def cmd_metrics(args) -> dict:
    """Metrics computed on the true boundaries against the targets the generator drew the strokes from."""
    from nnfb.trajectory.metrics import stroke_metrics

    params = SegmentationParams()
    out = {}
    print("| rate | " + " | ".join(R.FEATURES) + " |")
    print("|---|" + "---|" * len(R.FEATURES))
    for rate in RATES:
        ratios = {f: [] for f in R.FEATURES}
        for i, p in enumerate(PARTICIPANTS):
            raw, truth = make_log(TEST_SEED, p, rate, False, args.strokes, stream=300 + i)
            m = smoothing_samples(params, raw.sample_rate)
            for row in truth.itertuples():
                if row.end_row - row.start_row < 2:
                    continue
                got = stroke_metrics(
                    raw.time,
                    raw.position,
                    raw.force,
                    row.start_row,
                    row.end_row,
                    smoothing=m,
                    noise=params.sensor_noise,
                )
                for f in R.FEATURES:
                    ratios[f].append(got[f] / getattr(row, f))
        cells = []
        for f in R.FEATURES:
            q = np.percentile(ratios[f], [10, 50, 90])
            cells.append(f"{q[1]:.2f} ({q[0]:.2f}-{q[2]:.2f})")
            out.setdefault(f"{rate:g}Hz", {})[f] = [float(v) for v in q]
        print(f"| {rate:g} Hz | " + " | ".join(cells) + " |")
    return out


def cmd_rating(args) -> dict:
    """Train a bundle on the sample table; rate raw-log strokes of experts and of novices.

    Also, on the strokes found within a sample of a true one: the AUC with the metrics as the generator drew them,
    and with only the acceleration taken from the generator (which metric costs the contrast).
    """
    from nnfb import load_strokes, train_bundle

    table = load_strokes(ROOT / "sample_data" / "mastoidectomy.csv", require_labels=True)
    rng = np.random.default_rng(0)
    rows = rng.choice(len(table), size=min(args.train_rows, len(table)), replace=False)
    bundle = train_bundle(table.subset(np.sort(rows)), kinds=("nn",), random_state=0)
    names = list(bundle.feature_names)
    params = SegmentationParams()
    out = {}
    print("| rate | group | strokes | P(expert): median (IQR) | rated expert | drawn metrics: median | rated expert |")
    print("|---|---|---|---|---|---|---|")
    for rate in RATES:
        scores, pairs = {}, {"derived": [], "drawn": [], "expert": []}
        for group, people in (
            ("experts", [p for p in PARTICIPANTS if p[0] == "E"]),
            ("novices", [p for p in PARTICIPANTS if p[0] == "N"]),
        ):
            derived, drawn = [], []
            for i, p in enumerate(people):
                raw, truth = make_log(TEST_SEED, p, rate, True, args.strokes, stream=400 + i)
                strokes = segment_log(raw, params)
                derived.append(bundle.expert_probability(np.array([[s.metrics[f] for f in names] for s in strokes])))
                drawn.append(bundle.expert_probability(truth[names].to_numpy(float)))
                for row in truth.itertuples():
                    match = next(
                        (s for s in strokes if abs(s.start - row.start_row) <= 1 and abs(s.end - row.end_row) <= 1),
                        None,
                    )
                    if match is not None:
                        pairs["derived"].append([match.metrics[f] for f in names])
                        pairs["drawn"].append([getattr(row, f) for f in names])
                        pairs["expert"].append(group == "experts")
            d, t = np.concatenate(derived), np.concatenate(drawn)
            scores[group] = d
            q = np.percentile(d, [25, 50, 75])
            row = {
                "strokes": len(d),
                "median": float(q[1]),
                "iqr": [float(q[0]), float(q[2])],
                "share_expert": float((d >= 0.5).mean()),
                "drawn_median": float(np.median(t)),
                "drawn_share_expert": float((t >= 0.5).mean()),
            }
            out[f"{rate:g}Hz_{group}"] = row
            print(
                f"| {rate:g} Hz | {group} | {len(d)} | {q[1]:.2f} ({q[0]:.2f}-{q[2]:.2f}) | "
                f"{row['share_expert']:.0%} | {row['drawn_median']:.2f} | {row['drawn_share_expert']:.0%} |"
            )
        derived, drawn = np.array(pairs["derived"]), np.array(pairs["drawn"])
        expert = np.array(pairs["expert"])
        mixed = derived.copy()
        j = names.index("acceleration")
        mixed[:, j] = drawn[:, j]
        aucs = {}
        for label, X in (
            ("raw-log strokes", None),
            ("matched, derived", derived),
            ("matched, drawn", drawn),
            ("matched, derived but drawn acceleration", mixed),
        ):
            if X is None:
                aucs[label] = _auc(scores["experts"], scores["novices"])
            else:
                p = bundle.expert_probability(X)
                aucs[label] = _auc(p[expert], p[~expert])
        out[f"{rate:g}Hz_auc"] = aucs
        print(
            f"| {rate:g} Hz | expert-vs-novice AUC | | "
            + "; ".join(f"{k} {v:.3f}" for k, v in aucs.items())
            + " | | | |"
        )
    return out


def _auc(pos: np.ndarray, neg: np.ndarray) -> float:
    order = np.argsort(np.concatenate([pos, neg]), kind="stable")
    ranks = np.empty(len(order))
    ranks[order] = np.arange(1, len(order) + 1)
    return float((ranks[: len(pos)].sum() - len(pos) * (len(pos) + 1) / 2) / (len(pos) * len(neg)))


def cmd_tune(args) -> dict:
    """Coordinate search over the parameters on the tuning seeds' logs (30 and 100 Hz, drill column)."""
    logs = {
        rate: [
            make_log(seed, p, rate, True, args.strokes, stream=1)
            for seed in TUNING_SEEDS
            for p in ("E02", "E05", "N01", "N02", "N03", "N04")
        ]
        for rate in (30.0, 100.0)
    }
    grid = {
        "rest_speed": [1.5, 2.0, 2.5, 3.0],
        "rest_window": [0.1, 0.13, 0.16],
        "rest_spread": [0.1, 0.12, 0.15, 0.2],
        "turn_angle": [55.0, 60.0, 65.0, 70.0, 75.0, 80.0],
        "velocity_window": [0.05, 0.07, 0.09],
        "fit_window": [0.05, 0.07, 0.1],
        "search": [0.03, 0.05, 0.07],
    }
    best = SegmentationParams()

    def score(params: SegmentationParams) -> tuple[float, dict]:
        rows = {rate: f1_row(logs[rate], params)["f1"] for rate in logs}
        return float(np.mean(list(rows.values()))), rows

    current, rows = score(best)
    print(f"start {asdict(best)}: {current:.4f} {rows}")
    history = []
    for sweep in range(args.sweeps):
        changed = False
        for name, values in grid.items():
            results = []
            for value in values:
                params = best.replace(**{name: value})
                s, r = score(params)
                results.append((s, value, r))
                history.append({"param": name, "value": value, "score": s, "rows": {f"{k:g}": v for k, v in r.items()}})
            s, value, r = max(
                results, key=lambda x: (x[0], -abs(values.index(x[1]) - values.index(getattr(best, name))))
            )
            print(f"sweep {sweep + 1} {name}: " + ", ".join(f"{v}:{x:.4f}" for x, v, _ in results), flush=True)
            if s > current + 1e-9 and value != getattr(best, name):
                best, current, changed = best.replace(**{name: value}), s, True
        if not changed:
            break
    print(f"best {asdict(best)}: {current:.4f}")
    return {"best": asdict(best), "score": current, "history": history}


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("command", choices=["f1", "speed", "metrics", "rating", "tune"])
    ap.add_argument("--strokes", type=int, default=120, help="strokes per generated session")
    ap.add_argument("--train-rows", type=int, default=20000, help="rows of mastoidectomy.csv to train on (rating)")
    ap.add_argument("--sweeps", type=int, default=2, help="coordinate-search sweeps (tune)")
    ap.add_argument("--out", type=Path, help="write the figures as JSON")
    args = ap.parse_args(argv)
    load = os.getloadavg()
    print(f"load average {load[0]:.2f} {load[1]:.2f} {load[2]:.2f}; {platform.processor() or platform.machine()}")
    result = {
        "cmd_f1": cmd_f1,
        "cmd_speed": cmd_speed,
        "cmd_metrics": cmd_metrics,
        "cmd_rating": cmd_rating,
        "cmd_tune": cmd_tune,
    }[f"cmd_{args.command}"](args)
    if args.out:
        args.out.parent.mkdir(parents=True, exist_ok=True)
        tmp = args.out.with_name(args.out.name + ".tmp")
        tmp.write_text(json.dumps({"command": args.command, "load": load, **result}, indent=2) + "\n")
        tmp.replace(args.out)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
