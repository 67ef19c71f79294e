"""What the two streaming benchmarks share (``bench_stream.py``: stroke lines, ``bench_raw_stream.py``: raw
samples): a ``python -m nnfb stream`` process with pipes, lines written to it at the simulator's pace from a
thread, the answers read as they come, and the end of the run.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import threading
import time
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parents[1]


def start_stream(*options: str) -> subprocess.Popen[bytes]:
    """``python -m nnfb stream OPTIONS`` with pipes on all three streams, unbuffered, one torch thread."""
    env = {**os.environ, "PYTHONPATH": str(ROOT), "NNFB_TORCH_THREADS": "1"}
    return subprocess.Popen(
        [sys.executable, "-m", "nnfb", "stream", *options],
        stdin=subprocess.PIPE,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        cwd=ROOT,
        env=env,
        bufsize=0,
    )


def send_paced(
    process: subprocess.Popen[bytes], lines: list[str], rate: float, *, first_line: int, start_in: float = 0.0
) -> tuple[threading.Thread, dict[int, float]]:
    """Write ``lines`` to ``process``'s standard input from a thread, one every 1/``rate`` s on a fixed schedule
    that starts ``start_in`` s from now, then close it. Returns the thread and, by file line number
    (``first_line`` for the first of ``lines``), the clock when each line was written (filled as they go)."""
    assert process.stdin is not None
    stdin = process.stdin
    sent: dict[int, float] = {}

    def writer() -> None:
        t0 = time.perf_counter() + start_in
        for i, line in enumerate(lines):
            delay = t0 + i / rate - time.perf_counter()
            if delay > 0:
                time.sleep(delay)
            sent[i + first_line] = time.perf_counter()
            stdin.write(line.encode())
        stdin.close()

    thread = threading.Thread(target=writer, daemon=True)
    thread.start()
    return thread, sent


def read_answers(process: subprocess.Popen[bytes]) -> tuple[list[tuple[float, dict[str, Any]]], int]:
    """Every line ``process`` writes until it closes its output: (the clock when it was read, the record) of each
    answer, and how many lines were errors."""
    assert process.stdout is not None
    answers: list[tuple[float, dict[str, Any]]] = []
    errors = 0
    for raw in process.stdout:
        received = time.perf_counter()
        record = json.loads(raw)
        if "error" in record:
            errors += 1
            continue
        answers.append((received, record))
    return answers, errors


def finish(process: subprocess.Popen[bytes], thread: threading.Thread, what: str) -> str:
    """Wait for the writer and the process; its standard error, or SystemExit when ``what`` failed."""
    assert process.stderr is not None
    thread.join()
    code = process.wait()
    stderr = process.stderr.read().decode().strip()
    if code != 0:
        raise SystemExit(f"{what} exited with {code}: {stderr}")
    return stderr
