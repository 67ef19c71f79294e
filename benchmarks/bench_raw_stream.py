"""Raw-sample streaming latency: generated raw logs piped into ``python -m nnfb stream --raw`` at the simulator's pace.

    .venv/bin/python benchmarks/bench_raw_stream.py --model MODEL_DIR [--rate 100] [--strokes 60]
        [--participants N03,E01]

For each participant a raw session is generated (``sample_data/generate_raw.py``, seed 2017, stream 500+i), one
``stream --raw`` process is started and warmed (the header and the first sample, then one second of samples that
decide nothing: the tip at rest), and a writer thread sends the samples one line every 1/rate seconds on a fixed
schedule while the main thread reads the answers. Per stroke:

* ``latency_ms`` as the command reports it: from reading the sample that decided the stroke's end to writing its
  feedback line (the figure the 50 ms target is about);
* end to end: from our write of that sample to our read of the feedback line (adds the pipes and queueing);
* the decision delay: log time of the deciding sample minus the stroke's last sample (how long after the stroke
  its end is known), against the segmentation's bound ``decision_delay``.

Prints Markdown; writes JSON to benchmarks/results/raw_stream.json.
"""

from __future__ import annotations

import argparse
import io
import json
import os
import platform
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "sample_data"))

import generate_raw as R  # noqa: E402

from benchmarks.stream_pipe import finish, read_answers, send_paced, start_stream  # noqa: E402
from nnfb.trajectory import SegmentationParams, decision_delay  # noqa: E402

TARGET_P99_MS = 50.0


def make_log(participant: str, rate: float, strokes: int, stream: int) -> str:
    log, _ = R.raw_session(2017, participant, strokes, R.RawSettings(rate=rate), stream=stream)
    log = log.round({"time": 4, "x": 3, "y": 3, "z": 3, "force": 3})
    buffer = io.StringIO()
    log.to_csv(buffer, index=False, lineterminator="\n")
    return buffer.getvalue()


def measure(model: Path, text: str, rate: float, method: str) -> dict:
    lines = text.splitlines(keepends=True)
    header, samples = lines[0], lines[1:]
    times = [float(line.split(",")[2]) for line in samples]  # participant, session, time, ...
    process = start_stream("--model", str(model), "--raw", "--rate", f"{rate:g}", "--method", method, "--all-strokes")
    process.stdin.write(header.encode())
    # File line: header 1, samples 2, 3, ...; the schedule starts in 8 s, to let the process load and warm up first.
    thread, sent = send_paced(process, samples, rate, first_line=2, start_in=8.0)
    answers, errors = read_answers(process)
    strokes = len(answers)
    latency, end_to_end, delays = [], [], []
    for received, record in answers:
        decided = record["line"]
        if decided - 2 == len(samples) - 1:
            continue  # the last stroke, ended by the end of input: no sample decided it
        latency.append(record["latency_ms"])
        end_to_end.append((received - sent[decided]) * 1000.0)
        delays.append(times[decided - 2] - record["end_time"])
    stderr = finish(process, thread, "stream --raw")
    return {
        "strokes": strokes,
        "errors": errors,
        "samples": len(samples),
        "latency_ms": summary(latency),
        "end_to_end_ms": summary(end_to_end),
        "decision_delay_s": summary(delays),
        "stderr": stderr,
    }


def in_process(model: Path, text: str, rate: float, method: str) -> dict:
    """The engine in this process: wall and CPU time (``time.thread_time``) from taking a sample line to having the
    feedback of the stroke it ended, for the samples that end one; and the cost of the samples that end none.

    On a shared machine wall minus CPU is time spent waiting for a core, not work."""
    from nnfb.bundle import ModelBundle
    from nnfb.trajectory.live import RawFeedbackStream

    lines = text.splitlines(keepends=True)
    stream = RawFeedbackStream(ModelBundle.load(model), sample_rate=rate, methods=[method], only_novice=False)
    stream.warm_up()
    stream.start(lines[0])
    wall, cpu, quiet = [], [], []
    for i, line in enumerate(lines[1:]):
        started, started_cpu = time.perf_counter(), time.thread_time()
        answers = list(stream.answer(line, i + 2))
        spent_cpu = (time.thread_time() - started_cpu) * 1000.0
        if answers:
            wall.append((time.perf_counter() - started) * 1000.0)
            cpu.append(spent_cpu)
        else:
            quiet.append(spent_cpu)
    return {"wall_ms": summary(wall), "cpu_ms": summary(cpu), "cpu_ms_other_samples": summary(quiet)}


