"""Start-up: three commands timed whole-process with ``/usr/bin/time -v``, before and after, in one run.

    git worktree add --detach /tmp/before ce40138      # main before imports on demand (e380cb3^1)
    .venv/bin/python benchmarks/bench_startup.py --before /tmp/before --repeat 7

Measured, for this checkout ("after") and the ``--before`` checkout (run with this virtualenv's Python, from the
checkout's own folder so that ``python -m nnfb`` imports its code), alternating before/after on every repeat so
that a change of the machine's load hits both alike:

* ``python -m nnfb --help``;
* ``python -m nnfb feedback --model M --session S.csv --method nnfb --out F.json`` on a 600-stroke session, with a
  model each version trained itself (``train --data TABLE --seed 0``, not timed);
* ``python -m nnfb stream --model M --method nnfb``: the time from starting the process until it has answered the
  first stroke line (header and one stroke are waiting on its standard input from the start), and the same minus
  the answer's own ``latency_ms`` — when the stream was ready for its first line.

Each figure is the median (and range) of ``--repeat`` runs: wall time and peak resident memory from
``/usr/bin/time -v`` (the stream's ready time from this script's clock). The load average is printed with them
(the machine is shared). Prints Markdown; ``--out`` writes every run as JSON.
"""

from __future__ import annotations

import argparse
import json
import os
import re
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parents[1]
PYTHON = sys.executable
TIME = "/usr/bin/time"
SESSION_STROKES = 600
TARGETS = {"help": "≤ 0.3 s", "feedback": "≤ 1.0 s wall, ≤ 150 MB", "stream": "≤ 0.5 s"}


def parse_time_v(report: str) -> dict[str, float]:
    """Wall seconds and peak resident MB from ``/usr/bin/time -v``'s report."""
    clock = re.search(r"Elapsed \(wall clock\) time \(h:mm:ss or m:ss\): (\S+)", report)
    peak = re.search(r"Maximum resident set size \(kbytes\): (\d+)", report)
    if clock is None or peak is None:
        raise RuntimeError(f"not a /usr/bin/time -v report:\n{report[-1500:]}")
    seconds = 0.0
    for part in clock.group(1).split(":"):
        seconds = seconds * 60 + float(part)
    cpu = sum(float(m) for m in re.findall(r"(?:User|System) time \(seconds\): ([\d.]+)", report))
    return {"wall": seconds, "peak_mb": int(peak.group(1)) / 1024, "cpu": cpu}


def timed(cmd: list[str], cwd: Path, report: Path) -> dict[str, float]:
    """Run ``cmd`` under ``/usr/bin/time -v`` to the end; its measurements."""
    load = os.getloadavg()[0]
    result = subprocess.run(
        [TIME, "-v", "-o", str(report), *cmd], cwd=cwd, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True
    )
    if result.returncode != 0:
        raise RuntimeError(f"{' '.join(cmd)} failed in {cwd} ({result.returncode}):\n{result.stderr[-2000:]}")
    return {**parse_time_v(report.read_text()), "load": load}


def timed_stream(model: Path, first_lines: str, cwd: Path, report: Path) -> dict[str, float]:
    """``stream`` with a header and one stroke waiting on stdin: seconds to its first answer, and to ready."""
    load = os.getloadavg()[0]
    cmd = [TIME, "-v", "-o", str(report), PYTHON, "-m", "nnfb", "stream", "--model", str(model), "--method", "nnfb"]
    started = time.perf_counter()
    proc = subprocess.Popen(
        cmd, cwd=cwd, stdin=subprocess.PIPE, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True
    )
    assert proc.stdin is not None and proc.stdout is not None
    proc.stdin.write(first_lines)
    proc.stdin.flush()
    line = proc.stdout.readline()
    answered = time.perf_counter() - started
    proc.stdin.close()
    proc.stdout.read()
    stderr = proc.stderr.read() if proc.stderr else ""
    if proc.wait() != 0 or not line:
        raise RuntimeError(f"stream failed in {cwd}:\n{stderr[-2000:]}")
    record = json.loads(line)
    if "error" in record:
        raise RuntimeError(f"stream answered an error in {cwd}: {record}")
    latency = record["latency_ms"] / 1000
    return {
        **parse_time_v(report.read_text()),
        "first_answer": answered,
        "ready": answered - latency,
        "answer_latency": latency,
        "load": load,
    }


def make_session(source: Path, out: Path, strokes: int) -> None:
    """The first ``strokes`` strokes of ``source``'s novices, without their labels (a session to review)."""
    import pandas as pd

    frame = pd.read_csv(source)
    frame = frame[frame["label"].str.lower() == "novice"].head(strokes).drop(columns=["label"])
    if len(frame) != strokes:
        raise SystemExit(f"{source} has fewer than {strokes} novice strokes")
    frame.to_csv(out, index=False)


def summary(runs: list[dict[str, float]]) -> dict[str, Any]:
    out: dict[str, Any] = {}
    for key in runs[0]:
        values = [r[key] for r in runs]
        out[key] = {"median": statistics.median(values), "min": min(values), "max": max(values)}
    out["runs"] = len(runs)
    return out


