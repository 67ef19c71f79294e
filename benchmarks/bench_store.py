"""The session library (nnfb.store): import, listing, stored models and training tables on fresh database files.

    .venv/bin/python benchmarks/bench_store.py [--repeats 5] [--sessions 1000] [--dir /tmp/nnfb_bench_store]

1. Import the largest sample session (by strokes) into an empty database, ``--repeats`` times (a new file each
   time): the whole ``SessionStore.import_file`` call (read, validate, fingerprint, one transaction, audit row),
   and the re-import of the same strokes with CRLF line endings (parsed, recognised by the fingerprint).
2. Import the whole mastoidectomy procedure (≈60K strokes, split into one stored session per participant and
   session) once, for scale; then the first open of that library by a new store object (migration check plus
   SQLite's quick_check of every page, done once per state of the file).
3. Fill a database with ``--sessions`` stored sessions for educator A and as many for educator B (one file of that
   many (participant, session) pairs of 20 strokes each, per educator), then time ``list_sessions(actor=A)`` (the
   owner filter), ``list_sessions()`` as an administrator (all of them) and ``python -m nnfb sessions list
   --educator A --format json`` (in process, output discarded): medians of ``--repeats``.
4. Store a model bundle (the dashboard's default: NN on a seeded 10,000-stroke subset of the procedure) into the
   library (files read, bundle validated by its loader, one transaction) and load it back (every file checked
   against its SHA-256, then loaded): medians of ``--repeats``, a new library per store.
5. Store the 60K-stroke training table (CSV, zlib, participants) and load it back (decompress, parse with the
   loader, fingerprint checked): medians of ``--repeats``, a new library per store.
Prints Markdown; writes JSON next to this script in results/.
"""

from __future__ import annotations

import argparse
import contextlib
import functools
import io
import json
import os
import platform
import shutil
import statistics
import sys
import time
from collections.abc import Callable
from pathlib import Path

import numpy as np
import pandas as pd

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

import nnfb.accounts  # noqa: E402
from nnfb.bundle import train_bundle  # noqa: E402
from nnfb.cli import main  # noqa: E402
from nnfb.data import load_strokes  # noqa: E402
from nnfb.store import Actor, SessionStore  # noqa: E402

FEATURES = ("stroke_length", "drill_speed", "acceleration", "duration", "straightness", "drill_force")


def timed(fn: Callable[[], object]) -> float:
    start = time.perf_counter()
    fn()
    return time.perf_counter() - start


def many_sessions_csv(n_sessions: int, strokes: int, seed: int) -> bytes:
    rng = np.random.default_rng(seed)
    n = n_sessions * strokes
    frame = pd.DataFrame(
        {
            "participant": np.repeat([f"T{i // 10:03d}" for i in range(n_sessions)], strokes),
            "session": np.repeat([f"S{i % 10 + 1}" for i in range(n_sessions)], strokes),
            "stroke": np.tile(np.arange(1, strokes + 1), n_sessions),
            "time": np.round(np.tile(np.arange(strokes) * 0.7, n_sessions), 3),
            "label": np.where(rng.random(n) < 0.5, "expert", "novice"),
            **{f: np.round(rng.uniform(0.1, 5.0, n), 3) for f in FEATURES},
        }
    )
    return frame.to_csv(index=False).encode()


