"""Loading cost and start-up time (issues 15 and 16): wide headers, peak memory on large tables, ``--help``.

Usage (from the repository root)::

    .venv/bin/python benchmarks/bench_loader.py                       # this checkout
    .venv/bin/python benchmarks/bench_loader.py --base /tmp/old-nnfb  # and another checkout, in the same run

Every figure comes from a fresh process (``python -c`` with ``PYTHONPATH`` set to the checkout), so one
measurement's caches and memory never colour the next:

1. Wide headers: a labelled table of 3 strokes and N columns; the median over ``--repeats`` of the wall time of
   ``load_strokes`` on its bytes. Beyond the column limit the load is a refusal; its time is reported as such.
2. Peak memory: ``load_strokes(path, require_labels=True)`` on a 1M-stroke table and on one just under the 200 MiB
   upload limit, both made by repeating the sample's mastoidectomy table (the same distribution, ~64 bytes a
   stroke); the child reports its peak RSS (``ru_maxrss``) before and after, and the load's wall time.
3. ``python -m nnfb --help``: the median wall time of ``--repeats`` runs.

Prints a Markdown summary (with the load average) for BENCHMARKS.md.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
SAMPLE = ROOT / "sample_data" / "mastoidectomy.csv"

WIDE = """
import json, sys, time
from nnfb.data import load_strokes
n = int(sys.argv[1])
header = ",".join(["label"] + [f"f{i}" for i in range(n - 1)])
rows = [",".join(["expert" if r % 2 else "novice"] + ["1.5"] * (n - 1)) for r in range(3)]
data = ("\\n".join([header, *rows]) + "\\n").encode()
started = time.perf_counter()
try:
    load_strokes(data, name="wide.csv")
    outcome = "loaded"
except Exception as err:
    outcome = "refused: " + str(err)[:60]
print(json.dumps({"seconds": time.perf_counter() - started, "outcome": outcome}))
"""

MEMORY = """
import json, resource, sys, time
from nnfb.data import load_strokes
before = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
started = time.perf_counter()
table = load_strokes(sys.argv[1], require_labels=True)
seconds = time.perf_counter() - started
peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
print(json.dumps({"rows": len(table), "seconds": seconds, "before_mib": before / 1024, "peak_mib": peak / 1024}))
"""


def child(checkout: Path, code: str, *args: str, timeout: float = 1800) -> dict:
    # cwd is the checkout too: "python -c" and "-m" put the working directory first on sys.path.
    done = subprocess.run(
        [sys.executable, "-c", code, *args],
        capture_output=True,
        text=True,
        timeout=timeout,
        cwd=checkout,
        env={**os.environ, "PYTHONPATH": str(checkout), "PYTHONDONTWRITEBYTECODE": "1"},
    )
    if done.returncode != 0:
        raise RuntimeError(done.stderr.strip().splitlines()[-1] if done.stderr.strip() else "failed")
    return json.loads(done.stdout.strip().splitlines()[-1])


def repeated_table(path: Path, max_bytes: int | None, min_rows: int | None) -> Path:
    """The sample table repeated until it has ``min_rows`` strokes, or as many as fit in ``max_bytes``."""
    header, body = SAMPLE.read_bytes().split(b"\n", 1)
    body = body.rstrip(b"\n") + b"\n"
    per_copy = body.count(b"\n")
    with path.open("wb") as handle:
        handle.write(header + b"\n")
        size, rows = len(header) + 1, 0
        while (min_rows is not None and rows < min_rows) or (max_bytes is not None and size + len(body) <= max_bytes):
            handle.write(body)
            size += len(body)
            rows += per_copy
    return path


def median_help_seconds(checkout: Path, repeats: int) -> float:
    times = []
    for _ in range(repeats):
        started = time.perf_counter()
        subprocess.run(
            [sys.executable, "-m", "nnfb", "--help"],
            capture_output=True,
            check=True,
            cwd=checkout,
            env={**os.environ, "PYTHONPATH": str(checkout), "PYTHONDONTWRITEBYTECODE": "1"},
        )
        times.append(time.perf_counter() - started)
    return statistics.median(times)


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--base", type=Path, help="another checkout to measure in the same run (e.g. before)")
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--columns", type=int, nargs="+", default=[2_500, 5_000, 10_000, 20_000, 40_000])
    parser.add_argument("--skip-memory", action="store_true")
    args = parser.parse_args(argv)
    checkouts = {"this checkout": ROOT, **({"base": args.base.resolve()} if args.base else {})}
    for checkout in checkouts.values():  # each child must import its own checkout's nnfb
        found = child(checkout, "import json, nnfb; print(json.dumps({'file': nnfb.__file__}))")["file"]
        assert Path(found).resolve().is_relative_to(checkout), (checkout, found)
    print(f"load average before: {os.getloadavg()[0]:.2f} (2 cores)\n")

    print("| columns | " + " | ".join(checkouts) + " |\n|---|" + "---|" * len(checkouts))
    for n in args.columns:
        cells = []
        for checkout in checkouts.values():
            runs = [child(checkout, WIDE, str(n)) for _ in range(args.repeats if n <= 10_000 else 1)]
            seconds = statistics.median(r["seconds"] for r in runs)
            cells.append(f"{seconds:.2f} s" + ("" if runs[0]["outcome"] == "loaded" else " (refused)"))
        print(f"| {n:,} | " + " | ".join(cells) + " |")

    if not args.skip_memory:
        with tempfile.TemporaryDirectory() as folder:
            tables = {
                "1M strokes": repeated_table(Path(folder) / "1m.csv", None, 1_000_000),
                "under 200 MiB": repeated_table(Path(folder) / "200mib.csv", 199 * 2**20, None),
            }
            print("\n| table | size | checkout | strokes | load | RSS before | peak RSS | peak − before | ÷ size |")
            print("|---|---|---|---|---|---|---|---|---|")
            for label, path in tables.items():
                size = path.stat().st_size / 2**20
                for name, checkout in checkouts.items():
                    r = child(checkout, MEMORY, str(path))
                    delta = r["peak_mib"] - r["before_mib"]
                    print(
                        f"| {label} | {size:.0f} MiB | {name} | {r['rows']:,} | {r['seconds']:.1f} s | "
                        f"{r['before_mib']:.0f} MiB | {r['peak_mib']:.0f} MiB | {delta:.0f} MiB | "
                        f"{delta / size:.1f}× |"
                    )

    print("\n| `python -m nnfb --help` | median of", args.repeats, "|\n|---|---|")
    for name, checkout in checkouts.items():
        print(f"| {name} | {median_help_seconds(checkout, args.repeats):.2f} s |")
    print(f"\nload average after: {os.getloadavg()[0]:.2f}")


if __name__ == "__main__":
    main()
