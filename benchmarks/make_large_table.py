"""Large stroke tables for the scale benchmarks, made by the sample generator's own functions (never committed).

    .venv/bin/python benchmarks/make_large_table.py --strokes 100000 1000000 --out /tmp/nnfb-large

For each size it writes ``<procedure>_<size>.csv`` (e.g. ``mastoidectomy_1m.csv``) and the generator's
``schema.json`` next to it. The cohort (7 experts, 12 novices with their styles) and the seeds are those of
``sample_data/generate.py`` — with ``--strokes 60000`` the D1 table is the shipped ``mastoidectomy.csv`` byte for
byte — and only the numbers of expert and novice strokes grow, in the procedure's proportions (each participant
simply drilled more, in sessions of the same count but longer). Files are written to a temporary name and renamed.
"""

from __future__ import annotations

import argparse
import dataclasses
import os
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "sample_data"))

import generate as G  # noqa: E402


def size_name(n: int) -> str:
    """``1000000`` → ``1m``, ``100000`` → ``100k``, ``12345`` → ``12345``."""
    for unit, value in (("m", 1_000_000), ("k", 1_000)):
        if n % value == 0:
            return f"{n // value}{unit}"
    return str(n)


def scaled_procedure(proc: G.Procedure, n_strokes: int) -> G.Procedure:
    """The procedure with ``n_strokes`` strokes in its expert/novice proportions."""
    n_expert = int(round(n_strokes * proc.n_expert / (proc.n_expert + proc.n_novice)))
    return dataclasses.replace(proc, n_expert=n_expert, n_novice=n_strokes - n_expert)


def make_table(n_strokes: int, procedure: str = "mastoidectomy", seed: int = 2017):
    """The generator's table of ``procedure`` with ``n_strokes`` strokes (a pandas DataFrame)."""
    # The same independent streams as generate.main: cohort, D1, D2, sessions.
    cohort_rng, d1_rng, d2_rng, _ = (np.random.default_rng(s) for s in np.random.SeedSequence(seed).spawn(4))
    cohort = G.make_cohort(cohort_rng)
    rng = {"mastoidectomy": d1_rng, "tympanotomy": d2_rng}[procedure]
    return G.simulate_procedure(rng, scaled_procedure(G.PROCEDURES[procedure], n_strokes), cohort)


def write_table(n_strokes: int, out: Path, procedure: str = "mastoidectomy", seed: int = 2017) -> Path:
    """Write the table (and the schema next to it) into ``out``; the CSV's path."""
    out.mkdir(parents=True, exist_ok=True)
    path = out / f"{procedure}_{size_name(n_strokes)}.csv"
    frame = make_table(n_strokes, procedure, seed)
    for target, write in ((path, lambda p: frame.to_csv(p, index=False)), (out / "schema.json", G.write_schema)):
        handle, temporary = tempfile.mkstemp(dir=out, prefix=f".{target.name}.", suffix=".tmp")
        os.close(handle)
        try:
            write(Path(temporary))
            os.replace(temporary, target)
        except BaseException:
            Path(temporary).unlink(missing_ok=True)
            raise
    return path


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--strokes", type=int, nargs="+", required=True, metavar="N", help="table sizes")
    parser.add_argument("--out", type=Path, default=Path(tempfile.gettempdir()) / "nnfb-large", help="output folder")
    parser.add_argument("--procedure", choices=sorted(G.PROCEDURES), default="mastoidectomy")
    parser.add_argument("--seed", type=int, default=2017, help="the generator's seed (default: the shipped data's)")
    args = parser.parse_args(argv)
    if any(n < 1000 for n in args.strokes):
        parser.error("--strokes: at least 1000 per table (19 participants, several sessions each)")
    for n in args.strokes:
        started = time.perf_counter()
        path = write_table(n, args.out, args.procedure, args.seed)
        size = path.stat().st_size / 1e6
        print(f"{path}: {n} strokes, {size:.1f} MB, {time.perf_counter() - started:.1f} s", flush=True)


if __name__ == "__main__":
    main()