def summary(values: list[float]) -> dict[str, float]:
    array = np.asarray(values, dtype=float)
    return {
        "n": int(array.size),
        "median": float(np.median(array)),
        "p99": float(np.percentile(array, 99)),
        "max": float(array.max()),
    }


def load_average() -> str:
    return " / ".join(f"{v:.1f}" for v in os.getloadavg())


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--model", type=Path, required=True, help="a bundle (python -m nnfb train ... --out DIR)")
    parser.add_argument("--rate", type=float, default=100.0, help="samples per second (default 100)")
    parser.add_argument("--strokes", type=int, default=60, help="strokes per generated session")
    parser.add_argument("--participants", default="N03,E01", help="comma list of cohort participants")
    parser.add_argument("--method", default="nnfb")
    parser.add_argument("--out", type=Path, default=ROOT / "benchmarks" / "results" / "raw_stream.json")
    args = parser.parse_args()
    bound = decision_delay(SegmentationParams(), args.rate)
    before = load_average()
    results = {}
    for i, participant in enumerate(p for p in args.participants.split(",") if p):
        text = make_log(participant, args.rate, args.strokes, 500 + i)
        results[participant] = measure(args.model, text, args.rate, args.method)
        results[participant]["in_process"] = in_process(args.model, text, args.rate, args.method)
    after = load_average()
    print(
        f"{args.rate:g} Hz raw samples, method {args.method}, load average before {before}, after {after} "
        f"({os.cpu_count()} cores); decision delay bound {bound:.2f} s\n"
    )
    print(
        "| participant | samples | strokes | latency_ms median | p99 | max | end to end median | p99 | max | "
        "decision delay median | p99 | max |"
    )
    print("|---|---|---|---|---|---|---|---|---|---|---|---|")
    for participant, r in results.items():
        lat, e2e, d = r["latency_ms"], r["end_to_end_ms"], r["decision_delay_s"]
        print(
            f"| {participant} | {r['samples']} | {r['strokes']} | {lat['median']:.1f} | {lat['p99']:.1f} | "
            f"{lat['max']:.1f} | {e2e['median']:.1f} | {e2e['p99']:.1f} | {e2e['max']:.1f} | "
            f"{d['median']:.2f} s | {d['p99']:.2f} s | {d['max']:.2f} s |"
        )
    print(
        "\nIn process (CPU time per sample that ends a stroke, i.e. segmentation + metrics + feedback; and per "
        "other sample):\n"
    )
    print("| participant | wall median | p99 | CPU median | p99 | max | other samples: CPU median | p99 |")
    print("|---|---|---|---|---|---|---|---|")
    for participant, r in results.items():
        w, c, q = (r["in_process"][k] for k in ("wall_ms", "cpu_ms", "cpu_ms_other_samples"))
        print(
            f"| {participant} | {w['median']:.1f} ms | {w['p99']:.1f} ms | {c['median']:.1f} ms | {c['p99']:.1f} ms | "
            f"{c['max']:.1f} ms | {q['median'] * 1000:.0f} µs | {q['p99'] * 1000:.0f} µs |"
        )
    pooled = np.concatenate([[r["latency_ms"]["p99"]] for r in results.values()])
    verdict = "meets" if pooled.max() <= TARGET_P99_MS else "misses"
    print(f"\nWorst per-session p99 latency {pooled.max():.1f} ms: {verdict} the {TARGET_P99_MS:.0f} ms target.")
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(
        json.dumps(
            {
                "rate": args.rate,
                "method": args.method,
                "load_before": before,
                "load_after": after,
                "machine": platform.platform(),
                "cpus": os.cpu_count(),
                "decision_delay_bound_s": bound,
                "results": results,
            },
            indent=2,
        ),
        encoding="utf-8",
    )


if __name__ == "__main__":
    main()