def measure(args: argparse.Namespace) -> dict[str, Any]:
    work = Path(tempfile.mkdtemp(prefix="nnfb-startup-"))
    checkouts = {"before": Path(args.before).resolve(), "after": ROOT}
    session = work / "session.csv"
    make_session(Path(args.data), session, SESSION_STROKES)
    header, first = session.read_text(encoding="utf-8").splitlines()[:2]
    models = {}
    for name, checkout in checkouts.items():
        models[name] = work / f"model-{name}"
        print(f"training the {name} model", file=sys.stderr, flush=True)
        subprocess.run(
            [
                PYTHON,
                "-m",
                "nnfb",
                "train",
                "--data",
                str(Path(args.train).resolve()),
                "--seed",
                "0",
                "--out",
                str(models[name]),
            ],
            cwd=checkout,
            check=True,
            stdout=subprocess.DEVNULL,
        )
    runs: dict[str, dict[str, list[dict[str, float]]]] = {
        n: {"help": [], "feedback": [], "stream": []} for n in checkouts
    }
    report = work / "time.txt"
    for i in range(args.repeat):
        print(f"repeat {i + 1}/{args.repeat}", file=sys.stderr, flush=True)
        for name, checkout in checkouts.items():
            runs[name]["help"].append(timed([PYTHON, "-m", "nnfb", "--help"], checkout, report))
            runs[name]["feedback"].append(
                timed(
                    [
                        PYTHON,
                        "-m",
                        "nnfb",
                        "feedback",
                        "--model",
                        str(models[name]),
                        "--session",
                        str(session),
                        "--method",
                        "nnfb",
                        "--out",
                        str(work / f"feedback-{name}.json"),
                    ],
                    checkout,
                    report,
                )
            )
            runs[name]["stream"].append(timed_stream(models[name], f"{header}\n{first}\n", checkout, report))
    commits = {
        n: subprocess.run(["git", "rev-parse", "--short", "HEAD"], cwd=c, capture_output=True, text=True).stdout.strip()
        for n, c in checkouts.items()
    }
    return {
        "commits": commits,
        "session_strokes": SESSION_STROKES,
        "uptime": subprocess.run(["uptime"], capture_output=True, text=True).stdout.strip(),
        "summary": {n: {k: summary(v) for k, v in r.items()} for n, r in runs.items()},
        "runs": runs,
    }


def markdown(results: dict[str, Any]) -> str:
    s, commits = results["summary"], results["commits"]
    lines = [
        f"| command | before ({commits['before']}) | after ({commits['after']}) | target | load (median) |",
        "|---|---|---|---|---|",
    ]

    def cell(m: dict[str, Any], key: str, unit: str, digits: int) -> str:
        v = m[key]
        return f"{v['median']:.{digits}f} {unit} ({v['min']:.{digits}f}–{v['max']:.{digits}f})"

    rows = [
        ("`--help`: wall", "help", "wall", "s", 2),
        ("`--help`: CPU (user + system)", "help", "cpu", "s", 2),
        ("`--help`: peak memory", "help", "peak_mb", "MB", 0),
        (f"`feedback --method nnfb`, {results['session_strokes']} strokes: wall", "feedback", "wall", "s", 2),
        ("`feedback --method nnfb`: CPU", "feedback", "cpu", "s", 2),
        ("`feedback --method nnfb`: peak memory", "feedback", "peak_mb", "MB", 0),
        ("`stream`: ready for its first line", "stream", "ready", "s", 2),
        ("`stream`: first answer", "stream", "first_answer", "s", 2),
        ("`stream`: CPU (start, one stroke, end of input)", "stream", "cpu", "s", 2),
        ("`stream`: peak memory", "stream", "peak_mb", "MB", 0),
    ]
    for label, command, key, unit, digits in rows:
        target = TARGETS[command] if key in ("wall", "ready") else ""
        load = statistics.median(
            [
                *(r["load"] for r in results["runs"]["before"][command]),
                *(r["load"] for r in results["runs"]["after"][command]),
            ]
        )
        lines.append(
            f"| {label} | {cell(s['before'][command], key, unit, digits)} | "
            f"{cell(s['after'][command], key, unit, digits)} | {target} | {load:.1f} |"
        )
    n = s["after"]["help"]["runs"]
    lines.append("")
    lines.append(f"Median (min–max) of {n} runs each, before and after alternating; `{results['uptime']}`.")
    return "\n".join(lines) + "\n"


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument(
        "--before",
        metavar="CHECKOUT",
        required=True,
        help="a checkout of the version to compare (the same checkout measures this one twice)",
    )
    parser.add_argument(
        "--train",
        default=str(ROOT / "sample_data" / "mastoidectomy.csv"),
        metavar="CSV",
        help="table both models are trained on (default: D1)",
    )
    parser.add_argument(
        "--data",
        default=str(ROOT / "sample_data" / "mastoidectomy.csv"),
        metavar="CSV",
        help="table the 600-stroke session is cut from (its first novice strokes)",
    )
    parser.add_argument("--repeat", type=int, default=5, help="runs per command and version (median; at least 5)")
    parser.add_argument("--out", metavar="JSON")
    parser.add_argument("--from-json", metavar="JSON", help="print the tables of an earlier run's --out")
    args = parser.parse_args(argv)
    if args.from_json:
        print(markdown(json.loads(Path(args.from_json).read_text(encoding="utf-8"))))
        return
    results = measure(args)
    print(markdown(results))
    if args.out:
        Path(args.out).write_text(json.dumps(results, indent=2), encoding="utf-8")


if __name__ == "__main__":
    main()