def main_() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--sessions", type=int, default=1000)
    parser.add_argument("--dir", default="/tmp/nnfb_bench_store", help="scratch folder (emptied first)")
    args = parser.parse_args()
    scratch = Path(args.dir)
    shutil.rmtree(scratch, ignore_errors=True)
    scratch.mkdir(parents=True)

    samples = sorted((ROOT / "sample_data" / "sessions").glob("*.csv"))
    largest = max(samples, key=lambda p: len(load_strokes(p)))
    n_largest = len(load_strokes(largest))
    crlf = largest.read_bytes().replace(b"\n", b"\r\n")
    imports, reimports = [], []
    for i in range(args.repeats):
        store = SessionStore(scratch / f"import_{i}.db")
        store.list_sessions()  # create the file first: the figure is the import, not the schema set-up
        imports.append(timed(functools.partial(store.import_file, largest)))
        reimports.append(timed(functools.partial(store.import_bytes, crlf, "copy.csv")))
        assert not store.import_bytes(crlf, "copy.csv").created

    big = ROOT / "sample_data" / "mastoidectomy.csv"
    store = SessionStore(scratch / "procedure.db")
    store.list_sessions()
    start = time.perf_counter()
    procedure = store.import_file(big)
    procedure_seconds = time.perf_counter() - start
    procedure_strokes = sum(s.n_strokes for s in procedure.sessions)
    procedure_mb = os.path.getsize(store.path) / 1e6
    first_open = timed(SessionStore(store.path).schema_version)

    nnfb.accounts.SCRYPT_COST = nnfb.accounts.ScryptCost(n=2**4, r=1, p=1)  # accounts are set up, not measured
    store = SessionStore(scratch / "many.db")
    for name in ("alice", "bob"):
        store.create_account(name, "benchmark password")
    alice, admin = Actor("alice"), Actor("root", "admin")
    fill_seconds = timed(lambda: store.import_bytes(many_sessions_csv(args.sessions, 20, 0), "many.csv", actor=alice))
    store.import_bytes(many_sessions_csv(args.sessions, 20, 1), "many.csv", actor=Actor("bob"))
    assert len(store.list_sessions(actor=alice)) == args.sessions
    assert len(store.list_sessions(actor=admin)) == 2 * args.sessions
    lists = [timed(functools.partial(store.list_sessions, actor=alice)) for _ in range(args.repeats)]
    admin_lists = [timed(functools.partial(store.list_sessions, actor=admin)) for _ in range(args.repeats)]

    def cli_list() -> None:
        with contextlib.redirect_stdout(io.StringIO()):
            assert main(["sessions", "list", "--db", str(store.path), "--educator", "alice", "--format", "json"]) == 0

    cli_lists = [timed(cli_list) for _ in range(args.repeats)]
    db_mb = os.path.getsize(store.path) / 1e6

    table = load_strokes(big)
    rng = np.random.default_rng(0)
    subset = table.subset(np.sort(rng.choice(len(table), 10_000, replace=False)))
    bundle_dir = train_bundle(subset, kinds=("nn",), random_state=0).save(scratch / "model")
    bundle_bytes = sum(p.stat().st_size for p in bundle_dir.iterdir())
    store_models, load_models, store_tables, load_tables = [], [], [], []
    for i in range(args.repeats):
        store = SessionStore(scratch / f"models_{i}.db")
        store.list_sessions()
        start = time.perf_counter()
        model = store.store_model(bundle_dir)
        store_models.append(time.perf_counter() - start)
        load_models.append(timed(functools.partial(store.load_model, model.hash)))
        start = time.perf_counter()
        stored = store.store_training_table(table)
        store_tables.append(time.perf_counter() - start)
        load_tables.append(timed(functools.partial(store.training_table, stored.fingerprint)))
    assert store.training_table(stored.fingerprint).fingerprint == table.fingerprint
    table_mb = os.path.getsize(store.path) / 1e6

    result = {
        "machine": {
            "platform": platform.platform(),
            "python": platform.python_version(),
            "cpus": os.cpu_count(),
            "load_average": list(os.getloadavg()),
        },
        "largest_sample_session": {
            "file": largest.name,
            "strokes": n_largest,
            "import_seconds": imports,
            "reimport_crlf_seconds": reimports,
        },
        "procedure_import": {
            "file": big.name,
            "strokes": procedure_strokes,
            "sessions": len(procedure.sessions),
            "seconds": procedure_seconds,
            "database_mb": procedure_mb,
            "first_open_seconds": first_open,
        },
        "list": {
            "sessions_per_educator": args.sessions,
            "fill_seconds": fill_seconds,
            "list_own_seconds": lists,
            "list_admin_all_seconds": admin_lists,
            "cli_list_json_seconds": cli_lists,
            "database_mb": db_mb,
        },
        "model": {"bundle_bytes": bundle_bytes, "store_seconds": store_models, "load_seconds": load_models},
        "training_table": {
            "strokes": len(table),
            "store_seconds": store_tables,
            "load_seconds": load_tables,
            "database_mb": table_mb,
        },
    }
    out = ROOT / "benchmarks" / "results" / "bench_store.json"
    out.parent.mkdir(exist_ok=True)
    out.write_text(json.dumps(result, indent=2))
    med = statistics.median
    print(f"Load average while measuring: {', '.join(f'{v:.1f}' for v in os.getloadavg())} on {os.cpu_count()} cores\n")
    print("| measurement | median (s) | runs |")
    print("|---|---|---|")
    print(
        f"| import `{largest.name}` ({n_largest} strokes) into an empty library | {med(imports):.3f} | {args.repeats} |"
    )
    print(
        f"| re-import of the same strokes with CRLF endings (parsed, recognised by fingerprint) | "
        f"{med(reimports):.4f} | {args.repeats} |"
    )
    print(
        f"| import `{big.name}` ({procedure_strokes:,} strokes → {len(procedure.sessions)} sessions) | "
        f"{procedure_seconds:.2f} | 1 |"
    )
    print(f"| first open of that library ({procedure_mb:.1f} MB) by a new store (quick_check) | {first_open:.3f} | 1 |")
    print(f"| fill: one file of {args.sessions:,} sessions × 20 strokes | {fill_seconds:.2f} | 1 |")
    print(
        f"| `list_sessions(actor=A)`: {args.sessions:,} own of {2 * args.sessions:,} stored | {med(lists):.4f} | "
        f"{args.repeats} |"
    )
    print(f"| `list_sessions(actor=admin)`: all {2 * args.sessions:,} | {med(admin_lists):.4f} | {args.repeats} |")
    print(f"| `sessions list --educator A --format json` (in process) | {med(cli_lists):.4f} | {args.repeats} |")
    print(
        f"| `store_model` ({bundle_bytes / 1e3:.0f} kB bundle, validated by its loader) | {med(store_models):.4f} | "
        f"{args.repeats} |"
    )
    print(f"| `load_model` (every file checked, then loaded) | {med(load_models):.4f} | {args.repeats} |")
    print(f"| `store_training_table` ({len(table):,} strokes) | {med(store_tables):.3f} | {args.repeats} |")
    print(f"| `training_table` (decompress, parse, fingerprint checked) | {med(load_tables):.3f} | {args.repeats} |")
    print(
        f"\nDatabase with {2 * args.sessions:,} sessions: {db_mb:.1f} MB; with the model and the training table: "
        f"{table_mb:.1f} MB. JSON: {out.relative_to(ROOT)}"
    )


if __name__ == "__main__":
    main_()
