"""Streaming latency: a sample session piped into ``python -m nnfb stream`` at the simulator's pace, per method.

    .venv/bin/python benchmarks/bench_stream.py --model MODEL_DIR \\
        [--session sample_data/sessions/novice13_session1.csv] [--rate 15] [--methods nnfb,rr,ri,sv,ilp]

``MODEL_DIR`` needs the network and the forest (``python -m nnfb train --data sample_data/mastoidectomy.csv
--out MODEL_DIR`` makes both); without ``--model`` the script trains one that way first (slow: 60K strokes).

For each method, one ``stream`` process is started and warmed (header and one probe stroke, answered before the
clock starts), then a writer thread sends the session's strokes one line every 1/rate seconds, on a fixed
schedule, while the main thread reads the answers. Two figures per stroke:

* ``latency_ms`` as the command reports it: from reading the line to writing its answer;
* end to end: from our write of the line to our read of its answer (adds the pipes and any queueing — if a
  method needs longer than 1/rate per stroke, lines wait and this figure grows).

A third figure runs the engine in this process at the same pace and reports the CPU time each stroke used
(``time.thread_time``): on a shared machine, wall time minus CPU time is waiting for a core.

Prints a Markdown table (median, p99, max) beside the paper's 1 s real-time limit; writes JSON to results/.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from benchmarks.stream_pipe import finish, read_answers, send_paced, start_stream  # noqa: E402
from nnfb.methods import METHODS, PAPER_METHODS  # noqa: E402

LIMIT_MS = 1000.0  # the paper's real-time limit
TARGET_NNFB_P99_MS = 50.0


def measure(model: Path, session: Path, method: str, rate: float) -> dict:
    lines = session.read_text(encoding="utf-8").splitlines(keepends=True)
    header, strokes = lines[0], [line for line in lines[1:] if line.strip()]
    started = time.perf_counter()
    process = start_stream("--model", str(model), "--method", method)
    # Warm: the header and the first stroke (a probe, not counted); its answer means the model is loaded and warm.
    process.stdin.write((header + strokes[0]).encode())
    probe = json.loads(process.stdout.readline())
    ready_s = time.perf_counter() - started
    thread, sent = send_paced(process, strokes[1:], rate, first_line=3)  # file line: header 1, probe 2, then 3, ...
    answers, errors = read_answers(process)
    latency = [record["latency_ms"] for _, record in answers]
    end_to_end = [(received - sent[record["line"]]) * 1000.0 for received, record in answers]
    stderr = finish(process, thread, f"stream --method {method}")
    return {
        "method": method,
        "strokes": len(latency),
        "errors": errors,
        "ready_s": ready_s,
        "probe_latency_ms": probe.get("latency_ms"),
        "latency_ms": summary(latency),
        "end_to_end_ms": summary(end_to_end),
        "over_limit": int(sum(v > LIMIT_MS for v in end_to_end)),
        "stderr": stderr,
    }


def in_process(model: Path, session: Path, method: str, rate: float) -> dict:
    """The engine in this process at the same pace: wall time per stroke and the CPU time it actually used.

    On a shared machine the gap between the two is time spent waiting for a core, not work.
    """
    from nnfb.bundle import ModelBundle
    from nnfb.stream import FeedbackStream

    lines = session.read_text(encoding="utf-8").splitlines(keepends=True)
    stream = FeedbackStream(ModelBundle.load(model), methods=[method])
    stream.warm_up()
    stream.start(lines[0])
    wall, cpu = [], []
    t0 = time.perf_counter()
    for i, line in enumerate(lines[1:]):
        delay = t0 + i / rate - time.perf_counter()
        if delay > 0:
            time.sleep(delay)
        started, started_cpu = time.perf_counter(), time.thread_time()
        for _ in stream.answer(line, i + 2):
            pass
        wall.append((time.perf_counter() - started) * 1000.0)
        cpu.append((time.thread_time() - started_cpu) * 1000.0)
    return {"wall_ms": summary(wall), "cpu_ms": summary(cpu)}


def summary(values: list[float]) -> dict[str, float]:
    array = np.asarray(values, dtype=float)
    return {
        "median": float(np.median(array)),
        "p99": float(np.percentile(array, 99)),
        "max": float(array.max()),
        "mean": float(array.mean()),
    }


def train_model(out: Path) -> Path:
    data = ROOT / "sample_data" / "mastoidectomy.csv"
    subprocess.run(
        [sys.executable, "-m", "nnfb", "train", "--data", str(data), "--out", str(out)],
        check=True,
        cwd=ROOT,
        env={**os.environ, "PYTHONPATH": str(ROOT)},
    )
    return out


def load_average() -> str:
    try:
        return " / ".join(f"{v:.1f}" for v in os.getloadavg())
    except OSError:
        return "unknown"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--model", type=Path, help="bundle with nn and forest (default: train one first)")
    parser.add_argument("--session", type=Path, default=ROOT / "sample_data" / "sessions" / "novice13_session1.csv")
    parser.add_argument("--rate", type=float, default=15.0, help="strokes per second (the simulator's ~15)")
    parser.add_argument("--methods", default=",".join(PAPER_METHODS), help="comma list of registered methods")
    parser.add_argument("--no-cpu", action="store_true", help="skip the in-process CPU-time figure")
    parser.add_argument("--out", type=Path, default=ROOT / "benchmarks" / "results" / "stream.json")
    args = parser.parse_args()
    methods = [m for m in args.methods.split(",") if m]
    unknown = [m for m in methods if m not in METHODS]
    if unknown:
        raise SystemExit(f"unknown method(s) {unknown}; registered: {sorted(METHODS)}")
    with tempfile.TemporaryDirectory() as scratch:
        model = args.model or train_model(Path(scratch) / "model")
        load_before = load_average()
        results = [measure(model, args.session, method, args.rate) for method in methods]
        if not args.no_cpu:
            for result in results:
                result["in_process"] = in_process(model, args.session, result["method"], args.rate)
        load_after = load_average()
    print(
        f"Session {args.session.name}, {args.rate:g} strokes/s, load average before {load_before}, "
        f"after {load_after} ({os.cpu_count()} cores)\n"
    )
    print(
        "| method | strokes | latency_ms median | p99 | max | end to end median | p99 | max | over 1 s "
        "| CPU per stroke median | p99 |"
    )
    print("|---|---|---|---|---|---|---|---|---|---|---|")
    for r in results:
        lat, e2e = r["latency_ms"], r["end_to_end_ms"]
        cpu = r.get("in_process", {}).get("cpu_ms")
        cpu_text = f"{cpu['median']:.1f} | {cpu['p99']:.1f}" if cpu else "– | –"
        print(
            f"| {r['method']} | {r['strokes']} | {lat['median']:.1f} | {lat['p99']:.1f} | {lat['max']:.1f} | "
            f"{e2e['median']:.1f} | {e2e['p99']:.1f} | {e2e['max']:.1f} | {r['over_limit']} | {cpu_text} |"
        )
    nnfb = next((r for r in results if r["method"] == "nnfb"), None)
    if nnfb is not None:
        p99 = nnfb["latency_ms"]["p99"]
        verdict = "meets" if p99 <= TARGET_NNFB_P99_MS else "misses"
        print(
            f"\nNNFB p99 {p99:.1f} ms {verdict} the {TARGET_NNFB_P99_MS:.0f} ms target; the paper's limit is "
            f"{LIMIT_MS:.0f} ms."
        )
    for r in results:
        print(f"{r['method']}: ready (start-up, model load, warm-up, probe) after {r['ready_s']:.1f} s")
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(
        json.dumps(
            {
                "session": args.session.name,
                "rate": args.rate,
                "model": str(args.model),
                "load_before": load_before,
                "load_after": load_after,
                "machine": platform.platform(),
                "cpus": os.cpu_count(),
                "results": results,
            },
            indent=2,
        ),
        encoding="utf-8",
    )


if __name__ == "__main__":
    main()
